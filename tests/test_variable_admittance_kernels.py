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
    pose = np.zeros(3)
    f = rng.normal(0.0, 10.0, 6)
    for k in range(600):
        if k % 40 == 0:
            f = rng.normal(0.0, 10.0, 6) * rng.uniform(0.0, 2.0)
            if rng.uniform() < 0.3:
                f[0] = -abs(f[0]) - 5.0  # a push (the rail)
        wrench = f + rng.normal(0.0, 0.5, 6)
        wrench_obs = rng.normal(0.0, 3.0, 3) * (rng.uniform() < 0.3)
        clearance = None if rng.uniform() < 0.2 else float(rng.uniform(0.0, 1.0))
        dt = 0.01 if rng.uniform() < 0.8 else float(rng.choice([0.005, 0.008, 0.012, 0.02]))
        twist = None if rng.uniform() < 0.2 else rng.normal(0.0, 0.5, 3)
        with_pose = rng.uniform() < 0.9
        a = ours.step(adm_ours, wrench, wrench_obs, dt, pose if with_pose else None, twist, clearance)
        b = ref.step(adm_ref, wrench, wrench_obs, dt, pose if with_pose else None, twist, clearance)
        for field in dataclasses.fields(a):
            np.testing.assert_array_equal(getattr(a, field.name), getattr(b, field.name),
                                          err_msg=f"{field.name} at step {k}")
        assert dataclasses.astuple(ours.last_balance) == dataclasses.astuple(ref.last_balance), k
        assert (ours.intent_level, ours.applied_level, ours.tank_energy_j, ours.tank_min_j) == (
            ref.intent_level, ref.applied_level, ref.tank_energy_j, ref.tank_min_j), k
        np.testing.assert_array_equal(ours.damping_base, ref.damping_base)
        np.testing.assert_array_equal(adm_ours.state.twist_base, adm_ref.state.twist_base)
        np.testing.assert_array_equal(adm_ours.state.x_error, adm_ref.state.x_error)
        pose = pose + np.concatenate([rng.normal(0.0, 0.01, 2), rng.normal(0.0, 0.01, 1)])


def test_the_per_axis_integrals_equal_the_numpy_reference_to_the_bit() -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        n = int(rng.integers(1, 4))
        args = (rng.normal(0.0, 1.0, n), rng.normal(0.0, 20.0, n), rng.uniform(0.05, 3.0, n),
                rng.uniform(0.05, 100.0, n), rng.uniform(0.5, 200.0, n))
        h = float(rng.uniform(0.001, 0.05))
        for x, y in zip(step_integrals(*args, h), reference_step_integrals(*args, h), strict=True):
            np.testing.assert_array_equal(x, y)
