"""F/T pipeline: adjoint, gravity compensation, deadband, low-pass, saturation vs closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from loadshare.errors import InputError
from loadshare.params import WrenchParams
from loadshare.wrench import WrenchPipeline, continuous_deadband

# no gravity, no deadband, no filter: the pipeline is just the adjoint
BARE = WrenchParams(
    payload_mass_kg=0.0, deadband_force_n=0.0, deadband_torque_nm=0.0, lowpass_cutoff_hz=0.0
)
DT = 0.01


def _rz(deg: float) -> np.ndarray:
    return Rotation.from_euler("z", deg, degrees=True).as_matrix()


def _reading(
    R_base_ft: np.ndarray,
    mass: float,
    com_ft: np.ndarray,
    g: float,
    extra_ft: np.ndarray,
    bias_ft: np.ndarray,
) -> np.ndarray:
    """What the sensor would read: bias + payload weight (written here from physics) + extra."""
    f = R_base_ft.T @ np.array([0.0, 0.0, -mass * g])
    return bias_ft + np.concatenate([f, np.cross(com_ft, f)]) + extra_ft


def test_pure_force_at_a_lever_arm_gives_the_expected_moment_in_the_control_frame() -> None:
    pipe = WrenchPipeline(BARE)
    # sensor yawed +90°: its x axis is the base's y axis. 2 N along sensor x = 2 N along base y.
    # sensor origin 0.3 m behind the grasp (base x): about the grasp
    # m = r × f = (-0.3, 0, 0) × (0, 2, 0).
    out = pipe.process([2.0, 0, 0, 0, 0, 0], _rz(90), [-0.3, 0.0, 0.0], DT)
    np.testing.assert_allclose(out.wrench_grasp, [0, 2.0, 0, 0, 0, -0.6], atol=1e-15)
    assert not out.fault


def test_adjoint_preserves_the_power_of_any_rigid_twist() -> None:
    rng = np.random.default_rng(11)
    pipe = WrenchPipeline(BARE)
    for _ in range(20):
        R = Rotation.random(random_state=rng).as_matrix()
        r = rng.normal(size=3)  # p_ft - p_grasp, base axes
        w_ft = rng.normal(size=6) * 3
        res = pipe.process(w_ft, R, r, DT)
        assert not res.fault
        out = res.wrench_grasp
        v_grasp, omega = rng.normal(size=(2, 3))
        v_ft = v_grasp + np.cross(omega, r)  # velocity of the sensor origin, base axes
        power_at_sensor = (R @ w_ft[:3]) @ v_ft + (R @ w_ft[3:]) @ omega
        assert out[:3] @ v_grasp + out[3:] @ omega == pytest.approx(
            power_at_sensor, rel=1e-12, abs=1e-12
        )


def test_adjoint_of_a_pure_torque_has_no_force() -> None:
    rng = np.random.default_rng(12)
    R = Rotation.random(random_state=rng).as_matrix()
    out = (
        WrenchPipeline(BARE)
        .process([0, 0, 0, 1.0, -2.0, 3.0], R, [0.4, -0.1, 0.2], DT)
        .wrench_grasp
    )
    np.testing.assert_array_equal(out[:3], 0.0)
    np.testing.assert_allclose(out[3:], R @ [1.0, -2.0, 3.0], atol=1e-15)


def test_payload_reads_zero_at_random_wrist_orientations_after_a_tare_at_another() -> None:
    rng = np.random.default_rng(13)
    params = WrenchParams(
        payload_mass_kg=2.3,
        payload_com_m=(0.01, -0.02, 0.08),
        deadband_force_n=0.0,
        deadband_torque_nm=0.0,
        lowpass_cutoff_hz=0.0,
    )
    com, g = np.array(params.payload_com_m), params.gravity_mps2
    bias = rng.normal(size=6) * 3
    pipe = WrenchPipeline(params)
    R0 = Rotation.random(random_state=rng).as_matrix()
    pipe.tare(_reading(R0, 2.3, com, g, np.zeros(6), bias), R0)
    for _ in range(20):
        R = Rotation.random(random_state=rng).as_matrix()
        out = pipe.process(_reading(R, 2.3, com, g, np.zeros(6), bias), R, [0.0, 0.0, 0.1], DT)
        np.testing.assert_allclose(out.raw_compensated, 0.0, atol=1e-12)
        np.testing.assert_allclose(out.wrench_grasp, 0.0, atol=1e-12)
        # a human wrench on top comes through unchanged (sensor axes, before the adjoint)
        human = rng.normal(size=6) * 5
        out = pipe.process(_reading(R, 2.3, com, g, human, bias), R, [0.0, 0.0, 0.1], DT)
        np.testing.assert_allclose(out.raw_compensated, human, atol=1e-12)


def test_without_gravity_compensation_a_turned_payload_reads_its_weight_change() -> None:
    # tare with the sensor upright, then turn it upside down: the 2.3 kg payload's weight flips in
    # sensor axes. With the model the pipeline removes it; with payload_mass_kg = 0 it stays.
    R_up, R_down = np.eye(3), Rotation.from_euler("x", 180, degrees=True).as_matrix()
    com, g = np.zeros(3), 9.81
    for mass, expected_fz in ((2.3, 0.0), (0.0, -2 * 2.3 * 9.81)):
        params = WrenchParams(
            payload_mass_kg=mass,
            payload_com_m=(0, 0, 0),
            deadband_force_n=0.0,
            deadband_torque_nm=0.0,
            lowpass_cutoff_hz=0.0,
        )
        pipe = WrenchPipeline(params)
        pipe.tare(_reading(R_up, 2.3, com, g, np.zeros(6), np.zeros(6)), R_up)
        out = pipe.process(
            _reading(R_down, 2.3, com, g, np.zeros(6), np.zeros(6)), R_down, np.zeros(3), DT
        )
        assert out.wrench_grasp[2] == pytest.approx(expected_fz, abs=1e-12)


def test_human_pulling_forward_reads_positive_x_reduced_by_the_deadband() -> None:
    rng = np.random.default_rng(14)
    params = WrenchParams(payload_mass_kg=0.0, deadband_force_n=1.0, lowpass_cutoff_hz=0.0)
    R = Rotation.random(random_state=rng).as_matrix()
    pull_base = np.array([5.0, 0.0, 0.0])
    out = WrenchPipeline(params).process([*(R.T @ pull_base), 0, 0, 0], R, np.zeros(3), DT)
    np.testing.assert_allclose(out.wrench_grasp, [4.0, 0, 0, 0, 0, 0], atol=1e-12)


def test_deadband_is_continuous_at_the_threshold_and_zero_inside() -> None:
    rng = np.random.default_rng(15)
    d = 1.0
    for u in rng.normal(size=(10, 3)):
        u = u / np.linalg.norm(u)
        below = continuous_deadband(u * d * (1 - 1e-9), d)
        above = continuous_deadband(u * d * (1 + 1e-9), d)
        assert np.linalg.norm(above - below) < 1e-8
        np.testing.assert_array_equal(below, 0.0)
        np.testing.assert_array_equal(continuous_deadband(u * 0.3, d), 0.0)
        out = continuous_deadband(u * 3.5, d)
        np.testing.assert_allclose(out, u * 2.5, atol=1e-15)  # norm shrinks by d, direction kept


def test_force_and_torque_deadbands_act_separately() -> None:
    params = WrenchParams(
        payload_mass_kg=0.0, deadband_force_n=1.0, deadband_torque_nm=0.1, lowpass_cutoff_hz=0.0
    )
    out = (
        WrenchPipeline(params)
        .process([0.5, 0, 0, 0, 0, 0.3], np.eye(3), np.zeros(3), DT)
        .wrench_grasp
    )
    np.testing.assert_allclose(out, [0, 0, 0, 0, 0, 0.2], atol=1e-15)


def test_lowpass_step_response_equals_one_minus_exp_at_the_sample_times() -> None:
    rng = np.random.default_rng(16)
    fc = 10.0
    params = WrenchParams(
        payload_mass_kg=0.0, deadband_force_n=0.0, deadband_torque_nm=0.0, lowpass_cutoff_hz=fc
    )
    pipe = WrenchPipeline(params)
    t = 0.0
    step = np.array([3.0, -1.0, 2.0, 0.5, 0.2, -0.4])
    for dt in rng.uniform(0.005, 0.015, 60):  # jittered measured dt
        t += dt
        out = pipe.process(step, np.eye(3), np.zeros(3), float(dt)).wrench_grasp
        np.testing.assert_allclose(
            out, step * (1 - math.exp(-2 * math.pi * fc * t)), rtol=1e-12, atol=1e-14
        )


def test_zero_cutoff_passes_the_input_straight_through() -> None:
    pipe = WrenchPipeline(BARE)
    out = pipe.process([3.0, 0, 0, 0, 0, 0], np.eye(3), np.zeros(3), DT)
    np.testing.assert_array_equal(out.wrench_grasp, [3.0, 0, 0, 0, 0, 0])


@pytest.mark.parametrize("axis", range(6))
def test_saturation_is_detected_on_each_axis_and_does_not_reach_the_output(axis: int) -> None:
    params = WrenchParams(payload_mass_kg=0.0, lowpass_cutoff_hz=5.0)
    limit = (300.0 if axis < 3 else 30.0) * params.saturation_fraction
    normal = np.array([4.0, -3.0, 2.0, 0.5, 0.4, -0.3])
    clean, faulty = WrenchPipeline(params), WrenchPipeline(params)
    for pipe in (clean, faulty):
        pipe.process(normal, np.eye(3), np.zeros(3), DT)
    for sign in (1.0, -1.0):
        bad = normal.copy()
        bad[axis] = sign * limit * 1.01
        out = faulty.process(bad, np.eye(3), np.zeros(3), DT)
        assert out.saturated and out.fault
        np.testing.assert_array_equal(out.wrench_grasp, 0.0)
        ok = normal.copy()
        ok[axis] = sign * limit * 0.99
        assert not WrenchPipeline(params).process(ok, np.eye(3), np.zeros(3), DT).saturated
    # the filter never saw the saturated readings: both pipelines continue identically
    np.testing.assert_array_equal(
        faulty.process(normal, np.eye(3), np.zeros(3), DT).wrench_grasp,
        clean.process(normal, np.eye(3), np.zeros(3), DT).wrench_grasp,
    )


def test_non_finite_reading_is_a_fault_and_does_not_reach_the_output() -> None:
    params = WrenchParams(payload_mass_kg=0.0, lowpass_cutoff_hz=5.0)
    clean, faulty = WrenchPipeline(params), WrenchPipeline(params)
    normal = np.array([4.0, 0, 0, 0, 0, 0])
    clean.process(normal, np.eye(3), np.zeros(3), DT)
    faulty.process(normal, np.eye(3), np.zeros(3), DT)
    out = faulty.process([np.nan, 0, 0, 0, 0, 0], np.eye(3), np.zeros(3), DT)
    assert out.non_finite and out.fault and not out.saturated
    np.testing.assert_array_equal(out.wrench_grasp, 0.0)
    np.testing.assert_array_equal(
        faulty.process(normal, np.eye(3), np.zeros(3), DT).wrench_grasp,
        clean.process(normal, np.eye(3), np.zeros(3), DT).wrench_grasp,
    )


def test_reset_clears_the_filter_but_keeps_the_bias() -> None:
    params = WrenchParams(
        payload_mass_kg=0.0, deadband_force_n=0.0, deadband_torque_nm=0.0, lowpass_cutoff_hz=10.0
    )
    pipe = WrenchPipeline(params)
    pipe.tare([1.0, 2.0, 3.0, 0, 0, 0], np.eye(3))
    for _ in range(50):
        pipe.process([11.0, 2.0, 3.0, 0, 0, 0], np.eye(3), np.zeros(3), DT)
    pipe.reset()
    np.testing.assert_array_equal(pipe.bias_ft, [1.0, 2.0, 3.0, 0, 0, 0])
    out = pipe.process([11.0, 2.0, 3.0, 0, 0, 0], np.eye(3), np.zeros(3), DT).wrench_grasp
    assert out[0] == pytest.approx(10.0 * (1 - math.exp(-2 * math.pi * 10.0 * DT)), rel=1e-12)


def test_tare_rejects_saturated_or_non_finite_readings() -> None:
    pipe = WrenchPipeline(WrenchParams())
    with pytest.raises(InputError, match="wrench_ft"):
        pipe.tare([0, 0, 299.0, 0, 0, 0], np.eye(3))
    with pytest.raises(InputError, match="wrench_ft"):
        pipe.tare([0, 0, np.inf, 0, 0, 0], np.eye(3))
    np.testing.assert_array_equal(pipe.bias_ft, 0.0)


def test_malformed_inputs_raise_input_error() -> None:
    pipe = WrenchPipeline(WrenchParams())
    with pytest.raises(InputError, match="wrench_ft"):
        pipe.process([0.0] * 5, np.eye(3), np.zeros(3), DT)
    with pytest.raises(InputError, match="R_base_ft"):
        pipe.process([0.0] * 6, np.eye(2), np.zeros(3), DT)
    with pytest.raises(InputError, match="dt_s"):
        pipe.process([0.0] * 6, np.eye(3), np.zeros(3), math.nan)
