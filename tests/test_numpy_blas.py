"""numpy's own BLAS called from compiled code (loadshare._numpy_blas), and numpy's pairwise sum.

Each compiled function must give numpy's result to the bit: ``x @ y``, ``x @ A`` and ``a.sum()`` of
float64 vectors of many lengths. Each test also shows that the plain sequential loop differs from
numpy on these inputs, so equality is not an accident of easy numbers.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from loadshare import _numpy_blas
from loadshare._blas_kernels import pairwise_sum, vector_by_matrix, vector_dot

needs_blas = pytest.mark.skipif(not _numpy_blas.AVAILABLE, reason="numpy's BLAS is not bound here")

LENGTHS = [1, 2, 3, 7, 8, 9, 15, 16, 17, 31, 32, 33, 44, 64, 100, 127, 128, 129, 192, 255, 256,
           257, 1000, 1031, 4099]


def _wide(rng: np.random.Generator, n: int) -> np.ndarray:
    """Values over many magnitudes and both signs: any change of summation order shows."""
    return rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)


def test_a_numpy_wheel_has_its_blas_bound() -> None:
    """numpy's Linux wheels carry scipy-openblas64: there the binding must be found (else the
    field's compiled sums would fall back to numpy unnoticed)."""
    libs = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    wheel = os.path.isdir(libs) and any("openblas64" in f for f in os.listdir(libs))
    if not wheel:
        pytest.skip("numpy is not a wheel with scipy-openblas64")
    assert _numpy_blas.AVAILABLE
    assert _numpy_blas.LIBRARY_PATH is not None and "openblas64" in _numpy_blas.LIBRARY_PATH


@needs_blas
def test_vector_dot_is_numpys_dot_to_the_bit() -> None:
    rng = np.random.default_rng(0)
    sequential_differs = 0
    for n in LENGTHS * 8:
        x, y = _wide(rng, n), _wide(rng, n)
        assert vector_dot(x, y) == x @ y, n
        seq = 0.0
        for a, b in zip(x.tolist(), y.tolist(), strict=True):
            seq += a * b
        sequential_differs += seq != x @ y
    assert sequential_differs > 20


@needs_blas
@pytest.mark.parametrize("cols", [2, 3, 5, 8])
def test_vector_by_matrix_is_numpys_product_to_the_bit(cols: int) -> None:
    rng = np.random.default_rng(cols)
    sequential_differs = 0
    for n in LENGTHS * 4:
        x, A = _wide(rng, n), _wide(rng, n * cols).reshape(n, cols)
        got, want = vector_by_matrix(x, A), x @ A
        np.testing.assert_array_equal(got, want, err_msg=f"n = {n}")
        assert got.shape == (cols,)
        seq = np.zeros(cols)
        for i in range(n):
            seq = seq + x[i] * A[i]
        sequential_differs += not np.array_equal(seq, want)
    assert sequential_differs > 10


def test_pairwise_sum_is_numpys_sum_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    sequential_differs = 0
    for n in [0, *LENGTHS] * 8:
        a = _wide(rng, n)
        assert pairwise_sum(a, n) == a.sum(), n
        if n:
            # a prefix of a longer vector (the memory sums the first n entries of a row)
            longer = np.concatenate([a, _wide(rng, 5)])
            assert pairwise_sum(longer, n) == a.sum(), n
        sequential_differs += sum(a.tolist()) != a.sum()
    assert sequential_differs > 20
