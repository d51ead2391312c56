"""What the command line needs around its subcommands: one-line argument errors, argument types,
output-folder checks, logging levels, progress, and clean exits on Ctrl-C and closed pipes.

Every bad input ends the process with exit code 2 and exactly one line on stderr,
``loadshare: error: <field> = <value>: <what is allowed>``; argparse's own usage errors are
reduced to that one line too (``--help`` still prints the full usage).
"""

from __future__ import annotations

import _thread
import argparse
import contextlib
import logging
import math
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

from loadshare.errors import InputError

LOG_LEVELS = ("debug", "info", "warning", "error")
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell's convention
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE: the reader (``head``) closed the pipe


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, exit code 2 (sub-parsers inherit it)."""

    def error(self, message: str) -> NoReturn:
        sub = self.prog.removeprefix("loadshare").strip()
        where = f"{sub}: " if sub else ""
        # "argument --seed: --seed = '-1': …" says the option twice: keep our own wording.
        m = re.match(r"argument (\S+): (.*)", message)
        if m and m.group(2).startswith(m.group(1).split("/")[-1]):
            message = m.group(2)
        print(f"loadshare: error: {where}{message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def non_negative_int(field: str) -> Callable[[str], int]:
    """An argparse type: an integer ≥ 0 (a noise seed, a count)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = -1
        if value < 0:
            raise argparse.ArgumentTypeError(f"{field} = {text!r}: must be an integer >= 0")
        return value

    parse.__name__ = field  # argparse names the type in its messages
    return parse


def positive_int(field: str) -> Callable[[str], int]:
    """An argparse type: an integer ≥ 1."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = 0
        if value < 1:
            raise argparse.ArgumentTypeError(f"{field} = {text!r}: must be an integer >= 1")
        return value

    parse.__name__ = field
    return parse


def finite_float(field: str, min_value: float = -math.inf, max_value: float = math.inf) -> Callable[[str], float]:
    """An argparse type: a finite float in [min_value, max_value]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and min_value <= value <= max_value):
            raise argparse.ArgumentTypeError(
                f"{field} = {text!r}: must be a finite number in [{min_value:g}, {max_value:g}]"
            )
        return value

    parse.__name__ = field
    return parse


def epoch_time(field: str) -> Callable[[str], float]:
    """An argparse type: a time as seconds since 1970 (UTC), given as a number or ISO 8601."""

    def parse(text: str) -> float:
        import datetime as dt

        try:
            value = float(text)
        except ValueError:
            try:
                t = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
            except ValueError:
                value = math.nan
            else:
                value = (t if t.tzinfo else t.replace(tzinfo=dt.UTC)).timestamp()
        if not (math.isfinite(value) and 0.0 <= value < 4.0e9):
            raise argparse.ArgumentTypeError(
                f"{field} = {text!r}: must be seconds since 1970 (0 to 4e9) or an ISO 8601 time"
            )
        return value

    parse.__name__ = field
    return parse


def check_output_folder(field: str, path: str | os.PathLike[str]) -> Path:
    """``path`` as a folder that can be created or written, checked before anything runs.

    Raises:
        InputError: ``path`` is a file, or lies under a file, or its nearest existing ancestor is
            not writable.
    """
    p = Path(path)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        what = "is a file" if probe == p else f"lies under the file {probe}"
        raise InputError(f"{field} = {str(path)!r}: {what}; give a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{field} = {str(path)!r}: {probe} is not writable; give a writable folder")
    return p


def configure_logging(verbose: int, quiet: bool, level: str | None) -> int:
    """Set the ``loadshare`` loggers' level from ``-v``/``-q``/``--log-level``; returns it.

    Default ``warning``; ``-v`` info, ``-vv`` debug; ``-q`` error. ``--log-level`` wins over both.
    """
    if level is not None:
        lvl = getattr(logging, level.upper())
    elif quiet:
        lvl = logging.ERROR
    else:
        lvl = {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)
    logger = logging.getLogger("loadshare")
    logger.setLevel(lvl)
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("loadshare: %(levelname)s: %(message)s"))
        logger.addHandler(handler)
    logger.propagate = False
    return int(lvl)


