"""Atomic file writes: write to a temporary name in the target's folder, fsync, then ``os.replace``.

A reader (or a later run) therefore sees either the previous complete file, or the new complete
file, never a truncated one: ``os.replace`` is atomic on POSIX within one file system, which the
same-folder temporary guarantees. A writer killed with SIGKILL can leave its temporary file
behind; temporaries are hidden (leading dot) and end in ``.part<suffix>``, and
:func:`remove_stale_temporaries` deletes them.

Text goes through :func:`loadshare.params.write_text_atomic`, the project's one text writer.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from loadshare.params import write_text_atomic

__all__ = [
    "atomic_path",
    "remove_stale_temporaries",
    "write_bytes_atomic",
    "write_npz_atomic",
    "write_text_atomic",
]

TEMP_MARK = ".part"


def _fsync_dir(folder: Path) -> None:
    # Makes the rename itself durable; not every file system supports opening a folder.
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it replaces ``path`` atomically.

    The temporary keeps ``path``'s suffix (``.topdown.x1y2.part.mp4``) so that writers choosing a
    format by extension (imageio, matplotlib) work unchanged. On an exception the temporary is
    removed and ``path`` is left as it was.

    Args:
        path: the final file.

    Yields:
        The temporary file path to write to (it exists, empty, when the block starts).
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{final.stem}.", suffix=f"{TEMP_MARK}{final.suffix}", dir=final.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(final.parent)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return ``path``."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_npz_atomic(
    path: str | os.PathLike[str], arrays: Mapping[str, ArrayLike], compressed: bool = True
) -> Path:
    """Save ``arrays`` as an ``.npz`` atomically (``numpy.savez_compressed`` into the temporary)."""
    named: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        if compressed:
            np.savez_compressed(fh, **named)
        else:
            np.savez(fh, **named)
    return Path(path)


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete temporaries that a killed writer left in ``folder``; return what was removed.

    Call it only when no writer is active in ``folder`` (it cannot tell a live temporary from a
    stale one).
    """
    removed = []
    for p in Path(folder).glob(f".*{TEMP_MARK}*"):
        if p.is_file():
            p.unlink(missing_ok=True)
            removed.append(p)
    return removed
