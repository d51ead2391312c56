"""The scalar variable admittance (issue 16) equals the numpy law it replaced (tests/reference), to the
bit, on seeded random pulls, pushes (the rail), obstacle levels, a draining tank and undamped axes
(with the light band and the fall window off, the law the reference implements)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from loadshare.admittance import TwoMassAdmittance
from loadshare.params import AdmittanceParams, VariableAdmittanceParams
from loadshare.variable_admittance import VariableAdmittance, step_integrals
from reference.variable_admittance import VariableAdmittance as ReferenceAdmittance
from reference.variable_admittance import step_integrals as reference_step_integrals

CASES = [
    {},
    {"tank_initial_j": 0.05, "tank_min_j": 0.04},  # the tank cannot pay: thesis damping at once
    {"push_engage_force_n": 2.0, "push_release_force_n": 1.0},  # the rail engages often
    {"push_lateral_stiffness_npm": 0.0, "push_yaw_stiffness_nmprad": 0.0},  # no rail
]


def _assert_same_step(ours: object, ref: object, a: object, b: object, k: int) -> None:
    """The two steps' results, balances, levels, tank and damping equal to the bit."""
    for field in dataclasses.fields(a):  # type: ignore[arg-type]
        np.testing.assert_array_equal(getattr(a, field.name), getattr(b, field.name),
                                      err_msg=f"{field.name} at step {k}")
    assert dataclasses.astuple(ours.last_balance) == dataclasses.astuple(ref.last_balance), k  # type: ignore[attr-defined]
    names = ("intent_level", "applied_level", "tank_energy_j", "tank_min_j")
    assert [getattr(ours, n) for n in names] == [getattr(ref, n) for n in names], k
    np.testing.assert_array_equal(ours.damping_base, ref.damping_base)  # type: ignore[attr-defined]


def _law_inputs(rng: np.random.Generator, n: int, every: int, dts: list[float],
                signed_zeros: bool = False):
    """``n`` steps' inputs of the law (wrench, F_obs, dt, pose or None, twist or None,
    clearance or None), the pull redrawn every ``every`` steps (a push now and then: the rail),
    the pose drifting; with ``signed_zeros`` an F_obs of (−0.0, 0.0, −0.0) now and then."""
    pose = np.zeros(3)
    f = rng.normal(0.0, 10.0, 6)
    for k in range(n):
        if k % every == 0:
            f = rng.normal(0.0, 10.0, 6) * rng.uniform(0.0, 2.0)
            if rng.uniform() < 0.3:
                f[0] = -abs(f[0]) - 5.0  # a push (the rail)
        wrench = f + rng.normal(0.0, 0.5, 6)
        wrench_obs = rng.normal(0.0, 3.0, 3) * (rng.uniform() < 0.3)
        if signed_zeros and rng.uniform() < 0.2:
            wrench_obs = np.array([-0.0, 0.0, -0.0])
        clearance = None if rng.uniform() < 0.2 else float(rng.uniform(0.0, 1.0))
        dt = dts[0] if rng.uniform() < 0.8 else float(rng.choice(dts[1:]))
        twist = None if rng.uniform() < 0.2 else rng.normal(0.0, 0.5, 3)
        with_pose = rng.uniform() < 0.9
        yield k, (wrench, wrench_obs, dt, pose if with_pose else None, twist, clearance)
        pose = pose + np.concatenate([rng.normal(0.0, 0.01, 2), rng.normal(0.0, 0.01, 1)])


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("case", range(len(CASES)))
def test_the_scalar_law_equals_the_numpy_reference_to_the_bit(seed: int, case: int) -> None:
    rng = np.random.default_rng(seed)
    # the reference is the law with the lightness at every frequency (light_band_time_s 0) and the
    # fall followed over the short window only (fall_window_s 0)
    off = {"light_band_time_s": (0.0, 0.0, 0.0), "fall_window_s": 0.0}
    params = AdmittanceParams(variable=VariableAdmittanceParams(**off, **CASES[case]))  # type: ignore[arg-type]
    if seed % 3 == 2:  # an undamped base axis has nothing to scale
        params = dataclasses.replace(params, damping_base=(20.0, 10.0, 0.0, 0.0, 0.0, 4.0))
    ours, ref = VariableAdmittance(params), ReferenceAdmittance(params)
    adm_ours, adm_ref = TwoMassAdmittance(params), TwoMassAdmittance(params)
    for k, inputs in _law_inputs(rng, 600, 40, [0.01, 0.005, 0.008, 0.012, 0.02]):
        _assert_same_step(ours, ref, ours.step(adm_ours, *inputs), ref.step(adm_ref, *inputs), k)
        np.testing.assert_array_equal(adm_ours.state.twist_base, adm_ref.state.twist_base)
        np.testing.assert_array_equal(adm_ours.state.x_error, adm_ref.state.x_error)


