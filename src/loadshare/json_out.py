"""JSON output of figures: JSON has no NaN or Inf, so they are written as null ("not available")."""

from __future__ import annotations

import math
from typing import Any


def nonfinite_to_null(obj: Any) -> Any:
    """``obj`` with every non-finite float (in nested dicts, lists, tuples) replaced by None."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: nonfinite_to_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [nonfinite_to_null(v) for v in obj]
    return obj
