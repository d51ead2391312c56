"""The compiled task-priority IK (:mod:`loadshare._ik_kernels`) equals its former numpy implementation.

``reference_solve`` (tests/reference/ik_reference.py) is :meth:`loadshare.ik.TaskPriorityIK.solve`
as it was before the arm solve was compiled. Every output (rates, targets, scale, σ_min, held
joints) and every rejected input must agree. The SVD and the matrix–vector products run in the same
LAPACK/BLAS routines in both, so the values usually agree bit for bit; the tolerance is 1e-12
(relative, absolute near zero) because the compiled code may link another build of those libraries
and the planar speed uses the C library's ``hypot``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from loadshare.errors import LoadshareError
from loadshare.ik import IKResult, TaskPriorityIK
from loadshare.kinematics import RobotModel
from loadshare.params import IKParams, LimitsParams
from reference.ik_reference import (
    damped_pseudoinverse,
    reference_damped_pseudoinverse,
    reference_solve,
)

FloatArray = np.ndarray
RTOL = 1e-12
ATOL = 1e-12  # for values near zero (rates ~1 rad/s, targets ~1 rad)


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="module")
def q_arm_nominal(model: RobotModel) -> FloatArray:
    return model.nominal_arm_configuration()


def assert_same_result(new: IKResult, ref: IKResult) -> None:
    """Every field of two IK results agrees within 1e-12 (the held joints exactly)."""
    for name in ("twist_base", "joint_velocities_radps", "joint_positions_target_rad"):
        a, b = getattr(new, name), getattr(ref, name)
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == b.shape, name
        np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL, err_msg=name)
    assert new.scale == pytest.approx(ref.scale, rel=RTOL, abs=1e-300)
    assert new.sigma_min == pytest.approx(ref.sigma_min, rel=RTOL, abs=ATOL)
    assert new.clamped_joints == ref.clamped_joints
    assert all(type(i) is int for i in new.clamped_joints)


def assert_solves_alike(ik: TaskPriorityIK, *args: Any) -> IKResult:
    """The compiled solve equals the reference on these arguments; returns the reference."""
    ref = reference_solve(ik, *args)
    assert_same_result(ik.solve(*args), ref)
    return ref


def random_demand(rng: np.random.Generator, size: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Base twist, relative grasp twist and pose error of magnitude about ``size``."""
    return size * rng.normal(size=3), size * rng.normal(size=6), 0.1 * size * rng.normal(size=6)


# --------------------------------------------------------------------------------------------------
# equivalence
# --------------------------------------------------------------------------------------------------
def test_solve_equals_the_reference_on_random_configurations_and_demands(
    model: RobotModel, q_arm_nominal: FloatArray
) -> None:
    ik = TaskPriorityIK(model, IKParams(), LimitsParams())
    rng = np.random.default_rng(20)
    scaled = 0
    for k in range(400):
        spread = (0.05, 0.5, 2.0, 6.0)[k % 4]
        q_arm = np.clip(q_arm_nominal + spread * rng.normal(size=6), -6.2, 6.2)
        q = np.concatenate([rng.uniform(-5, 5, 3), q_arm])
        twist_base, twist_rel, error = random_demand(rng, (0.01, 0.1, 1.0, 10.0)[k % 4 - 1])
        dt_s = float(rng.choice([0.01, 0.002, 1e-9, 1.0]))
        ref = assert_solves_alike(ik, q, twist_base, twist_rel, dt_s, error if k % 3 else None)
        scaled += ref.scale < 1.0
    assert 50 < scaled < 350  # both the free and the speed-limited branch were compared