def test_the_per_axis_integrals_equal_the_numpy_reference_to_the_bit() -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        n = int(rng.integers(1, 4))
        args = (rng.normal(0.0, 1.0, n), rng.normal(0.0, 20.0, n), rng.uniform(0.05, 3.0, n),
                rng.uniform(0.05, 100.0, n), rng.uniform(0.5, 200.0, n))
        h = float(rng.uniform(0.001, 0.05))
        for x, y in zip(step_integrals(*args, h), reference_step_integrals(*args, h), strict=True):
            np.testing.assert_array_equal(x, y)


GLUE_CASES = [
    {},  # the defaults: the light band and the fall window on
    {"tank_initial_j": 0.3, "tank_min_j": 0.25, "harvest_fraction": 0.1},  # refusals
    {"light_band_time_s": (0.0, 0.0, 0.0)},  # the law without the band
    {"fall_window_s": 0.02},  # the window's other branch (fall not longer than the short one)
]


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("case", range(len(GLUE_CASES)))
def test_the_compiled_law_step_equals_the_python_glue_it_replaced_to_the_bit(
    seed: int, case: int
) -> None:
    """Session 13: the schedule, the window, the base step and the tank in one compiled call, against
    the Python of session 12 (tests/reference/variable_admittance_glue.py): 5000 steps with a
    parameter change at step 200 (its sums summed afresh; again 4096 steps later, by the count) and a
    reset at 4700; at 200 Hz the long window outgrows its ring's first 64 rows."""
    from reference.variable_admittance_glue import VariableAdmittance as GlueAdmittance

    rng = np.random.default_rng(100 + seed)
    params = AdmittanceParams(variable=VariableAdmittanceParams(**GLUE_CASES[case]))  # type: ignore[arg-type]
    ours, ref = VariableAdmittance(params), GlueAdmittance(params)
    adm_ours, adm_ref = TwoMassAdmittance(params), TwoMassAdmittance(params)
    pose = np.zeros(3)
    f = rng.normal(0.0, 10.0, 6)
    for k in range(5000):
        if k % 60 == 0:
            f = rng.normal(0.0, 8.0, 6) * rng.uniform(0.0, 2.0)
            if rng.uniform() < 0.3:
                f[0] = -abs(f[0]) - 5.0  # a push (the rail)
        if k == 200:  # a runtime change: the level and the tank carry over
            changed = dataclasses.replace(params.variable, fall_time_s=0.9, level_window_s=0.08)
            params2 = dataclasses.replace(params, variable=changed)
            ours.set_params(params2)
            ref.set_params(params2)
        if k == 4700:
            ours.reset()
            ref.reset()
        wrench = f + rng.normal(0.0, 0.5, 6)
        wrench_obs = rng.normal(0.0, 3.0, 3) * (rng.uniform() < 0.3)
        clearance = None if rng.uniform() < 0.2 else float(rng.uniform(0.0, 1.0))
        dt = 0.005 if rng.uniform() < 0.8 else float(rng.choice([0.004, 0.008, 0.012, 0.02]))
        twist = None if rng.uniform() < 0.2 else rng.normal(0.0, 0.5, 3)
        with_pose = rng.uniform() < 0.9
        inputs = (wrench, wrench_obs, dt, pose if with_pose else None, twist, clearance)
        _assert_same_step(ours, ref, ours.step(adm_ours, *inputs), ref.step(adm_ref, *inputs), k)
        np.testing.assert_array_equal(ours.light_actuator, ref.light_actuator)
        assert ours.on_rail == ref.on_rail
        np.testing.assert_array_equal(adm_ours.state.twist_base, adm_ref.state.twist_base)
        pose = pose + np.concatenate([rng.normal(0.0, 0.01, 2), rng.normal(0.0, 0.01, 1)])
    assert ours._window.shape[0] > 64 or GLUE_CASES[case].get("fall_window_s") == 0.02


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("case", range(len(CASES)))
def test_the_one_compiled_call_equals_the_step_call_by_call(seed: int, case: int) -> None:
    """Session 15: the constant-gain step, the law and the base twist in one compiled call
    (``variable_step``) against the same step call by call (``_step_in_python``: the admittance's
    own step, ``law_step``, ``set_base_twist``): every state and result to the bit, signed zeros
    included (F_obs of −0.0 plus the rail's zero is +0.0 in both)."""
    rng = np.random.default_rng(200 + seed)
    params = AdmittanceParams(variable=VariableAdmittanceParams(**CASES[case]))  # type: ignore[arg-type]
    ours, ref = VariableAdmittance(params), VariableAdmittance(params)
    adm_ours, adm_ref = TwoMassAdmittance(params), TwoMassAdmittance(params)
    on_rail = 0
    for k, inputs in _law_inputs(rng, 800, 50, [0.01, 0.0005, 0.005, 0.012, 0.5],
                                 signed_zeros=True):
        wrench, wrench_obs, dt, pose, twist, clearance = inputs
        args = (wrench, wrench_obs, dt, pose, None if twist is None else twist.copy(), clearance)
        a = ours._step_compiled(adm_ours, *args)
        b = ref._step_in_python(adm_ref, *args)
        _assert_same_step(ours, ref, a, b, k)
        assert adm_ours.state_vector.tobytes() == adm_ref.state_vector.tobytes(), k
        assert ours._band.tobytes() == ref._band.tobytes() and ours.on_rail == ref.on_rail, k
        np.testing.assert_array_equal(ours._window, ref._window)
        np.testing.assert_array_equal(ours._state, ref._state)
        on_rail += ours.on_rail
    if case == 2:  # the rail engages often: its wrench entered the compared steps
        assert on_rail > 20

