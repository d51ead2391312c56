"""The status topic: the controller's :class:`~loadshare.io_types.Status`, the node's own input
faults, loop timing and input ages, as a ``diagnostic_msgs/DiagnosticArray``.

One :class:`~diagnostic_msgs.msg.DiagnosticStatus` named ``loadshare: controller``; its level is OK,
WARN (slowing or stopped for an obstacle, disabled) or ERROR (stale or invalid input, FT saturated);
its message is the status' one line; its key/value pairs carry ``code``, ``inputs``, ``faults``,
``enabled``, loop timing and per-input ages and counters (see docs/ros.md).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from loadshare.io_types import Status, StatusCode
from loadshare.ros.convert import time_from_s

_SEVERITY: tuple[StatusCode, ...] = tuple(StatusCode)  # declared best first, worst last
_WARN = (
    StatusCode.SLOWING_FOR_OBSTACLE,
    StatusCode.BLOCKED,
    StatusCode.STOPPED_FOR_OBSTACLE,
    StatusCode.DISABLED,
)
STATUS_NAME = "loadshare: controller"


@dataclass(frozen=True)
class NodeFault:
    """An input fault the node found before the controller saw the input (e.g. missing joints)."""

    code: StatusCode
    input: str
    message: str


def merge_status(status: Status, node_faults: Iterable[NodeFault]) -> Status:
    """The controller's status with the node's own input faults folded in (worst code wins)."""
    faults = list(node_faults)
    if not faults:
        return status
    worst = max([status.code, *(f.code for f in faults)], key=_SEVERITY.index)
    inputs = {f.input for f in faults if f.code == worst}
    if status.code == worst:
        inputs |= set(status.inputs)
    message = next((f.message for f in faults if f.code == worst), status.message)
    codes = set(status.faults) | {str(f.code) for f in faults}
    return Status(
        code=worst, inputs=tuple(sorted(inputs)), message=message, faults=tuple(sorted(codes))
    )


def diagnostic_level(code: StatusCode) -> int:
    """DiagnosticStatus level of a status code."""
    if code == StatusCode.OK:
        return int(DiagnosticStatus.OK)
    if code in _WARN:
        return int(DiagnosticStatus.WARN)
    return int(DiagnosticStatus.ERROR)


def status_to_msg(
    status: Status, stamp_s: float, values: Mapping[str, object], hardware_id: str
) -> DiagnosticArray:
    """One DiagnosticArray with the controller's status and ``values`` as key/value pairs."""
    pairs = [
        KeyValue("code", status.code.value),
        KeyValue("inputs", ",".join(status.inputs)),
        KeyValue("faults", ",".join(status.faults)),
    ]
    pairs += [KeyValue(str(k), _fmt(v)) for k, v in values.items()]
    entry = DiagnosticStatus(
        level=diagnostic_level(status.code),
        name=STATUS_NAME,
        message=status.message or status.code.value,
        hardware_id=hardware_id,
        values=pairs,
    )
    msg = DiagnosticArray(status=[entry])
    msg.header.stamp = time_from_s(stamp_s)
    return msg


def status_values(msg: DiagnosticArray) -> dict[str, str]:
    """The key/value pairs (plus ``message`` and ``level``) of a status message, for clients."""
    for entry in msg.status:
        if entry.name == STATUS_NAME:
            out = {kv.key: kv.value for kv in entry.values}
            out["message"] = entry.message
            out["level"] = str(int(entry.level))
            return out
    return {}


def _fmt(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
