"""The status topic: the controller's :class:`~loadshare.io_types.Status`, the node's own input
faults, loop timing and input ages, as a ``diagnostic_msgs/DiagnosticArray``.

One :class:`~diagnostic_msgs.msg.DiagnosticStatus` named ``loadshare: controller``; its level is OK,
WARN (slowing or stopped for an obstacle, disabled) or ERROR (stale or invalid input, FT saturated);
its message is the status' one line; its key/value pairs carry ``code``, ``inputs``, ``faults``,
``enabled``, loop timing and per-input ages and counters (see docs/ros.md).
"""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from loadshare.io_types import Status
from loadshare.ros.convert import converter as convert
from loadshare.ros.status_core import STATUS_NAME, diagnostic_level, status_pairs
from loadshare.ros.status_core import NodeFault as NodeFault  # re-exported for the ROS 1 node
from loadshare.ros.status_core import merge_status as merge_status
from loadshare.ros.status_core import status_values as status_values  # re-exported (clients)


def status_to_msg(
    status: Status, stamp_s: float, values: Mapping[str, object], hardware_id: str
) -> DiagnosticArray:
    """One DiagnosticArray with the controller's status and ``values`` as key/value pairs."""
    pairs = [KeyValue(k, v) for k, v in status_pairs(status, values)]
    entry = DiagnosticStatus(
        level=diagnostic_level(status.code),
        name=STATUS_NAME,
        message=status.message or status.code.value,
        hardware_id=hardware_id,
        values=pairs,
    )
    msg = DiagnosticArray(status=[entry])
    msg.header.stamp = convert.time_from_s(stamp_s)
    return msg
