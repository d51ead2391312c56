"""The compiled math.hypot equals CPython's to the bit (issue 16: plain-float code compiled)."""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._exact_math_kernels import hypot


@numba.njit
def _hypot_all(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    out = np.empty(xs.size)
    for i in range(xs.size):
        out[i] = hypot(xs[i], ys[i])
    return out


def _same(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a == b) | (np.isnan(a) & np.isnan(b))


def test_hypot_equals_cpythons_on_random_huge_subnormal_and_special_inputs() -> None:
    rng = np.random.default_rng(16)
    n = 100_000
    cases = [
        (rng.uniform(-2.0, 2.0, n), rng.uniform(-2.0, 2.0, n)),  # twists, offsets
        (rng.normal(size=n) * 10.0 ** rng.integers(-30, 30, n),
         rng.normal(size=n) * 10.0 ** rng.integers(-30, 30, n)),  # very different magnitudes
        (rng.normal(size=n) * 1e-310, rng.normal(size=n) * 1e-300),  # subnormal
        (rng.normal(size=n) * 1e300, rng.normal(size=n) * 1e307),  # near overflow
    ]
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 1e-320, 1.7e308, 1.0, 3.0, 4.0])
    xx, yy = np.meshgrid(special, special)
    cases.append((xx.ravel(), yy.ravel()))
    libm_differs = 0
    for xs, ys in cases:
        expected = np.array([math.hypot(a, b) for a, b in zip(xs.tolist(), ys.tolist(), strict=True)])
        assert _same(_hypot_all(xs, ys), expected).all()
        with np.errstate(over="ignore"):
            libm_differs += int((~_same(np.hypot(xs, ys), expected)).sum())
    assert libm_differs > 100  # libm's hypot is not CPython's: the port is needed
    assert hypot(3.0, 4.0) == 5.0 and hypot(-0.0, 0.0) == 0.0
    assert hypot(np.inf, np.nan) == np.inf and math.isnan(hypot(np.nan, 1.0))