def test_a_step_that_is_not_finite_still_raises_as_the_admittance_does() -> None:
    """NaN inputs take the step call by call, whose checks raise (and the controller stops)."""
    from loadshare.errors import InputError

    params = AdmittanceParams()
    ours, adm = VariableAdmittance(params), TwoMassAdmittance(params)
    with pytest.raises(InputError, match="wrench_ext"):
        ours.step(adm, np.array([np.nan, 0, 0, 0, 0, 0.0]), np.zeros(3), 0.01, np.zeros(3))
    with pytest.raises(InputError, match="wrench_obs"):
        ours.step(adm, np.zeros(6), np.array([0.0, np.inf, 0.0]), 0.01, np.zeros(3))
    with pytest.raises(InputError, match="dt_s"):
        ours.step(adm, np.zeros(6), np.zeros(3), float("nan"), np.zeros(3))


def test_a_pose_that_is_not_finite_leaves_the_state_as_the_step_call_by_call_does() -> None:
    """A NaN pose with the rail engaged: the step raises on F_obs (the rail's NaN) as the admittance
    does, and the admittance's state is left as it was (no NaN written into it)."""
    from loadshare.errors import InputError

    params = AdmittanceParams(variable=VariableAdmittanceParams(**CASES[2]))  # type: ignore[arg-type]
    for path in ("step", "_step_in_python"):
        law, adm = VariableAdmittance(params), TwoMassAdmittance(params)
        pull = np.array([-8.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # a push: the rail engages while backing
        for _ in range(200):
            law.step(adm, pull, np.zeros(3), 0.01, np.zeros(3))
        assert law.on_rail
        before = adm.state_vector.copy()
        with pytest.raises(InputError, match="wrench_obs"):
            getattr(law, path)(adm, pull, np.zeros(3), 0.01, np.array([np.nan, 0.0, 0.0]),
                               None, None)
        np.testing.assert_array_equal(adm.state_vector, before)
