"""The rewritten command limits equal the numpy implementation they replaced.

The ``reference_*`` functions (tests/reference/limits_reference.py) are the implementation of
:mod:`loadshare.safety.limits` before the per-step cost was cut (numpy arrays throughout), copied
unchanged apart from their names. Every
test feeds both the same seeded random inputs — limits active and not, joints at and beyond their
limits, the tool speed binding, ``dt = 0``, a previous command beyond a cap, huge finite values —
and asserts identical error messages and identical results: bit for bit, except where the arm's
tool speed enters (the compiled kernel sums ``J q̇`` in index order, numpy's BLAS with fused
multiply-adds), there within 1e-12 (relative, absolute below 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from loadshare.io_types import FloatArray
from loadshare.params import IKParams, LimitsParams
from loadshare.safety.limits import (
    CommandLimiter,
    LimitedCommand,
    LimitedVector,
    bound_ee_offset,
    controlled_stop_joints,
    controlled_stop_twist,
    joint_speed_caps,
    joint_targets,
    limit_base_twist,
    limit_joint_velocities,
)
from reference.limits_reference import (
    ReferenceCommandLimiter,
    reference_bound_ee_offset,
    reference_controlled_stop_joints,
    reference_controlled_stop_twist,
    reference_joint_speed_caps,
    reference_joint_targets,
    reference_limit_base_twist,
    reference_limit_joint_velocities,
)

LIMITS = LimitsParams()
MARGIN = IKParams.limit_margin_rad
DT_NOMINAL = 0.01
SPEED = np.asarray(LIMITS.joint_speed_radps)
LOWER = np.asarray(LIMITS.joint_lower_rad)
UPPER = np.asarray(LIMITS.joint_upper_rad)


# --------------------------------------------------------------------------------------------------
# inputs and comparisons
# --------------------------------------------------------------------------------------------------
def _assert_same_array(new: object, ref: FloatArray) -> None:
    """Same shape, dtype and every element bit for bit (a NaN equals a NaN, -0.0 is not 0.0)."""
    assert isinstance(new, np.ndarray)
    assert new.dtype == ref.dtype and new.shape == ref.shape
    assert new.tobytes() == ref.tobytes(), (new.tolist(), ref.tolist())


def _assert_close_array(new: object, ref: FloatArray, exact: bool = True) -> None:
    """Bit for bit, or (``exact=False``) within 1e-12 relative (absolute for |ref| < 1)."""
    if exact:
        _assert_same_array(new, ref)
        return
    assert isinstance(new, np.ndarray)
    assert new.dtype == ref.dtype and new.shape == ref.shape
    assert np.all(np.abs(new - ref) <= 1e-12 * np.maximum(1.0, np.abs(ref))), (
        new.tolist(), ref.tolist())


def _assert_same_vector(new: LimitedVector | None, ref: LimitedVector | None,
                        exact: bool = True) -> None:
    assert new is not None and ref is not None
    _assert_close_array(new.value, ref.value, exact)
    _assert_close_array(np.array([new.speed_scale, new.accel_scale]),
                        np.array([ref.speed_scale, ref.accel_scale]), exact)
    assert (new.speed_priority, new.limited) == (ref.speed_priority, ref.limited)
    assert type(new.speed_scale) is float and type(new.accel_scale) is float
    assert type(new.speed_priority) is bool


def _assert_same_command(new: LimitedCommand, ref: LimitedCommand, exact_arm: bool = True) -> None:
    _assert_same_array(new.twist_base, ref.twist_base)
    _assert_close_array(new.joint_velocities_radps, ref.joint_velocities_radps, exact_arm)
    assert (new.base is None) == (ref.base is None) and (new.arm is None) == (ref.arm is None)
    if ref.base is not None:
        _assert_same_vector(new.base, ref.base)
        _assert_same_vector(new.arm, ref.arm, exact_arm)


def _error(call: Callable[[], object]) -> str:
    """The type and message of the exception ``call`` raises ('' when it returns)."""
    try:
        call()
    except Exception as e:
        return f"{type(e).__name__}: {e}"
    return ""


def _random_dt(rng: np.random.Generator) -> float:
    kind = rng.integers(6)
    return [0.0, 0.01, 1.0, 1e-7, -0.01, float(rng.uniform(0.0, 0.05))][kind]


def _random_q(rng: np.random.Generator) -> FloatArray:
    """Joint positions: inside, within the margin of a limit, exactly at one, or beyond it."""
    q = rng.uniform(-5.0, 5.0, 6)
    for i in range(6):
        kind = rng.integers(6)
        if kind == 1:
            q[i] = UPPER[i] - rng.uniform(0.0, 2.0 * MARGIN)
        elif kind == 2:
            q[i] = LOWER[i] + rng.uniform(0.0, 2.0 * MARGIN)
        elif kind == 3:
            q[i] = UPPER[i] if rng.integers(2) else LOWER[i]
        elif kind == 4:
            q[i] = UPPER[i] + rng.uniform(0.0, 0.1) if rng.integers(2) else LOWER[i] - 0.05
    return q


def _random_jacobian(rng: np.random.Generator) -> FloatArray | None:
    """None, a (3, 6) or (6, 6) Jacobian, from gentle to one that makes the tool speed bind."""
    kind = rng.integers(5)
    if kind == 0:
        return None
    J = rng.normal(0.0, [0.1, 0.6, 3.0, 0.6][kind - 1], (6, 6))
    if rng.integers(4) == 0:
        J[:, rng.integers(6)] = 0.0  # a joint that does not move the tool
    return J[:3].copy() if rng.integers(3) == 0 else J


def _random_rates(rng: np.random.Generator, n: int) -> FloatArray:
    kind = rng.integers(6)
    if kind == 0:
        return np.zeros(n)
    if kind == 1:
        return rng.normal(0.0, 0.05, n)  # within every limit
    if kind == 2:
        return rng.normal(0.0, 3.0, n)  # speed limits active
    if kind == 3:
        return rng.normal(0.0, 1.0, n) * 1e150  # huge but finite
    if kind == 4:
        v = rng.normal(0.0, 1.0, n)
        v[rng.integers(n)] = 0.0
        return v
    return rng.choice([-1.0, 1.0], n) * np.asarray(
        LIMITS.joint_speed_radps[:n] if n == 6 else (LIMITS.base_speed_mps, 0.0, 2.0))


# --------------------------------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------------------------------
def test_arm_limits_equal_the_reference_in_every_branch() -> None:
    rng = np.random.default_rng(20240611)
    branches = {"plain": 0, "fraction": 0, "speed_priority": 0, "tool_binding": 0, "dt_zero": 0,
                "no_tool": 0}
    for _ in range(6000):
        J = _random_jacobian(rng)
        q = _random_q(rng)
        qd = _random_rates(rng, 6)
        # The previous command: a realistic one, or one beyond the caps here (the arm moved).
        prev = _random_rates(rng, 6) if rng.integers(2) else 0.9 * qd
        if rng.integers(3) == 0:
            prev = prev * 3.0
        dt = _random_dt(rng)
        margin = [MARGIN, 0.0, 0.3][int(rng.integers(3))]
        ref = reference_limit_joint_velocities(qd, prev, q, dt, LIMITS, J, margin)
        new = limit_joint_velocities(qd, prev, q, dt, LIMITS, J, margin)
        _assert_same_vector(new, ref, exact=J is None)  # bit for bit without the tool speed
        branches["no_tool"] += J is None
        q2 = prev + ref.accel_scale * (ref.speed_scale * qd - prev)
        if ref.speed_priority:
            branches["speed_priority"] += 1
        elif np.array_equal(ref.value, q2):
            branches["plain"] += 1
        else:
            branches["fraction"] += 1
        if J is not None and ref.speed_scale < 1.0 and math.isclose(
                float(np.linalg.norm(J[:3] @ (ref.speed_scale * qd))), LIMITS.tool_speed_mps):
            branches["tool_binding"] += 1
        branches["dt_zero"] += dt <= 0.0
    assert min(branches.values()) >= 50, branches


def test_base_limits_equal_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    active = 0
    for _ in range(4000):
        u = _random_rates(rng, 3)
        prev = _random_rates(rng, 3) if rng.integers(2) else 0.5 * u
        if rng.integers(4) == 0:
            prev = prev * 5.0  # a previous command beyond the speed limits
        dt = _random_dt(rng)
        ref = reference_limit_base_twist(u, prev, dt, LIMITS)
        new = limit_base_twist(u, prev, dt, LIMITS)
        _assert_same_vector(new, ref)
        active += ref.speed_priority
    assert active >= 50


def test_controlled_stops_equal_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(8)
    for _ in range(2000):
        dt = _random_dt(rng)
        prev3, prev6 = _random_rates(rng, 3), _random_rates(rng, 6)
        _assert_same_array(controlled_stop_twist(prev3, dt, LIMITS),
                           reference_controlled_stop_twist(prev3, dt, LIMITS))
        _assert_same_array(controlled_stop_joints(prev6, dt, LIMITS),
                           reference_controlled_stop_joints(prev6, dt, LIMITS))
    # the signed zeros of a completed stop are kept as numpy gave them
    prev = np.array([-1e-6, 0.0, 1e-6, -0.0, 1e-9, -1e-9])
    _assert_same_array(controlled_stop_joints(prev, DT_NOMINAL, LIMITS),
                       reference_controlled_stop_joints(prev, DT_NOMINAL, LIMITS))


def test_joint_speed_caps_and_targets_equal_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(9)
    for _ in range(2000):
        q = _random_q(rng)
        margin = [MARGIN, 0.0, 1e-9, 0.5][int(rng.integers(4))]
        for new, ref in zip(joint_speed_caps(q, LIMITS, margin),
                            reference_joint_speed_caps(q, LIMITS, margin), strict=True):
            _assert_same_array(new, ref)
        qd, dt = _random_rates(rng, 6), _random_dt(rng)
        _assert_same_array(joint_targets(q, qd, dt, LIMITS),
                           reference_joint_targets(q, qd, dt, LIMITS))
    # caps of a non-finite position are computed, not refused, as before; a wrong shape is refused
    q_nan = np.array([math.nan, 0.0, math.inf, -math.inf, 0.0, 0.0])
    for margin in (MARGIN, 0.0):
        for new, ref in zip(joint_speed_caps(q_nan, LIMITS, margin),
                            reference_joint_speed_caps(q_nan, LIMITS, margin), strict=True):
            _assert_same_array(new, ref)
    with pytest.raises(ValueError, match="q_arm"):
        joint_speed_caps(np.zeros(5), LIMITS, MARGIN)
    # a step that would end just past a limit, and signed zeros at a zero bound
    zero_lower = LimitsParams(joint_lower_rad=(0.0,) * 6)
    q = np.array([0.0, -0.0, 1.0, 0.0, 6.0, -0.0])
    qd = np.array([-0.0, 0.0, -200.0, 1.0, 100.0, -1e-300])
    _assert_same_array(joint_targets(q, qd, DT_NOMINAL, zero_lower),
                       reference_joint_targets(q, qd, DT_NOMINAL, zero_lower))


def test_ee_offset_bound_equals_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(10)
    active = 0
    for _ in range(4000):
        x = rng.normal(0.0, [0.05, 0.3, 2.0][int(rng.integers(3))], 6)
        v = _random_rates(rng, 6)
        radius, angle = 0.2, 0.8
        kind = rng.integers(5)
        if kind == 1:  # exactly on the bound, as the projection leaves it
            x[:3] *= radius / float(np.linalg.norm(x[:3]))
            x[3:] *= angle / float(np.linalg.norm(x[3:]))
        elif kind == 2:
            x[:3] = 0.0
        elif kind == 3:
            x *= 1e150
        ref = reference_bound_ee_offset(x, v, radius, angle)
        new = bound_ee_offset(x, v, radius, angle)
        _assert_same_array(new.x_error, ref.x_error)
        _assert_same_array(new.twist_ee_rel, ref.twist_ee_rel)
        assert new.active is ref.active
        active += ref.active
        # the result never aliases the caller's arrays
        assert not np.shares_memory(new.x_error, x) and not np.shares_memory(new.twist_ee_rel, v)
    assert 500 <= active <= 3500


def test_command_limiter_equals_the_reference_over_long_random_runs() -> None:
    rng = np.random.default_rng(11)
    for margin in (MARGIN, 0.0):
        new, ref = CommandLimiter(LIMITS, margin), ReferenceCommandLimiter(LIMITS, margin)
        q = rng.uniform(-1.0, 1.0, 6)
        for k in range(3000):
            kind = rng.integers(12)
            if kind == 0:
                dt = _random_dt(rng)
                _assert_same_command(new.stop(dt), ref.stop(dt), exact_arm=False)
            elif kind == 1:
                tw, qd = _random_rates(rng, 3), _random_rates(rng, 6) * 2.0
                new.reset(tw, qd)
                ref.reset(tw, qd)
            else:
                J = _random_jacobian(rng)
                tw, qd = _random_rates(rng, 3), _random_rates(rng, 6)
                dt = _random_dt(rng)
                # kind 2: the arm moved, so the previous command may now break a cap
                q = (_random_q(rng) if kind == 2
                     else np.clip(q + 0.01 * rng.normal(size=6), LOWER - 0.1, UPPER + 0.1))
                _assert_same_command(new.limit(tw, qd, q, dt, J), ref.limit(tw, qd, q, dt, J),
                                     exact_arm=False)
            _assert_same_array(new.previous_twist, ref._twist)
            _assert_close_array(new.previous_joint_velocities, ref._qdot, exact=False)
            if k % 500 == 0:
                new.reset()
                ref.reset()


def test_limiter_results_do_not_share_memory_with_its_state_or_its_inputs() -> None:
    lim = CommandLimiter(LIMITS)
    tw, qd, q = np.array([0.3, 0.1, 0.2]), np.full(6, 0.01), np.zeros(6)
    cmd = lim.limit(tw, qd, q, DT_NOMINAL)
    before = (lim.previous_twist, lim.previous_joint_velocities)
    cmd.twist_base[:] = 99.0
    cmd.joint_velocities_radps[:] = 99.0
    lim.previous_twist[:] = 99.0
    np.testing.assert_array_equal(lim.previous_twist, before[0])
    np.testing.assert_array_equal(lim.previous_joint_velocities, before[1])
    assert not np.shares_memory(cmd.twist_base, tw) and not np.shares_memory(
        cmd.joint_velocities_radps, qd)
    stop = lim.stop(DT_NOMINAL)
    stop.twist_base[:] = 99.0
    assert not np.any(lim.previous_twist == 99.0)


def test_inputs_of_other_types_and_layouts_give_the_reference_results() -> None:
    rng = np.random.default_rng(12)
    for _ in range(300):
        J = rng.normal(0.0, 3.0, (6, 6))
        q, qd, prev = _random_q(rng), rng.normal(0.0, 3.0, 6), rng.normal(0.0, 1.0, 6)
        whole_body = np.hstack([rng.normal(size=(6, 3)), J])
        layouts = [whole_body[:, 3:],  # as RobotModel.arm_jacobian_base gives it
                   np.asfortranarray(J), np.repeat(J, 2, axis=1)[:, ::2], J.tolist(),
                   J.astype(np.float32), J[:3].tolist()]
        for Jx in layouts:
            _assert_same_vector(limit_joint_velocities(qd, prev, q, DT_NOMINAL, LIMITS, Jx),
                                reference_limit_joint_velocities(qd, prev, q, DT_NOMINAL, LIMITS, Jx),
                                exact=False)
        for conv in (list, tuple, lambda a: a.astype(np.float32), lambda a: np.repeat(a, 2)[::2]):
            _assert_same_vector(
                limit_joint_velocities(conv(qd), conv(prev), conv(q), DT_NOMINAL, LIMITS, None),
                reference_limit_joint_velocities(conv(qd), conv(prev), conv(q), DT_NOMINAL, LIMITS,
                                                 None))
            _assert_same_vector(limit_base_twist(conv(qd[:3]), conv(prev[:3]), 0.01, LIMITS),
                                reference_limit_base_twist(conv(qd[:3]), conv(prev[:3]), 0.01, LIMITS))
            b_new = bound_ee_offset(conv(qd * 0.1), conv(prev), 0.2, 0.8)
            b_ref = reference_bound_ee_offset(conv(qd * 0.1), conv(prev), 0.2, 0.8)
            _assert_same_array(b_new.x_error, b_ref.x_error)
            _assert_same_array(b_new.twist_ee_rel, b_ref.twist_ee_rel)
    ints = [1, 0, -2, 0, 3, 0]
    _assert_same_array(joint_targets(ints, ints, 1, LIMITS),
                       reference_joint_targets(ints, ints, 1, LIMITS))


Pair = tuple[Callable[[], object], Callable[[], object]]

BAD_VECTORS: list[Any] = [
    [math.nan, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, math.inf, 0.0, 0.0, 0.0, 0.0],
    [0.0] * 5,
    [[0.0] * 6],
    ["a", 0.0, 0.0, 0.0, 0.0, 0.0],
    None,
    "abcdef",
    np.array([0.0, 0.0, -math.inf, 0.0, 0.0, 0.0]),
    np.zeros(7),
]
BAD_DT: list[Any] = [math.nan, math.inf, "0.01", True, None, np.float64(0.01), -0.0]
BAD_JACOBIANS: list[Any] = [
    np.zeros((2, 6)),
    np.zeros((6, 5)),
    np.zeros(6),
    np.full((3, 6), math.nan),
    np.diag([1.0, 1.0, 1.0, 1.0, 1.0, math.inf]),
    np.full((6, 6), 1e308),  # finite, with a sum that overflows
    [[1.0] * 6] * 4,
    "J",
]


def _arm_pair(qdot: Any, prev: Any, q: Any, J: Any) -> Pair:
    return (lambda: limit_joint_velocities(qdot, prev, q, 0.01, LIMITS, J),
            lambda: reference_limit_joint_velocities(qdot, prev, q, 0.01, LIMITS, J))


def _limiter_pair(twist: Any, qdot: Any, q: Any, J: Any, dt: Any = 0.01) -> Pair:
    return (lambda: CommandLimiter(LIMITS).limit(twist, qdot, q, dt, J),
            lambda: ReferenceCommandLimiter(LIMITS).limit(twist, qdot, q, dt, J))


def _assert_same_outcome(pairs: list[Pair], *, must_fail: bool) -> None:
    for new, ref in pairs:
        outcome = _error(ref)
        if must_fail:
            assert outcome, "the reference accepts this input: the case tests nothing"
        assert _error(new) == outcome


@pytest.mark.parametrize("bad", BAD_VECTORS)
def test_malformed_vectors_give_the_reference_error_messages(bad: Any) -> None:
    b6 = bad
    b3 = bad[:3] if isinstance(bad, list | np.ndarray) and len(bad) == 6 else bad
    z3, z6 = np.zeros(3), np.zeros(6)
    J = np.eye(6)
    pairs: list[Pair] = [
        (lambda: limit_base_twist(b3, z3, 0.01, LIMITS),
         lambda: reference_limit_base_twist(b3, z3, 0.01, LIMITS)),
        (lambda: limit_base_twist(z3, b3, 0.01, LIMITS),
         lambda: reference_limit_base_twist(z3, b3, 0.01, LIMITS)),
        (lambda: controlled_stop_twist(b3, 0.01, LIMITS),
         lambda: reference_controlled_stop_twist(b3, 0.01, LIMITS)),
        (lambda: controlled_stop_joints(b6, 0.01, LIMITS),
         lambda: reference_controlled_stop_joints(b6, 0.01, LIMITS)),
        (lambda: joint_targets(b6, z6, 0.01, LIMITS),
         lambda: reference_joint_targets(b6, z6, 0.01, LIMITS)),
        (lambda: joint_targets(z6, b6, 0.01, LIMITS),
         lambda: reference_joint_targets(z6, b6, 0.01, LIMITS)),
        (lambda: bound_ee_offset(b6, z6, 0.2, 0.8),
         lambda: reference_bound_ee_offset(b6, z6, 0.2, 0.8)),
        (lambda: bound_ee_offset(z6, b6, 0.2, 0.8),
         lambda: reference_bound_ee_offset(z6, b6, 0.2, 0.8)),
        _arm_pair(b6, z6, z6, J),
        _arm_pair(z6, b6, z6, J),
        _arm_pair(z6, z6, b6, J),
        _limiter_pair(b3, z6, z6, J),
        _limiter_pair(z3, b6, z6, J),
        _limiter_pair(z3, z6, b6, J),
        _limiter_pair(b3, b6, b6, J, math.nan),  # the first bad input is named, as before
        _limiter_pair(z3, b6, b6, J, math.nan),
    ]
    if b6 is not None:  # None is the reset's "at rest"
        pairs.append((lambda: CommandLimiter(LIMITS).reset(b3, z6),
                      lambda: ReferenceCommandLimiter(LIMITS).reset(b3, z6)))
        pairs.append((lambda: CommandLimiter(LIMITS).reset(z3, b6),
                      lambda: ReferenceCommandLimiter(LIMITS).reset(z3, b6)))
    _assert_same_outcome(pairs, must_fail=True)


@pytest.mark.parametrize("dt", BAD_DT)
def test_odd_time_steps_give_the_reference_outcome(dt: Any) -> None:
    z3, z6 = np.zeros(3), np.zeros(6)
    pairs: list[Pair] = [
        (lambda: limit_base_twist(z3, z3, dt, LIMITS),
         lambda: reference_limit_base_twist(z3, z3, dt, LIMITS)),
        (lambda: limit_joint_velocities(z6, z6, z6, dt, LIMITS),
         lambda: reference_limit_joint_velocities(z6, z6, z6, dt, LIMITS)),
        _limiter_pair(z3, z6, z6, None, dt),
        (lambda: CommandLimiter(LIMITS).stop(dt), lambda: ReferenceCommandLimiter(LIMITS).stop(dt)),
        (lambda: controlled_stop_twist(z3, dt, LIMITS),
         lambda: reference_controlled_stop_twist(z3, dt, LIMITS)),
        (lambda: controlled_stop_joints(z6, dt, LIMITS),
         lambda: reference_controlled_stop_joints(z6, dt, LIMITS)),
        (lambda: joint_targets(z6, z6, dt, LIMITS),
         lambda: reference_joint_targets(z6, z6, dt, LIMITS)),
    ]
    _assert_same_outcome(pairs, must_fail=False)


@pytest.mark.parametrize("J", BAD_JACOBIANS)
def test_malformed_jacobians_give_the_reference_outcome(J: Any) -> None:
    z3, z6 = np.zeros(3), np.zeros(6)
    _assert_same_outcome([_arm_pair(z6, z6, z6, J), _limiter_pair(z3, z6, z6, J)],
                         must_fail=not isinstance(J, np.ndarray) or J.shape != (6, 6)
                         or not np.isfinite(J).all())


def test_a_limiter_given_new_limits_applies_them_from_the_next_step() -> None:
    slow = LimitsParams(joint_speed_radps=(0.5,) * 6, joint_accel_radps2=(2.0,) * 6)
    new, ref = CommandLimiter(LIMITS), ReferenceCommandLimiter(LIMITS)
    tw, qd, q = np.array([0.5, 0.0, 0.1]), np.full(6, 2.0), np.zeros(6)
    for limits in (LIMITS, slow, slow, LIMITS):
        new.limits = ref.limits = limits
        _assert_same_command(new.limit(tw, qd, q, 1.0), ref.limit(tw, qd, q, 1.0))
        _assert_same_command(new.stop(0.1), ref.stop(0.1))
    assert np.all(np.abs(new.limit(tw, qd, q, 1.0).joint_velocities_radps) <= 2.09)
    new.limits = slow
    assert np.all(np.abs(new.limit(tw, qd, q, 1.0).joint_velocities_radps) <= 0.5)


def test_the_compiled_base_limit_equals_the_reference_to_the_bit() -> None:
    # limited_base_twist (the filter's path) and _limit_base_floats (the limiter's) are one compiled
    # kernel since session 10: both against the numpy reference, with its scales
    from loadshare.safety.limits import _limit_base_floats, limited_base_twist
    from reference.limits_reference import reference_limit_base_twist

    rng = np.random.default_rng(12)
    limits = LimitsParams()
    clipped = 0
    for _ in range(20_000):
        u = rng.uniform(-2.0, 2.0, 3) * rng.choice([0.01, 0.3, 1.0])
        prev = rng.uniform(-1.0, 1.0, 3) * rng.choice([0.0, 0.3, 1.0])
        dt = float(rng.choice([0.0, 0.002, 0.01, 0.05]))
        ref = reference_limit_base_twist(u, prev, dt, limits)
        value, s_v, s_a, s_p = _limit_base_floats(u.tolist(), prev.tolist(), dt, limits)
        assert value == ref.value.tolist()
        assert (s_v, s_a, s_p < 1.0) == (ref.speed_scale, ref.accel_scale, ref.speed_priority)
        assert limited_base_twist(u, prev, dt, limits).tolist() == value
        clipped += s_v < 1.0 or s_a < 1.0
    assert clipped > 5000  # the limits bound often, not only the identity was compared