def test_solve_equals_the_reference_near_at_and_beyond_joint_limits(
    model: RobotModel, q_arm_nominal: FloatArray
) -> None:
    rng = np.random.default_rng(21)
    held_counts: set[int] = set()
    for k in range(300):
        margin = (0.2, 0.5, 0.0, 1.5)[k % 4]
        params = IKParams(
            limit_margin_rad=margin,
            limit_avoidance_gain=(1.0, 0.0, 20.0)[k % 3],
            dls_threshold=(0.1, 0.5, 0.0)[k % 3],
            dls_damping=(0.05, 0.3, 0.0)[k % 3],
        )
        half_range = rng.uniform(0.05, 1.0, 6)
        center = q_arm_nominal + rng.uniform(-0.1, 0.1, 6)
        limits = LimitsParams(
            joint_lower_rad=tuple(center - half_range),
            joint_upper_rad=tuple(center + half_range),
        )
        ik = TaskPriorityIK(model, params, limits)
        # Joints inside the margin, exactly at a limit or beyond it.
        q_arm = center + half_range * rng.uniform(-1.3, 1.3, 6)
        at = rng.integers(6)
        q_arm[at] = (limits.joint_lower_rad, limits.joint_upper_rad)[k % 2][at]
        q = np.concatenate([np.zeros(3), q_arm])
        twist_base, twist_rel, error = random_demand(rng, (0.05, 0.5, 3.0)[k % 3])
        ref = assert_solves_alike(ik, q, twist_base, twist_rel, 0.01, error)
        held_counts.add(len(ref.clamped_joints))
    assert {0, 1, 2} <= held_counts and max(held_counts) >= 3  # the held-joint passes ran


def test_solve_equals_the_reference_at_singularities_with_the_null_space_push(
    model: RobotModel, q_arm_nominal: FloatArray
) -> None:
    rng = np.random.default_rng(22)
    params = IKParams(limit_margin_rad=0.5, limit_avoidance_gain=5.0, dls_threshold=0.3)
    limits = LimitsParams()
    ik = TaskPriorityIK(model, params, limits)
    lower, upper = np.array(limits.joint_lower_rad), np.array(limits.joint_upper_rad)
    for k in range(200):
        q_arm = q_arm_nominal.copy()
        q_arm[4] = (0.0, 1e-9, 1e-4, math.pi)[k % 4]  # wrist singularity
        if k % 5 == 0:
            q_arm[2] = 0.0  # elbow stretched out as well
        # Some joints inside the margin of a limit: the push away from it is not zero where
        # the damped solution leaves a direction free.
        near = rng.random(6) < 0.4
        side = rng.random(6) < 0.5
        depth = rng.uniform(0.0, 0.6, 6)
        q_arm = np.where(near & side, upper - depth, q_arm)
        q_arm = np.where(near & ~side, lower + depth, q_arm)
        q = np.concatenate([rng.uniform(-1, 1, 3), q_arm])
        twist_base, twist_rel, error = random_demand(rng, (0.01, 0.3, 2.0)[k % 3])
        assert_solves_alike(ik, q, twist_base, twist_rel, 0.01, error)


def test_solve_equals_the_reference_for_zero_tiny_and_huge_inputs(
    model: RobotModel, q_arm_nominal: FloatArray
) -> None:
    ik = TaskPriorityIK(model, IKParams(), LimitsParams())
    q = np.concatenate([[0.3, -0.2, 0.1], q_arm_nominal])
    zeros3, zeros6 = np.zeros(3), np.zeros(6)
    assert_solves_alike(ik, q, zeros3, zeros6, 0.01)
    assert_solves_alike(ik, q, zeros3, zeros6, 0.01, zeros6)
    assert_solves_alike(ik, q, -zeros3, -zeros6, 0.01, -zeros6)  # signed zeros
    rng = np.random.default_rng(23)
    for magnitude in (1e-300, 1e-12, 1e5, 1e6, 1.0000001e6, 1e10, 1e200, 1e300):
        for _ in range(5):
            twist_base, twist_rel, error = random_demand(rng, magnitude)
            assert_solves_alike(ik, q, twist_base, twist_rel, 0.01, error)
            assert_solves_alike(ik, q, twist_base, twist_rel, 0.01)
    for dt_s in (5e-324, 1e-300, 1e300, 1, True, np.float64(0.01)):
        assert_solves_alike(ik, q, [0.1, 0.0, 0.2], [0.05, 0, 0, 0, 0.1, 0], dt_s)
    # Large joint positions (finite, far beyond the limits): the targets are clipped.
    q_far = np.concatenate([np.zeros(3), [1e300, -1e300, 7.0, -7.0, 1e10, 0.0]])
    assert_solves_alike(ik, q_far, [0.1, 0.0, 0.2], [0.05, 0, 0, 0, 0.1, 0], 0.01)