class Progress:
    """Progress of one long step on stderr: a tqdm bar on a terminal, one line otherwise.

    ``total`` 0 means not known yet (the first call sets it). ``quiet`` (``-q``) silences it. Call
    the object with ``(done, total)``; :meth:`close` at the end.
    """

    def __init__(self, label: str, total: float, unit: str, *, quiet: bool = False, decimals: int = 0) -> None:
        self._bar: Any = None
        if quiet:
            return
        if sys.stderr.isatty():
            from tqdm import tqdm

            n = f"{{n:.{decimals}f}}/{{total:.{decimals}f}}"
            self._bar = tqdm(total=total, desc=label, unit=unit, file=sys.stderr,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| " + n + " " + unit)
        elif total > 0:
            print(f"{label}: {total:.{decimals}f} {unit} ...", file=sys.stderr, flush=True)
        else:
            print(f"{label} ...", file=sys.stderr, flush=True)

    def __call__(self, done: float, total: float | None = None) -> None:
        if self._bar is not None:
            if total is not None and total != self._bar.total:
                self._bar.total = total
            self._bar.n = done
            self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def numba_cache_missing(package_dir: Path | None = None) -> bool:
    """True when no module with cached numba kernels has a compiled cache yet (the first run).

    numba's ``cache=True`` writes ``__pycache__/<module>.<function>-<line>.py<ver>.nbi`` next to
    the module; without any, the first run compiles every kernel it calls, which takes tens of
    seconds. (Some kernels are compiled only by the runs that need them, so one module without a
    cache does not mean much.)
    """
    root = package_dir if package_dir is not None else Path(__file__).parent
    kernel_modules = 0
    for src in root.rglob("*.py"):
        try:
            text = src.read_text(encoding="utf-8")
        except OSError:
            continue
        if "cache=True" not in text or "numba" not in text:
            continue
        kernel_modules += 1
        if any((src.parent / "__pycache__").glob(f"{src.stem}.*.nbi")):
            return False
    return kernel_modules > 0


def _swallowing_frame(frame: FrameType | None) -> bool:
    """True where a KeyboardInterrupt raised now would be lost instead of ending the program.

    Two places drop it: a finaliser anywhere on the stack (Python prints "Exception ignored" and
    goes on: llvmlite's ObjectRef.__del__ during a numba compile, say), and numba's
    ``serialize._numba_unpickle`` at the top, which compiled code calls to box an array's dtype
    on return and whose error it does not pass on (found by the interrupted-run test: about one
    Ctrl-C in 40 during a stress run returned 0 after finishing every episode).
    """
    if frame is not None and frame.f_code.co_name == "_numba_unpickle" \
            and frame.f_code.co_filename.endswith(os.path.join("numba", "core", "serialize.py")):
        return True
    while frame is not None:
        if frame.f_code.co_name == "__del__":
            return True
        frame = frame.f_back
    return False


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    # Where the interrupt would be swallowed, re-deliver it a moment later instead.
    if _swallowing_frame(frame):
        timer = threading.Timer(0.02, _thread.interrupt_main)
        timer.daemon = True
        timer.start()
        return
    raise KeyboardInterrupt


def install_interrupt_handler() -> None:
    """Route SIGINT through :func:`_on_sigint` (main thread only; a no-op elsewhere)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_sigint)


@contextlib.contextmanager
def quiet_broken_pipe() -> Iterator[None]:
    """Turn a reader closing stdout (``| head``) into a silent exit 141 instead of a traceback."""
    try:
        yield
        sys.stdout.flush()
    except BrokenPipeError:
        # Python flushes stdout again at exit, which would raise once more: point it at /dev/null.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        sys.exit(EXIT_BROKEN_PIPE)
