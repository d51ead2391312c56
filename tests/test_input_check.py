"""The input checks with their fast path (issue 16; compiled in session 16) find the same faults, with
the same messages, as the checks they replaced (tests/reference), on seeded random valid,
out-of-range and broken inputs; the fast path passes exactly the plainly valid cycles."""

from __future__ import annotations

import numpy as np
import pytest

from loadshare.input_check import _vectors_usable, check_inputs
from loadshare.io_types import ControllerInputs, JointStateInput, OdometryInput, WrenchInput
from loadshare.params import ControllerParams
from reference.input_check import check_inputs as reference_check_inputs


def _vector(rng: np.random.Generator, n: int, scale: float) -> object:
    v = rng.normal(0.0, scale, n)
    kind = rng.uniform()
    if kind < 0.05:
        v[int(rng.integers(n))] = rng.choice([np.nan, np.inf, -np.inf])
    elif kind < 0.1:
        v[int(rng.integers(n))] = rng.choice([1e3, -1e5, 1e307]) * rng.uniform(0.5, 2.0)
    elif kind < 0.13:
        return v.tolist()  # a list, not an array
    elif kind < 0.15:
        return v[: n - 1]  # a wrong length
    elif kind < 0.17:
        return v.astype(np.float32)
    elif kind < 0.19:
        return np.full(n, 1e308)  # finite, but the sum overflows
    return v


@pytest.mark.parametrize("seed", range(4))
def test_the_checks_find_what_the_reference_finds(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = ControllerParams()
    lower = np.asarray(params.limits.joint_lower_rad, dtype=np.float64)
    upper = np.asarray(params.limits.joint_upper_rad, dtype=np.float64)
    outcomes = {True: 0, False: 0}
    for _ in range(1500):
        t = float(rng.uniform(0.0, 100.0))

        def stamp(t: float = t) -> object:
            k = rng.uniform()
            if k < 0.03:
                return np.nan
            if k < 0.06:
                return np.float64(t - 0.001)
            return t - float(rng.exponential(0.05))

        inputs = ControllerInputs(
            t_s=t,
            wrench=WrenchInput(_vector(rng, 6, 20.0), stamp()),  # type: ignore[arg-type]
            odometry=OdometryInput(_vector(rng, 3, 30.0), _vector(rng, 3, 30.0), stamp()),  # type: ignore[arg-type]
            joints=JointStateInput(_vector(rng, 6, 3.5), _vector(rng, 6, 40.0), stamp()),  # type: ignore[arg-type]
        )
        joint_range = None if rng.uniform() < 0.2 else (lower, upper)
        ours = check_inputs(inputs, params.watchdog, None, joint_range)
        ref = reference_check_inputs(inputs, params.watchdog, None, joint_range)
        assert [(f.code, f.input, f.message) for f in ours] == [
            (f.code, f.input, f.message) for f in ref]
        # the compiled fast path (session 16) says "usable" only where the reference finds
        # nothing, and it does so for every plainly valid cycle (float64 vectors, float stamps)
        usable = _vectors_usable(inputs, params.watchdog, joint_range, t)
        plain = all(type(v) is np.ndarray and v.dtype == np.float64 for v in (
            inputs.wrench.wrench_ft, inputs.odometry.pose_odom, inputs.odometry.twist_base,
            inputs.joints.positions_rad, inputs.joints.velocities_radps)) and all(
            type(x) is float for x in (inputs.wrench.stamp_s, inputs.odometry.stamp_s,
                                       inputs.joints.stamp_s))
        assert usable == (plain and not ref), (usable, plain, ref)
        outcomes[usable] += 1
    assert outcomes[True] >= 80 and outcomes[False] >= 600