def test_solve_equals_the_reference_for_other_frames_and_list_inputs(model: RobotModel) -> None:
    ik = TaskPriorityIK(model, IKParams(), LimitsParams(), frame="board_end")
    rng = np.random.default_rng(24)
    q_arm = model.nominal_arm_configuration()
    for _ in range(20):
        q = [0.0, 0.0, 0.0, *(q_arm + 0.2 * rng.normal(size=6)).tolist()]
        twist_base, twist_rel, error = random_demand(rng, 0.3)
        assert_solves_alike(ik, q, twist_base.tolist(), tuple(twist_rel), 0.01, error.tolist())
    # Strided views are read like their copies.
    q_strided = np.repeat(np.concatenate([np.zeros(3), q_arm]), 2)[::2]
    assert_solves_alike(ik, q_strided, np.zeros(6)[::2], np.full(12, 0.05)[::2], 0.01)


def test_damped_pseudoinverse_equals_the_reference_for_random_and_rank_deficient_matrices() -> None:
    rng = np.random.default_rng(25)
    for k in range(300):
        m, n = rng.integers(1, 8, 2)
        J = rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-3, 3)
        if k % 3 == 0 and min(m, n) > 1:
            J[rng.integers(m)] = 0.0  # rank-deficient
        if k % 7 == 0:
            J = np.zeros((m, n))
        damping, threshold = (0.05, 0.0, 1.0)[k % 3], (0.1, 0.0, 1e3, 1e-3)[k % 4]
        J_pinv, sigma_min = damped_pseudoinverse(J, damping, threshold)
        J_ref, sigma_ref = reference_damped_pseudoinverse(J, damping, threshold)
        np.testing.assert_allclose(J_pinv, J_ref, rtol=RTOL, atol=ATOL)
        assert sigma_min == pytest.approx(sigma_ref, rel=RTOL, abs=ATOL)


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        ("q", np.full(9, math.nan)),
        ("q", np.zeros(6)),
        ("q", ["a"] * 9),
        ("twist_base_des", [0.0, math.inf, 0.0]),
        ("twist_base_des", np.zeros(6)),
        ("twist_ee_rel_des", [0.0] * 5 + [-math.inf]),
        ("twist_ee_rel_des", None),
        ("pose_error_base", [math.nan] * 6),
        ("pose_error_base", np.zeros((2, 3))),
        ("dt_s", 0.0),
        ("dt_s", -0.01),
        ("dt_s", math.inf),
        ("dt_s", math.nan),
        ("dt_s", "0.01"),
        ("dt_s", np.float32(0.01)),
        ("dt_s", None),
    ],
)
def test_invalid_inputs_are_rejected_with_the_reference_message(
    model: RobotModel, q_arm_nominal: FloatArray, argument: str, value: object
) -> None:
    ik = TaskPriorityIK(model, IKParams(), LimitsParams())
    args: dict[str, Any] = {
        "q": np.concatenate([np.zeros(3), q_arm_nominal]),
        "twist_base_des": np.zeros(3),
        "twist_ee_rel_des": np.zeros(6),
        "dt_s": 0.01,
        "pose_error_base": np.zeros(6),
    }
    args[argument] = value
    with pytest.raises(LoadshareError) as expected:
        reference_solve(ik, **args)
    with pytest.raises(type(expected.value)) as raised:
        ik.solve(**args)
    assert str(raised.value) == str(expected.value)
    assert argument in str(raised.value)


def test_solve_does_not_modify_or_alias_its_inputs(
    model: RobotModel, q_arm_nominal: FloatArray
) -> None:
    ik = TaskPriorityIK(model, replace(IKParams(), limit_margin_rad=1.0), LimitsParams())
    q = np.concatenate([np.zeros(3), q_arm_nominal])
    q[3] = LimitsParams().joint_upper_rad[0] - 0.01
    twist_base, twist_rel, error = np.array([2.0, 1.0, 3.0]), np.full(6, 0.5), np.full(6, 0.1)
    inputs = [a.copy() for a in (q, twist_base, twist_rel, error)]
    result = ik.solve(q, twist_base, twist_rel, 0.01, error)
    for before, after in zip(inputs, (q, twist_base, twist_rel, error), strict=True):
        np.testing.assert_array_equal(before, after)
    arrays = (result.twist_base, result.joint_velocities_radps, result.joint_positions_target_rad)
    for a in arrays:
        assert not any(np.shares_memory(a, b) for b in (q, twist_base, twist_rel, error))
    assert not np.shares_memory(arrays[0], arrays[1]) and not np.shares_memory(arrays[1], arrays[2])
