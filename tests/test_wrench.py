"""F/T pipeline: adjoint, gravity compensation, deadband, low-pass, saturation vs closed forms.

The last section (formerly test_wrench_fast.py) checks the plain-float pipeline against its numpy
implementation before the per-step cost was cut (tests/reference/wrench_reference.py:
``ReferenceWrenchPipeline``, ``reference_continuous_deadband``). Both get the same seeded random
sequences of readings — inside and beyond the deadband, saturated on one axis, NaN and Inf entries,
exactly zero — at random wrist orientations (rotations, rotations off by rounding, arbitrary
matrices), lever arms and measured dt (0, negative, jittered, long), for several parameter sets.
The elementwise stages (tare, gravity, compensation, fault flags) agree bit for bit; the rotation to
the control frame sums the same products as numpy's ``R @ v``, whose BLAS kernel may add them in
another order, so the stages after it agree to 1e-12 of the wrench's scale.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from loadshare.errors import InputError
from loadshare.params import WrenchParams
from loadshare.wrench import WrenchPipeline, continuous_deadband
from reference.wrench_floats import FloatsWrenchPipeline
from reference.wrench_floats import _deadband as floats_deadband
from reference.wrench_reference import ReferenceWrenchPipeline, reference_continuous_deadband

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


# --------------------------------------------------------------------------------------------------
# equal to the numpy implementation it replaced (tests/reference/wrench_reference.py)
# --------------------------------------------------------------------------------------------------
FloatArray = NDArray[np.float64]
TOL = 1e-12


# --------------------------------------------------------------------------------------------------
# the comparison with the reference: helpers
# --------------------------------------------------------------------------------------------------
PARAMS = {
    "thesis": WrenchParams(),
    "no_filter": WrenchParams(lowpass_cutoff_hz=0.0),
    "no_payload": WrenchParams(payload_mass_kg=0.0),
    "no_deadband": WrenchParams(deadband_force_n=0.0, deadband_torque_nm=0.0),
    "wide_band_fast_filter": WrenchParams(
        deadband_force_n=20.0, deadband_torque_nm=3.0, lowpass_cutoff_hz=200.0,
        payload_com_m=(0.03, -0.02, 0.12), saturation_fraction=0.5,
    ),
}  # fmt: skip


def _same_bits(new: FloatArray, ref: FloatArray) -> bool:
    return new.dtype == ref.dtype and new.shape == ref.shape and new.tobytes() == ref.tobytes()


def _close(new: FloatArray, ref: FloatArray, scale: float) -> bool:
    """Equal within 1e-12 relative, or 1e-12 of ``scale`` (the inputs' size) near zero."""
    if not (np.array_equal(np.isnan(new), np.isnan(ref)) and new.shape == ref.shape):
        return False
    ok = np.isnan(ref) | (np.abs(new - ref) <= TOL * np.maximum(np.abs(ref), scale))
    return bool(np.all(ok))


def _rotation(rng: np.random.Generator) -> FloatArray:
    R = Rotation.from_rotvec(rng.normal(size=3) * rng.choice([1e-9, 1.0, 3.0])).as_matrix()
    kind = rng.integers(4)
    if kind == 1:  # a rotation off by rounding: not orthonormal
        R = R + rng.normal(size=(3, 3)) * 1e-15
    elif kind == 2:  # any matrix at all (the pipeline does not require a rotation)
        R = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-3, 3)
    T = np.eye(4)
    T[:3, :3] = R
    return T[:3, :3]  # a non-contiguous view, as the controller passes


def _random_reading(rng: np.random.Generator, limits: FloatArray) -> FloatArray:
    kind = rng.integers(8)
    if kind == 0:
        return np.zeros(6)
    w = rng.normal(size=6) * limits * rng.choice([1e-4, 1e-2, 0.1, 0.4])
    if kind == 1:  # saturated on one axis (or exactly at the limit, which is not saturated)
        i = rng.integers(6)
        w[i] = limits[i] * rng.choice([-1.0, 1.0]) * rng.choice([1.0, 1.0 + 1e-12, 1.5, 1e6])
    elif kind == 2:
        w[rng.integers(6)] = rng.choice([math.nan, math.inf, -math.inf])
    return w


def _tare_both(rng: np.random.Generator, new: WrenchPipeline,
               ref: ReferenceWrenchPipeline | FloatsWrenchPipeline) -> None:
    """Tare both at a random wrist pose with a reading near the payload's weight; same bias."""
    R0 = _rotation(rng)
    tare_reading = ref.gravity_wrench_ft(R0) + rng.normal(size=6)
    new.tare(tare_reading, R0)
    ref.tare(tare_reading, R0)
    assert _same_bits(new.bias_ft, ref.bias_ft)


def _dt(rng: np.random.Generator) -> float:
    return float(rng.choice([0.01 + rng.normal() * 1e-4, 0.0, -0.01, 1e-7, 0.5, 1e3, 0.002]))


