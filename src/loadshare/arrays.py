"""Checked conversion of inputs to float64 vectors, shared by every module that takes arrays."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.errors import InputError


def finite_vector(name: str, value: ArrayLike, length: int) -> NDArray[np.float64]:
    """``value`` as a float64 vector of ``length`` finite numbers.

    Raises:
        InputError: one line naming ``name``, the value and what is allowed.
    """
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must contain numbers only") from None
    if out.shape != (length,):
        raise InputError(f"{name} has shape {out.shape}: must be ({length},)")
    if not np.all(np.isfinite(out)):
        raise InputError(
            f"{name} = {out.tolist()}: must be {length} finite numbers (no NaN or Inf)"
        )
    return out
