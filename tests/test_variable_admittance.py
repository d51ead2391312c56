"""The variable base admittance (issue 14): the damping law, its bounds, the tank, passivity, checks."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from loadshare.admittance import TwoMassAdmittance
from loadshare.errors import ParameterError
from loadshare.params import (
    AdmittanceParams,
    ControllerParams,
    ObstacleParams,
    VariableAdmittanceParams,
    from_dict,
)
from loadshare.safety.param_check import ParameterRamp, require_stable
from loadshare.variable_admittance import (
    VariableAdmittance,
    fall_drive,
    obstacle_level,
    step_integrals,
    variable_enabled,
)

DT = 0.01
_M_TH = np.array([0.1, 0.1, 0.1])  # the thesis base mass on x, y, yaw
_D_TH = np.array([20.0, 10.0, 4.0])  # and damping
BAND = {"light_band_time_s": (0.12, 0.32, 0.32)}  # the defaults: 1.3, 0.5, 0.5 Hz
OFF = {"light_band_time_s": (0.0, 0.0, 0.0), "fall_window_s": 0.0}  # at every frequency, no rounding


def _params(**variable: object) -> AdmittanceParams:
    return AdmittanceParams(variable=VariableAdmittanceParams(**variable))  # type: ignore[arg-type]


def _controller_params(**variable: object) -> ControllerParams:
    return ControllerParams(admittance=_params(**variable))


def test_the_law_is_on_by_default_for_the_field_model_and_off_for_the_thesis_model() -> None:
    assert variable_enabled(ControllerParams())
    assert not variable_enabled(ControllerParams(obstacle=ObstacleParams(model="thesis")))
    forced = from_dict(
        ControllerParams,
        {"obstacle": {"model": "thesis"}, "admittance": {"variable": {"enabled": True}}},
    )
    assert variable_enabled(forced)
    off = from_dict(ControllerParams, {"admittance": {"variable": {"enabled": False}}})
    assert not variable_enabled(off)


def test_damping_stays_between_the_floor_and_the_thesis_value_and_moves_at_most_at_its_rates() -> (
    None
):
    params = _params()
    law = VariableAdmittance(params)
    p = params.variable
    d_th = np.array([20.0, 10.0, 4.0])
    d_min = d_th * np.array(p.damping_min_fraction)
    rng = np.random.default_rng(3)
    lam_prev = law.intent_level
    for _ in range(3000):
        force = rng.normal(0.0, 8.0, 2)
        twist = rng.normal(0.0, 0.6, 2)
        lam = law.schedule(force, twist, DT)
        scale = np.array(p.damping_min_fraction) + lam * (1 - np.array(p.damping_min_fraction))
        damping = d_th * scale
        assert np.all(damping >= d_min - 1e-12) and np.all(damping <= d_th + 1e-12)
        assert lam - lam_prev <= DT / p.rise_time_s + 1e-12
        assert lam_prev - lam <= DT / p.fall_time_s + 1e-12
        lam_prev = lam


def test_damping_falls_to_the_floor_under_a_steady_pull_along_the_motion_and_returns_on_reversal() -> (
    None
):
    params = _params()
    p = params.variable
    law = VariableAdmittance(params)
    steps_fall = math.ceil(p.fall_time_s / DT)
    for _ in range(steps_fall):
        law.schedule(np.array([6.0, 0.0]), np.array([0.8, 0.0]), DT)
    assert law.intent_level == 0.0  # the floor, reached in fall_time_s and not before
    law.reset()
    for _ in range(steps_fall - 5):
        law.schedule(np.array([6.0, 0.0]), np.array([0.8, 0.0]), DT)
    assert law.intent_level > 0.0
    for _ in range(math.ceil(p.rise_time_s / DT)):  # the partner holds back: spring compressed
        law.schedule(np.array([-3.0, 0.0]), np.array([0.8, 0.0]), DT)
    assert law.intent_level == 1.0
    # a pull across the motion (a turn) holds the level where it is
    law.reset()
    for _ in range(50):
        law.schedule(np.array([6.0, 0.0]), np.array([0.8, 0.0]), DT)
    held = law.intent_level
    for _ in range(50):
        law.schedule(np.array([0.0, 6.0]), np.array([0.8, 0.0]), DT)
    assert law.intent_level == held
    # near an obstacle (the obstacle model pushes) the thesis damping returns
    for _ in range(math.ceil(p.rise_time_s / DT)):
        law.schedule(np.array([6.0, 0.0]), np.array([0.8, 0.0]), DT, np.array([0.0, 2.0, 0.0]))
    assert law.intent_level == 1.0


def test_the_fall_drive_is_continuous_between_its_closed_form_corners() -> None:
    p = VariableAdmittanceParams()
    f_on, tol = p.engage_force_n, p.power_rate_tolerance_wps
    assert fall_drive(f_on, 0.0, p) == 1.0  # the old full-fall region: pull ≥ F_engage, rate ≥ −tol
    assert fall_drive(3.0 * f_on, -tol, p) == 1.0
    assert fall_drive(0.5 * f_on, 0.0, p) == 0.0  # none below half the engage force
    # none with F·v falling at twice the tolerance
    assert fall_drive(3.0 * f_on, -2.0 * tol, p) == 0.0
    assert fall_drive(0.75 * f_on, -1.5 * tol, p) == pytest.approx(0.25)  # 0.5 · 0.5
    # Lipschitz: a small change of the inputs changes g by at most the slopes (2/F_engage, 1/tol)
    rng = np.random.default_rng(5)
    for _ in range(2000):
        u, r = rng.uniform(-2.0, 8.0), rng.uniform(-8.0, 4.0)
        du, dr = rng.normal(0.0, 1e-3, 2)
        change = abs(fall_drive(u + du, r + dr, p) - fall_drive(u, r, p))
        assert change <= 2.0 / f_on * abs(du) + abs(dr) / tol + 1e-12


def _walk_with_a_spring_partner(law: VariableAdmittance, steps: int) -> list[float]:
    """A 1-D closed loop: a partner walking at 1 m/s (a linear speed ramp over 1 s) pulls the base
    through a hand spring-damper (150 N/m, 20 N·s/m); the base is the quasi-static admittance
    v = F/D(λ) (its 5 ms time constant neglected), solved implicitly with the hand damper."""
    h, k_h, b_h, speed = DT, 150.0, 20.0, 1.0
    d_th, f_min = 20.0, law._p.damping_min_fraction[0]
    x_h = x = v = 0.0
    levels = []
    for k in range(steps):
        v_h = speed * min(1.0, k * h / 1.0)
        x_h += v_h * h
        force = k_h * (x_h - x) + b_h * (v_h - v)
        lam = law.schedule(np.array([force, 0.0]), np.array([v, 0.0]), h)
        damping = d_th * (f_min + lam * (1.0 - f_min))
        v = (k_h * (x_h - x) + b_h * v_h) / (damping + b_h)
        x += v * h
        levels.append(lam)
    return levels


def test_the_law_does_not_chatter_while_a_walking_partner_lightens_the_base() -> None:
    """The level falls from the thesis value to the floor in stretches of at least 0.1 s: it never
    alternates between falling and holding from one step to the next (the earlier on/off rule on
    the power rate did here, 96 switches in 6 s: the fall itself lowers F·v, which held the fall,
    which let F·v recover, at the control rate)."""
    levels = np.array(_walk_with_a_spring_partner(VariableAdmittance(_params()), 600))
    falling = np.diff(levels) < -1e-12
    edges = np.flatnonzero(falling[1:] != falling[:-1]) + 1
    stretches = np.diff(np.concatenate([[0], edges, [falling.size]]))
    assert stretches.size <= 6 and np.all(stretches[1:-1] >= round(0.1 / DT))  # inner stretches
    assert levels[-1] == 0.0
    steps = -np.diff(levels)
    assert np.all(steps <= DT / VariableAdmittanceParams().fall_time_s + 1e-12)


def test_near_obstacles_the_lightness_is_taken_back_over_the_band_not_at_once() -> None:
    p = VariableAdmittanceParams()
    d_on, band = p.obstacle_clearance_m, p.obstacle_band_m
    # closed form of the obstacle level: 0 beyond the band, 1 inside d_on or beyond the force
    assert obstacle_level(None, d_on + band + 0.01, p) == 0.0
    assert obstacle_level(None, d_on + 0.5 * band, p) == pytest.approx(0.5)
    assert obstacle_level(None, d_on - 0.01, p) == 1.0
    assert obstacle_level(np.array([0.0, 0.5 * p.obstacle_force_n, 0.0]), None, p) == 0.5
    assert obstacle_level(np.array([0.0, 0.0, 0.5 * p.obstacle_force_n]), None, p) == 1.0  # τ/0.5 m
    step_rule = dataclasses.replace(p, obstacle_band_m=0.0)
    assert obstacle_level(None, d_on + 1e-3, step_rule) == 0.0
    assert obstacle_level(None, d_on - 1e-3, step_rule) == 1.0
    # lightened on free floor, then walking into a wall at 0.6 m/s: the level follows the band
    # (per step at most the closing speed over the band, far below the rise rate) and is at the
    # thesis value by d_on
    law = VariableAdmittance(_params())
    for _ in range(200):
        law.schedule(np.array([6.0, 0.0]), np.array([0.8, 0.0]), DT, None, 5.0)
    assert law.intent_level == 0.0
    clearance, closing, prev = d_on + band + 0.2, 0.6, law.intent_level
    while clearance > d_on - 0.05:
        clearance -= closing * DT
        lam = law.schedule(np.array([6.0, 0.0]), np.array([0.8, 0.0]), DT, None, clearance)
        assert lam >= obstacle_level(None, clearance, p) - 1e-12
        assert lam - prev <= closing * DT / band + 1e-9
        if clearance < d_on:
            assert lam == 1.0
        prev = lam


def _applied_levels_walking_into_a_wall(window_s: float) -> np.ndarray:
    """The applied level, lightened on free floor, then closing on a wall at 0.6 m/s with the
    clearance updated only at a 40 Hz scan rate (every 2.5 control steps, as the field model's)."""
    law = VariableAdmittance(_params(level_window_s=window_s))
    pull, speed = np.array([6.0, 0.0]), np.array([0.8, 0.0])
    for _ in range(260):  # the fall (1.5 s) and the fall window (0.6 s) settled at the floor
        law.smooth(law.schedule(pull, speed, DT, None, 5.0), DT)
    clearance, levels = 0.8, []
    for k in range(100):
        if k % 5 in (0, 3):  # 40 Hz: a new clearance after 3 steps, then after 2
            clearance = 0.8 - 0.6 * (k * DT)
        levels.append(law.smooth(law.schedule(pull, speed, DT, None, clearance), DT))
    return np.array(levels)


def test_the_damping_follows_the_level_averaged_over_its_window_without_the_scan_rate_ripple() -> (
    None
):
    p = VariableAdmittanceParams()
    raw = _applied_levels_walking_into_a_wall(0.0)
    smooth = _applied_levels_walking_into_a_wall(p.level_window_s)
    assert raw[0] == smooth[0] == 0.0 and raw[-1] == smooth[-1] == 1.0  # exact at both ends
    ramp = slice(32, 70)  # inside the band (0.65 m at k = 25, 0.35 m at k = 75)
    step_raw, step_smooth = np.diff(raw)[ramp], np.diff(smooth)[ramp]
    # a staircase without the window (the level waits for the next scan, then jumps) ...
    assert np.min(step_raw) == 0.0 and np.max(step_raw) > 0.03
    # ... a steady ramp with it: the closing speed over the band per step, ±20 %
    per_step = 0.6 * DT / p.obstacle_band_m
    assert np.all(np.abs(step_smooth - per_step) <= 0.2 * per_step)
    # the window keeps the bounds and the rise limit
    assert np.all((smooth >= 0.0) & (smooth <= 1.0))
    assert np.all(np.diff(smooth) <= DT / p.rise_time_s + 1e-12)


def test_step_integrals_match_an_independent_integration() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        m, d = rng.uniform(0.05, 2.0), rng.uniform(1.0, 30.0)
        s, u, w0, h = (
            rng.uniform(0.2, 3.0),
            rng.normal(0, 10),
            rng.normal(0, 1),
            rng.uniform(1e-3, 0.05),
        )

        def rhs(
            _t: float, y: np.ndarray, u: float = u, s: float = s, m: float = m, d: float = d
        ) -> list[float]:
            w = y[0]
            return [(u - s * d * w) / (s * m), w, w * w]

        sol = solve_ivp(rhs, (0.0, h), [w0, 0.0, 0.0], rtol=1e-11, atol=1e-13)
        w1, iw, iw2 = step_integrals(*(np.array([v]) for v in (w0, u, s, m, d)), h)
        np.testing.assert_allclose([w1[0], iw[0], iw2[0]], sol.y[:, -1], rtol=1e-7, atol=1e-11)


def _drive_law(
    adm_params: AdmittanceParams, forces: np.ndarray, drives: np.ndarray
) -> tuple[list[np.ndarray], list[float], list[np.ndarray], list[np.ndarray]]:
    """Run the law on a real admittance; return per step the scales, tank levels, base states
    (from rest) and the light band's actuator f̃."""
    adm = TwoMassAdmittance(adm_params)
    law = VariableAdmittance(adm_params)
    scales, tank, states, applied = [], [law.tank_energy_j], [np.zeros(3)], []
    for f, u in zip(forces, drives, strict=True):
        law.step(adm, f, u, DT)
        scales.append(law.damping_base / _D_TH)
        tank.append(law.tank_energy_j)
        states.append(adm.state.twist_base[[0, 1, 5]].copy())
        applied.append(law.light_actuator)
    return scales, tank, states, applied


def _balance_params(**variable: object) -> AdmittanceParams:
    """The tank-balance tests' gains: no base spring (K = 0 on x, y, rz), a tank that never fills
    up, and the obstacle rule out of reach (the held drive enters as F_obs)."""
    return AdmittanceParams(
        stiffness=(0.0, 0.0, 500.0, 500.0, 500.0, 0.0),
        variable=VariableAdmittanceParams(
            tank_max_j=1e6, tank_initial_j=3.0, obstacle_force_n=1e3, **variable  # type: ignore[arg-type]
        ),
    )


def _compare_with_an_integration(
    rhs_of_step: Callable[[int], Callable[[float, np.ndarray], np.ndarray]],
    states: list[np.ndarray], tank: list[float],
) -> None:
    """Integrate z = (w, T) from rest and a 3 J tank, step k with ``rhs_of_step(k)`` (solve_ivp,
    1e-10), and compare every step's base twist and tank level with the law's."""
    y = np.concatenate([np.zeros(3), [3.0]])
    for k in range(len(states) - 1):
        y = solve_ivp(rhs_of_step(k), (0.0, DT), y, rtol=1e-10, atol=1e-12).y[:, -1]
        np.testing.assert_allclose(y[:3], states[k + 1], rtol=1e-6, atol=1e-9)
        assert y[3] == pytest.approx(tank[k + 1], rel=1e-6, abs=1e-9)


def _pull_then_pull_back(n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Seeded inputs of the tank-balance tests: (n, 6) F_ext, a pull along +x with noise (the law
    engages), and (n, 3) held drives entering as F_obs, along +x, then back from step 300 (the
    damping returns)."""
    rng = np.random.default_rng(1)
    forces = np.zeros((n, 6))
    forces[:, 0] = 6.0 + rng.normal(0.0, 0.3, n)
    forces[:, 1] = rng.normal(0.0, 0.3, n)
    drives = np.column_stack(
        [4.0 + rng.normal(0.0, 0.3, n), rng.normal(0.0, 0.3, n), rng.normal(0.0, 0.1, n)]
    )
    drives[300:, 0] = -3.0
    return forces, drives


def test_tank_energy_balance_matches_an_independent_integration() -> None:
    # The lightness at every frequency (light_band_time_s 0; the light band: the test below).
    # No base spring (K = 0 on x, y, rz; D = 0): the base rows are driven by the held F_obs alone,
    # so the continuous system is exactly  s M ẇ = −s D w + F_obs,  Ṫ = σ D w² − (1/s − 1) F_obs w.
    adm_params = _balance_params(**OFF)
    forces, drives = _pull_then_pull_back()
    scales, tank, states, _ = _drive_law(adm_params, forces, drives)
    assert min(s.min() for s in scales) < 0.5  # the damping did fall
    m, d = _M_TH, _D_TH
    sigma = adm_params.variable.harvest_fraction

    def rhs_of_step(k: int) -> Callable[[float, np.ndarray], np.ndarray]:
        s, u = scales[k], drives[k]

        def rhs(_t: float, z: np.ndarray) -> np.ndarray:
            w = z[:3]
            return np.concatenate(
                [(u - s * d * w) / (s * m), [np.sum(sigma * d * w * w - (1 / s - 1) * u * w)]]
            )

        return rhs

    _compare_with_an_integration(rhs_of_step, states, tank)


@pytest.mark.parametrize("variable", [OFF, BAND, {}], ids=["all-frequencies", "light-band", "defaults"])
def test_closed_loop_with_a_passive_human_never_returns_more_energy_than_the_tank_held(
    variable: dict[str, object],
) -> None:
    # Thesis gains, a human who is a damper and a spring to the start (passive) plus random
    # pushes and pulls: the energy the base gives back through its drive port never exceeds what
    # the tank held at the start (the base starts at rest).
    rng = np.random.default_rng(7)
    for trial in range(6):
        params = _params(tank_initial_j=0.5, tank_max_j=1.0, **variable)
        adm = TwoMassAdmittance(params)
        law = VariableAdmittance(params)
        x_base = np.zeros(3)
        supplied = 0.0
        worst = 0.0
        pushes = rng.normal(0.0, 15.0, (60, 3)) * np.array([1.0, 1.0, 0.2])
        for k in range(1500):
            w = adm.state.twist_base[[0, 1, 5]]
            f = pushes[k // 25] - 8.0 * w - 20.0 * x_base  # passive hand on top of the random force
            wrench = np.array([f[0], f[1], 0.0, 0.0, 0.0, f[2]])
            law.step(adm, wrench, np.zeros(3), DT)
            x_base += DT * adm.state.twist_base[[0, 1, 5]]
            supplied -= law.last_balance.port_j
            worst = max(worst, supplied)
            assert law.tank_energy_j >= 0.0
        assert worst <= params.variable.tank_initial_j + 1e-9, trial


def test_invalid_variable_groups_are_rejected_with_the_field_name() -> None:
    with pytest.raises(ParameterError) as exc:
        from_dict(ControllerParams, {"admittance": {"variable": {"rise_time_s": 0.0}}})
    assert exc.value.field == "admittance.variable.rise_time_s"
    with pytest.raises(ParameterError) as exc:
        from_dict(ControllerParams, {"admittance": {"variable": {"release_force_n": 5.0}}})
    assert exc.value.field == "admittance.variable.release_force_n"
    with pytest.raises(ParameterError) as exc:
        from_dict(ControllerParams, {"admittance": {"variable": {"tank_initial_j": 9.0}}})
    assert exc.value.field == "admittance.variable.tank_initial_j"
    with pytest.raises(ParameterError) as exc:
        from_dict(ControllerParams, {"admittance": {"variable": {"enabled": "yes"}}})
    assert exc.value.field == "admittance.variable.enabled"
    with pytest.raises(ParameterError) as exc:
        from_dict(ControllerParams, {"admittance": {"variable": {"obstacle_band_m": -0.1}}})
    assert exc.value.field == "admittance.variable.obstacle_band_m"
    assert "admittance.variable.obstacle_band_m" in str(exc.value)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"harvest_fraction": 1.2}, "admittance.variable.harvest_fraction"),
        ({"damping_min_fraction": (0.0, 0.25, 0.5)}, "admittance.variable.damping_min_fraction"),
        ({"push_yaw_stiffness_nmprad": 5000.0}, "admittance.variable.push_yaw_stiffness_nmprad"),
    ],
)
def test_a_variable_set_that_can_lose_passivity_is_refused_naming_the_field(
    change: dict[str, object], field: str
) -> None:
    params = _controller_params(**change)
    with pytest.raises(ParameterError) as exc:
        require_stable(params)
    assert exc.value.field == field
    assert field in str(exc.value)
    # a ramp through such a set is refused too, and so is a controller built with it
    with pytest.raises(ParameterError):
        ParameterRamp(ControllerParams(), params, 1.0)
    # with the thesis model the law is off, so the same group is not in use and passes
    require_stable(dataclasses.replace(params, obstacle=ObstacleParams(model="thesis")))


def test_the_push_rail_pulls_the_base_back_to_the_line_and_heading_it_left() -> None:
    params = _params()
    law = VariableAdmittance(params)
    pushing = np.array([-6.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    backing = np.array([-0.5, 0.0, 0.0])
    assert not law.rail_wrench(pushing, np.array([0.5, 0.0, 0.0]), np.zeros(3)).any()
    assert not law.on_rail  # pushed while moving forward is not a push from the front
    law.rail_wrench(pushing, backing, np.array([1.0, 2.0, 0.3]))
    assert law.on_rail
    off = law.rail_wrench(
        pushing, backing, np.array([1.0 - 0.1 * math.sin(0.3), 2.0 + 0.1 * math.cos(0.3), 0.35])
    )
    # 0.1 m to the left of the line, turned 0.05 rad left: pushed right (−y) and turned right (−z)
    assert off[1] == pytest.approx(
        -params.variable.push_lateral_stiffness_npm * 0.1 * math.cos(0.05), rel=1e-9
    )
    assert off[2] == pytest.approx(-params.variable.push_yaw_stiffness_nmprad * 0.05, rel=1e-9)
    law.rail_wrench(np.zeros(6), backing, np.zeros(3))
    assert not law.on_rail  # the push ended


def _pushed_backward(rail: bool, push_n: float, seconds: float = 8.0) -> tuple[float, float]:
    """Quasi-static planar push through a pivot (the module docstring's model).

    The base (x, y, θ) moves at (F_ext + rail)/D per axis in base axes; the grasp is 1 m ahead of
    the base, the board end L = 0.9144 m further; the partner's body walks the line y = 0 a pivot
    ℓ = 0.35 m beyond the board end and pushes with ``push_n`` along the line from body to board
    end. The base starts on that line (the rail engages there); 0.1 s later it is knocked 2 cm
    sideways and turned 0.03 rad. Returns its final |yaw| and |y| [rad, m].
    """
    params = _params()
    law = VariableAdmittance(params)
    p = params.variable
    L, ell = 0.9144, 0.35
    d_x = 20.0
    d_y, d_rz = (p.push_lateral_damping_nspm, p.push_yaw_damping_nmsprad) if rail else (10.0, 4.0)
    pose = np.zeros(3)
    twist = np.array([-0.5, 0.0, 0.0])
    for k in range(round(seconds / DT)):
        if k == 10:
            pose = pose + np.array([0.0, 0.02, 0.03])  # the knock
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        grasp = np.array([x + c, y + s])
        end = grasp + L * np.array([c, s])
        body = np.array([end[0] + ell, 0.0])
        force = push_n * (end - body) / np.linalg.norm(end - body)  # odom
        f_base = np.array([c * force[0] + s * force[1], -s * force[0] + c * force[1]])
        lever = end - grasp
        tau = lever[0] * force[1] - lever[1] * force[0]
        wrench = np.array([f_base[0], f_base[1], 0.0, 0.0, 0.0, tau])
        extra = law.rail_wrench(wrench, twist, pose) if rail else np.zeros(3)
        twist = np.array([f_base[0] / d_x, (f_base[1] + extra[1]) / d_y, (tau + extra[2]) / d_rz])
        pose = pose + DT * np.array(
            [c * twist[0] - s * twist[1], s * twist[0] + c * twist[1], twist[2]]
        )
    return abs(float(pose[2])), abs(float(pose[1]))


def test_a_push_through_a_pivot_jackknifes_the_thesis_base_and_the_rail_holds_it_on_the_line() -> (
    None
):
    yaw, _ = _pushed_backward(rail=False, push_n=10.0)
    assert yaw > 1.0  # the trailer pushed through its hitch
    for push in (5.0, 15.0, 30.0, 50.0):  # the docstring's trace/determinant bound: ≈ 64 N
        yaw, lateral = _pushed_backward(rail=True, push_n=push)
        assert yaw < 0.3 * 0.03 and lateral < 0.3 * 0.02, push  # the knock decays


# --- the light band (light_band_time_s) and the rounded fall (fall_window_s) -------------------

def _band_filter(scales: list[np.ndarray], drives: np.ndarray, tau: np.ndarray) -> list[np.ndarray]:
    """f̃ per step, recomputed from the applied scales and the held drives (independent of the law):
    f̃_k = f̃_(k−1) + α ((1/s_k − 1) u_k − f̃_(k−1)) on the axes with s_k < 1, α = 1 − exp(−h/τ)."""
    alpha = np.where(tau > 0.0, -np.expm1(-DT / np.where(tau > 0.0, tau, 1.0)), 1.0)
    f, out = np.zeros(3), []
    for s, u in zip(scales, drives, strict=True):
        target = np.where(s < 1.0, (1.0 / s - 1.0) * u, 0.0)
        f = f + alpha * (target - f)
        out.append(f.copy())
    return out


def test_tank_energy_balance_of_the_light_band_matches_an_independent_integration() -> None:
    # As above, with the lightness only in the low band: the continuous system is the thesis row
    # plus the held low-band actuator, M ẇ = −D w + F_obs + f̃,  Ṫ = σ D w² − f̃ w.
    adm_params = _balance_params(**BAND)
    forces, drives = _pull_then_pull_back()
    scales, tank, states, applied = _drive_law(adm_params, forces, drives)
    assert min(s.min() for s in scales) < 0.5  # the damping did fall
    expected = _band_filter(scales, drives, np.array(BAND["light_band_time_s"]))
    np.testing.assert_allclose(np.array(applied), np.array(expected), rtol=1e-9, atol=1e-9)
    assert max(abs(a[0]) for a in applied) > 1.0  # the actuator did act
    m, d = _M_TH, _D_TH
    sigma = adm_params.variable.harvest_fraction

    def rhs_of_step(k: int) -> Callable[[float, np.ndarray], np.ndarray]:
        u, fa = drives[k], expected[k]

        def rhs(_t: float, z: np.ndarray) -> np.ndarray:
            w = z[:3]
            return np.concatenate([(u + fa - d * w) / m, [np.sum(sigma * d * w * w - fa * w)]])

        return rhs

    _compare_with_an_integration(rhs_of_step, states, tank)


def _sine_response(variable: dict[str, object] | None, freq_hz: float, axis: int) -> float:
    """Steady amplitude of the base velocity on ``axis`` (0 x, 1 y, 2 yaw) under a drive of
    amplitude 1 at ``freq_hz`` (0: a constant drive; no base spring: the drive enters as F_obs),
    with the damping held at the floor (a steady pull along a measured 0.8 m/s motion) or, for
    None, the constant gains. The amplitude is the DFT projection over the last 4 s."""
    params = AdmittanceParams(
        stiffness=(0.0, 0.0, 500.0, 500.0, 500.0, 0.0),
        # the drive enters as F_obs: the obstacle rule is set out of reach (λ_obs = |F_obs|/1e12)
        variable=VariableAdmittanceParams(obstacle_force_n=1e12, **(variable or {})),  # type: ignore[arg-type]
    )
    adm = TwoMassAdmittance(params)
    law = None if variable is None else VariableAdmittance(params)
    pull = np.array([6.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    start, steps = round(8.0 / DT), round(12.0 / DT)
    projection = 0j
    for k in range(steps):
        drive = np.zeros(3)
        drive[axis] = math.cos(2.0 * math.pi * freq_hz * k * DT)
        if law is None:
            adm.step(pull, drive, DT)
        else:
            law.step(adm, pull, drive, DT, None, np.array([0.8, 0.0, 0.0]))
        if k >= start:  # the floor is reached in 1.5 s and the filter has settled
            w = float(adm.state.twist_base[[0, 1, 5][axis]])
            projection += w * np.exp(-2j * math.pi * freq_hz * k * DT)
    if law is not None:
        assert law.applied_level < 1e-11
    return abs(projection) / (steps - start) * (1.0 if freq_hz == 0.0 else 2.0)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_the_light_band_is_light_at_low_frequency_and_has_the_thesis_gains_above_it(axis: int) -> None:
    floor = VariableAdmittanceParams().damping_min_fraction[axis]
    tau = BAND["light_band_time_s"][axis]
    # a steady drive: both laws answer 1/s times the thesis row (the lightness)
    steady = _sine_response(None, 0.0, axis)
    for law in (OFF, BAND):
        assert _sine_response(law, 0.0, axis) == pytest.approx(steady / floor, rel=1e-6)
    # above the band the light band's base answers as the thesis row times the band's first-order
    # low-pass (the discrete one the law steps: F = α / (1 − (1 − α) e^(−jωh))) on (1/s − 1); the old
    # law answers 1/s times the thesis row at every frequency
    alpha = -math.expm1(-DT / tau)
    for freq in (5.0, 10.0):
        thesis = _sine_response(None, freq, axis)
        low_pass = alpha / (1.0 - (1.0 - alpha) * np.exp(-2j * math.pi * freq * DT))
        band = abs(1.0 + (1.0 / floor - 1.0) * low_pass)
        assert _sine_response(OFF, freq, axis) == pytest.approx(thesis / floor, rel=1e-3)
        assert _sine_response(BAND, freq, axis) == pytest.approx(thesis * band, rel=1e-3)
        assert band - 1.0 < 0.3 * (1.0 / floor - 1.0)  # most of the old law's excess gain gone


@pytest.mark.parametrize("variable", [OFF, BAND], ids=["all-frequencies", "light-band"])
def test_the_law_at_rest_and_at_the_thesis_damping_is_the_constant_step_to_the_bit(
    variable: dict[str, object],
) -> None:
    params = _params(**variable)
    const, var = TwoMassAdmittance(params), TwoMassAdmittance(params)
    law = VariableAdmittance(params)
    rng = np.random.default_rng(2)
    for _ in range(200):
        f = np.array([0.6, 0.3, 0.0, 0.0, 0.0, 0.05]) + rng.normal(0.0, 0.05, 6)
        a = const.step(f, np.zeros(3), DT)
        b = law.step(var, f, np.zeros(3), DT)
        assert np.array_equal(a.twist_base_des, b.twist_base_des)
        assert np.array_equal(const.state.twist_ee_rel, var.state.twist_ee_rel)
    assert law.intent_level == 1.0 and not law.light_actuator.any()


def test_a_refused_step_is_the_thesis_step_and_the_band_restarts_from_zero() -> None:
    # a small tank under a strong pull: the tank runs down and refuses; that step is the thesis
    # step (no actuator), and the next steps start the actuator from zero, not from its old value
    params = AdmittanceParams(
        stiffness=(0.0, 0.0, 500.0, 500.0, 500.0, 0.0),
        variable=VariableAdmittanceParams(
            tank_initial_j=0.3, tank_min_j=0.1, tank_max_j=0.3, harvest_fraction=0.0,
            obstacle_force_n=1e3, **BAND,  # type: ignore[arg-type]
        ),
    )
    adm, const = TwoMassAdmittance(params), TwoMassAdmittance(params)
    law = VariableAdmittance(params)
    pull = np.array([6.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    drive = np.array([4.0, 0.0, 0.0])
    refusals = 0
    prev = 0.0
    for _ in range(600):
        const.set_state(adm.state)
        thesis = const.step(pull, drive, DT).twist_base_des
        res = law.step(adm, pull, drive, DT, None, np.array([0.8, 0.0, 0.0]))
        light = float(law.light_actuator[0])
        if law.intent_level == 1.0 and prev > 0.0:  # refused this step
            refusals += 1
            assert light == 0.0 and np.array_equal(res.twist_base_des, thesis)
        assert law.tank_energy_j >= params.variable.tank_min_j - 1e-12
        # the actuator moves by at most α of its input per step (no jump back to an old value)
        alpha = -math.expm1(-DT / BAND["light_band_time_s"][0])
        assert light <= prev + alpha * (1.0 / 0.25 - 1.0) * 4.0 + 1e-9
        prev = light
    assert refusals >= 1


def test_the_fall_window_rounds_the_fall_and_keeps_the_rise_of_the_short_window() -> None:
    p = VariableAdmittanceParams(fall_window_s=0.6)
    law = VariableAdmittance(AdmittanceParams(variable=p))
    short = VariableAdmittance(AdmittanceParams(variable=dataclasses.replace(p, fall_window_s=0.0)))
    pull, speed = np.array([6.0, 0.0]), np.array([0.8, 0.0])
    falls, falls_short = [], []
    for _ in range(400):
        falls.append(law.smooth(law.schedule(pull, speed, DT), DT))
        falls_short.append(short.smooth(short.schedule(pull, speed, DT), DT))
    falls, falls_short = np.array(falls), np.array(falls_short)
    assert falls[-1] == 0.0 and np.all(falls >= falls_short - 1e-12)  # lags the fall, reaches it
    # the landing on the floor is rounded: the last steps of the fall shrink toward zero
    # (the short window ends at nearly the full fall rate)
    steps = -np.diff(falls)
    last = np.flatnonzero(steps > 0.0)[-1]
    assert steps[last] < 0.05 * DT / p.fall_time_s
    steps_short = -np.diff(falls_short)
    assert steps_short[np.flatnonzero(steps_short > 0.0)[-1]] > 0.15 * DT / p.fall_time_s
    # a rise (the partner brakes) follows the short window: at the same time as without it
    rises, rises_short = [], []
    for _ in range(40):
        rises.append(law.smooth(law.schedule(np.array([-3.0, 0.0]), speed, DT), DT))
        rises_short.append(short.smooth(short.schedule(np.array([-3.0, 0.0]), speed, DT), DT))
    np.testing.assert_allclose(rises, rises_short, atol=1e-12)
    assert rises[-1] == 1.0
    assert np.all(np.diff(rises) <= DT / p.rise_time_s + 1e-12)