# --------------------------------------------------------------------------------------------------
# the comparison with the reference: tests
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(PARAMS))
def test_process_equals_the_reference_over_random_readings_poses_and_dt(name: str) -> None:
    params = PARAMS[name]
    rng = np.random.default_rng(sorted(PARAMS).index(name))
    new, ref = WrenchPipeline(params), ReferenceWrenchPipeline(params)
    limits = ref._limits.copy()
    _tare_both(rng, new, ref)
    faults, scale = 0, 0.0
    for k in range(1500):
        R = _rotation(rng)
        r = rng.normal(size=3) * rng.choice([0.0, 0.05, 1.0])
        w, dt = _random_reading(rng, limits), _dt(rng)
        got, expected = new.process(w, R, r, dt), ref.process(w, R, r, dt)
        assert (got.saturated, got.non_finite) == (expected.saturated, expected.non_finite)
        assert _same_bits(got.raw_compensated, expected.raw_compensated)
        assert _same_bits(new.gravity_wrench_ft(R), ref.gravity_wrench_ft(R))
        if not expected.fault:  # the size of the terms R @ v sums (the low-pass remembers it)
            size = float(np.abs(expected.raw_compensated).max()) * float(np.abs(R).max())
            scale = max(scale, size * (1.0 + float(np.abs(r).max())))
        for field in ("wrench_grasp", "wrench_grasp_unfiltered"):
            a, b = getattr(got, field), getattr(expected, field)
            assert _close(a, b, scale), (k, field, a.tolist(), b.tolist())
        faults += got.fault
        if k % 500 == 499:
            new.reset()
            ref.reset()
            scale = 0.0
    assert 100 < faults < 1000  # the sequence did exercise the fault path, and not only that


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_the_compiled_step_equals_the_python_floats_it_replaced_to_the_bit(name: str) -> None:
    # issue 16, session 16: tests/reference/wrench_floats.py is the Python-float pipeline before
    # the compiled step; every output and the filter's state after it, bit for bit
    params = PARAMS[name]
    rng = np.random.default_rng(50 + sorted(PARAMS).index(name))
    new, old = WrenchPipeline(params), FloatsWrenchPipeline(params)
    limits = np.array(old._limits)
    _tare_both(rng, new, old)
    outcomes = {"ok": 0, "fault": 0}
    for k in range(1500):
        R = _rotation(rng)
        r = rng.normal(size=3) * rng.choice([0.0, 0.05, 1.0])
        w, dt = _random_reading(rng, limits), _dt(rng)
        got, expected = new.process(w, R, r, dt), old.process(w, R, r, dt)
        assert (got.saturated, got.non_finite) == (expected.saturated, expected.non_finite)
        for field in ("wrench_grasp", "raw_compensated", "wrench_grasp_unfiltered"):
            assert _same_bits(getattr(got, field), getattr(expected, field)), (k, field)
        assert _same_bits(new.gravity_wrench_ft(R), old.gravity_wrench_ft(R))
        assert _same_bits(new._filtered, np.array(old._filtered))
        assert not np.shares_memory(got.wrench_grasp, new._filtered)
        outcomes["fault" if expected.fault else "ok"] += 1
        if k % 500 == 499:
            new.reset()
            old.reset()
    assert outcomes["ok"] > 500 and outcomes["fault"] > 100


def test_the_deadband_is_exactly_zero_inside_the_band_and_equals_the_reference_outside() -> None:
    rng = np.random.default_rng(7)
    for _ in range(2000):
        n = int(rng.integers(0, 8))
        v = rng.normal(size=n) * 10.0 ** rng.uniform(-5, 5)
        width = float(rng.choice([0.0, 1e-3, 1.0, 50.0]) * rng.uniform(0.5, 2.0))
        got, expected = continuous_deadband(v, width), reference_continuous_deadband(v, width)
        assert _same_bits(got, np.array(floats_deadband(v.tolist(), width), dtype=np.float64))
        if np.linalg.norm(v) <= width * (1.0 - 1e-12):
            assert _same_bits(got, expected)  # +0.0 everywhere
        else:
            assert _close(got, expected, float(np.abs(v).max(initial=0.0)))


def _outcome(call: Callable[[], object]) -> object:
    try:
        call()
    except (InputError, TypeError) as exc:
        return type(exc), str(exc)
    return None


R_OK, P_OK = np.eye(3), np.zeros(3)


@pytest.mark.parametrize(
    ("method", "args"),
    [
        ("process", (np.zeros(5), R_OK, P_OK, 0.01)),
        ("process", ("abc", R_OK, P_OK, 0.01)),
        ("process", (np.zeros(6), np.eye(4), P_OK, 0.01)),
        ("process", (np.zeros(6), [[1, 0, 0], [0, 1, 0], [0, 0, "z"]], P_OK, 0.01)),
        ("process", (np.zeros(6), R_OK, np.zeros(2), 0.01)),
        ("process", (np.zeros(6), np.diag([1.0, math.nan, 1.0]), P_OK, 0.01)),
        ("process", (np.zeros(6), R_OK, [0.0, math.inf, 0.0], 0.01)),
        ("process", (np.zeros(6), R_OK, P_OK, math.nan)),
        ("process", (np.zeros(6), R_OK, P_OK, -math.inf)),
        ("process", (np.zeros(6), R_OK, P_OK, None)),  # math.isfinite raises TypeError
        ("process", (np.zeros(6), np.diag([1.0, math.nan, 1.0]), P_OK, None)),
        ("tare", ([0.0, 0.0, math.nan, 0.0, 0.0, 0.0], R_OK)),
        ("tare", ([0.0, 0.0, 400.0, 0.0, 0.0, 0.0], R_OK)),
        ("tare", ([0.0, 0.0, 0.0, 0.0, -28.6, 0.0], R_OK)),
        ("tare", (np.zeros(6), np.eye(2))),
        ("tare", (np.zeros(7), R_OK)),
        ("gravity_wrench_ft", (np.zeros((3,)),)),
    ],
)
def test_bad_inputs_fail_with_the_reference_error_and_message(method: str, args: tuple) -> None:
    new, ref = WrenchPipeline(WrenchParams()), ReferenceWrenchPipeline(WrenchParams())
    expected = _outcome(lambda: getattr(ref, method)(*args))
    assert expected is not None
    assert _outcome(lambda: getattr(new, method)(*args)) == expected
