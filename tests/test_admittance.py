"""Two-mass admittance (6.3)–(6.5) against closed forms and an independent ODE solution."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from loadshare.admittance import TwoMassAdmittance, equilibrium_pose_base, x_error_from_poses
from loadshare.errors import InputError
from loadshare.params import AdmittanceParams, RobotParams
from loadshare.rotations import matrix_from_rotvec, yaw_matrix
from reference.admittance_stability import is_stable

THESIS = AdmittanceParams()
DT = 0.01
BASE_INDEX = {0: 0, 1: 1, 5: 2}  # control-frame axis -> index in twist_base_des (vx, vy, wz)
ZERO_OBS = np.zeros(3)


def _axis_rhs(
    p: AdmittanceParams, i: int, f_ext: float, f_obs: float
) -> Callable[[float, np.ndarray], list[float]]:
    """(6.3)/(6.4)/(6.5) for one axis, written from the equations: state (e, v, w)."""

    def rhs(_t: float, s: np.ndarray) -> list[float]:
        e, v, w = s
        D = p.damping_coupling[i]
        v_dot = (-(D + p.damping_ee[i]) * v - p.stiffness[i] * e + f_ext) / p.mass_ee[i]
        if i in BASE_INDEX:
            w_dot = (-p.damping_base[i] * w + D * v + p.stiffness[i] * e + f_obs) / p.mass_base[i]
        else:
            w_dot = 0.0
        return [v, v_dot, w_dot]

    return rhs


def _unit(i: int, value: float, n: int = 6) -> np.ndarray:
    out = np.zeros(n)
    out[i] = value
    return out


def _run(
    adm: TwoMassAdmittance, f_ext: np.ndarray, f_obs: np.ndarray, steps: int, dt: float = DT
) -> list:
    return [adm.step(f_ext, f_obs, dt) for _ in range(steps)]


@pytest.mark.parametrize("axis", [0, 1, 5])
def test_steady_state_base_speed_equals_force_over_damping_and_offset_equals_force_over_stiffness(
    axis: int,
) -> None:
    adm = TwoMassAdmittance(THESIS)
    force = 10.0
    r = _run(adm, _unit(axis, force), ZERO_OBS, 600)[-1]
    assert r.twist_base_des[BASE_INDEX[axis]] == pytest.approx(
        force / THESIS.damping_base[axis], rel=1e-6
    )
    assert r.x_error[axis] == pytest.approx(force / THESIS.stiffness[axis], rel=1e-6)
    assert r.twist_ee_rel_des[axis] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("coupling", [0.0, 5.0])
@pytest.mark.parametrize("axis", [0, 1, 2, 5])
def test_step_response_matches_an_independent_ode_solution(axis: int, coupling: float) -> None:
    params = AdmittanceParams(damping_coupling=_unit(axis, coupling).tolist())
    f_ext, f_obs = 12.0, -3.0
    adm = TwoMassAdmittance(params)
    obs = _unit(BASE_INDEX.get(axis, 0), f_obs if axis in BASE_INDEX else 0.0, 3)
    results = _run(adm, _unit(axis, f_ext), obs, 150)
    t_eval = DT * np.arange(1, 151)
    sol = solve_ivp(
        _axis_rhs(params, axis, f_ext, f_obs),
        (0.0, t_eval[-1]),
        [0.0, 0.0, 0.0],
        t_eval=t_eval,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    assert sol.success
    e = np.array([r.x_error[axis] for r in results])
    v = np.array([r.twist_ee_rel_des[axis] for r in results])
    np.testing.assert_allclose(e, sol.y[0], atol=1e-8)
    np.testing.assert_allclose(v, sol.y[1], atol=1e-8)
    if axis in BASE_INDEX:
        w = np.array([r.twist_base_des[BASE_INDEX[axis]] for r in results])
        np.testing.assert_allclose(w, sol.y[2], atol=1e-8)
        assert np.max(np.abs(w)) > 0.1  # the comparison is not vacuous


@pytest.mark.parametrize("axis", [0, 1, 5])
def test_ee_is_under_damped_and_overshoots_opposite_after_the_force_stops(axis: int) -> None:
    # a 0.3 s pulse (Figs 7.2–7.4): the relative EE velocity reverses after the release, the base
    # velocity peaks later than the EE's (the base is the slow, smooth part).
    adm = TwoMassAdmittance(THESIS)
    on = _run(adm, _unit(axis, 10.0), ZERO_OBS, 30)
    off = _run(adm, np.zeros(6), ZERO_OBS, 200)
    v = np.array([r.twist_ee_rel_des[axis] for r in on + off])
    w = np.array([r.twist_base_des[BASE_INDEX[axis]] for r in on + off])
    v_peak = v.max()
    assert v_peak > 0.1
    assert v[30:].min() < -0.5 * v_peak  # overshoot opposite once the force stops
    assert int(np.argmax(w)) > int(np.argmax(v))
    assert abs(v[-1]) < 1e-3 and abs(w[-1]) < 1e-3  # and it settles


def test_ee_velocity_peak_exceeds_the_base_peak_for_a_short_pulse_along_x() -> None:
    # For an impulse-like pull the EE takes the impulse (v ≈ J / M_ee) while the base only follows
    # the spring (w ≈ K e / D_base). With the thesis gains this holds along x for short pulses; for
    # long pulses (and along y, rz at any length) the base's F/D_base is the larger of the two.
    adm = TwoMassAdmittance(THESIS)
    results = _run(adm, _unit(0, 10.0), ZERO_OBS, 5) + _run(adm, np.zeros(6), ZERO_OBS, 200)
    v = np.array([r.twist_ee_rel_des[0] for r in results])
    w = np.array([r.twist_base_des[0] for r in results])
    assert v.max() > 1.5 * w.max()
    assert v.min() < 0.0  # under-damped


def test_force_along_x_moves_nothing_along_any_other_axis() -> None:
    adm = TwoMassAdmittance(THESIS)
    _run(adm, _unit(0, 10.0), np.array([1.0, 0.0, 0.0]), 100)
    s = adm.state
    for vec in (s.x_error, s.twist_ee_rel, s.twist_base):
        assert vec[0] != 0.0
        np.testing.assert_array_equal(vec[1:], 0.0)


def test_rows_z_rx_ry_never_move_the_base() -> None:
    rng = np.random.default_rng(21)
    adm = TwoMassAdmittance(THESIS)
    for _ in range(100):
        f = np.zeros(6)
        f[2:5] = rng.normal(size=3) * 20
        r = adm.step(f, ZERO_OBS, DT)
        np.testing.assert_array_equal(r.twist_base_des, 0.0)
    assert np.all(adm.state.x_error[2:5] != 0.0)
    for _ in range(50):
        adm.step(rng.normal(size=6) * 20, rng.normal(size=3), DT)
        np.testing.assert_array_equal(adm.state.twist_base[2:5], 0.0)


def test_zoh_is_exact_for_piecewise_constant_input_at_any_dt() -> None:
    rng = np.random.default_rng(22)
    params = AdmittanceParams(damping_coupling=(3.0, 1.0, 2.0, 0.5, 0.5, 1.0))
    one, ten = TwoMassAdmittance(params), TwoMassAdmittance(params)
    history = [(rng.normal(size=6) * 10, rng.normal(size=3) * 2) for _ in range(7)]
    for f_ext, f_obs in history:  # identical history puts both into the same non-trivial state
        one.step(f_ext, f_obs, 0.013)
        ten.step(f_ext, f_obs, 0.013)
    f_ext, f_obs = rng.normal(size=6) * 10, rng.normal(size=3) * 2
    a = one.step(f_ext, f_obs, 0.010)
    for _ in range(10):
        b = ten.step(f_ext, f_obs, 0.001)
    for x, y in (
        (a.x_error, b.x_error),
        (a.twist_ee_rel_des, b.twist_ee_rel_des),
        (a.twist_base_des, b.twist_base_des),
    ):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
        assert np.max(np.abs(x)) > 1e-2


def test_zoh_is_stable_at_100_hz_where_explicit_euler_rings() -> None:
    p = THESIS
    # base x axis written from (6.3)–(6.5), state (e, v, w)
    A = np.array(
        [
            [0.0, 1.0, 0.0],
            [
                -p.stiffness[0] / p.mass_ee[0],
                -(p.damping_coupling[0] + p.damping_ee[0]) / p.mass_ee[0],
                0.0,
            ],
            [
                p.stiffness[0] / p.mass_base[0],
                p.damping_coupling[0] / p.mass_base[0],
                -p.damping_base[0] / p.mass_base[0],
            ],
        ]
    )
    euler = np.eye(3) + A * DT
    assert max(abs(np.linalg.eigvals(euler))) >= 1.0 - 1e-9  # on (or past) the stability limit
    adm = TwoMassAdmittance(p)
    phi_x, _ = adm.discrete_system(DT)[0]
    assert max(abs(np.linalg.eigvals(phi_x))) < 0.97
    assert is_stable(adm, DT)
    # an obstacle force step on the base: Euler alternates forever, ZOH settles at F_obs / D_base
    f_obs = -2.0
    w_euler, w_zoh = [], []
    w = 0.0
    for _ in range(100):
        w = w + DT * (-p.damping_base[0] * w + f_obs) / p.mass_base[0]
        w_euler.append(w)
        w_zoh.append(adm.step(np.zeros(6), np.array([f_obs, 0.0, 0.0]), DT).twist_base_des[0])
    target = f_obs / p.damping_base[0]
    assert abs(w_zoh[-1] - target) < 1e-9
    assert abs(w_euler[-1] - w_euler[-2]) > 0.1  # still ringing after a second


def test_dt_is_clamped_and_the_clamp_is_reported() -> None:
    p = THESIS
    long, capped = TwoMassAdmittance(p), TwoMassAdmittance(p)
    r = long.step(_unit(0, 5.0), ZERO_OBS, 1.0)
    assert r.dt_clamped and r.dt_s == pytest.approx(p.dt_max_s, abs=1e-12)
    ref = capped.step(_unit(0, 5.0), ZERO_OBS, p.dt_max_s)
    assert not ref.dt_clamped
    np.testing.assert_array_equal(r.twist_ee_rel_des, ref.twist_ee_rel_des)
    for bad in (0.0, -1.0, -math.inf):
        r = TwoMassAdmittance(p).step(_unit(0, 5.0), ZERO_OBS, bad)
        assert r.dt_clamped and r.dt_s == pytest.approx(p.dt_min_s, abs=1e-12)
    r = TwoMassAdmittance(p).step(_unit(0, 5.0), ZERO_OBS, math.inf)
    assert r.dt_clamped and r.dt_s == pytest.approx(p.dt_max_s, abs=1e-12)
    r = TwoMassAdmittance(p).step(_unit(0, 5.0), ZERO_OBS, DT)
    assert not r.dt_clamped and r.dt_s == DT
    with pytest.raises(InputError, match="dt_s"):
        TwoMassAdmittance(p).step(np.zeros(6), ZERO_OBS, math.nan)


def test_negative_obstacle_force_slows_a_forward_moving_base() -> None:
    free, blocked = TwoMassAdmittance(THESIS), TwoMassAdmittance(THESIS)
    pull = _unit(0, 10.0)
    _run(free, pull, ZERO_OBS, 100)
    _run(blocked, pull, ZERO_OBS, 100)
    assert free.state.twist_base[0] > 0.4  # moving forward
    for _ in range(300):
        a = free.step(pull, ZERO_OBS, DT)
        b = blocked.step(pull, np.array([-5.0, 0.0, 0.0]), DT)
        assert b.twist_base_des[0] < a.twist_base_des[0]
        # relative formulation: the base force does not reach the relative EE state
        np.testing.assert_array_equal(b.twist_ee_rel_des, a.twist_ee_rel_des)
    # steady state: D_base w = K e + F_obs = F_ext + F_obs
    assert b.twist_base_des[0] == pytest.approx((10.0 - 5.0) / THESIS.damping_base[0], rel=1e-6)


def test_obstacle_force_alone_drives_the_base_and_the_grasp_moves_with_it() -> None:
    adm = TwoMassAdmittance(THESIS)
    results = _run(adm, np.zeros(6), np.array([0.0, 2.0, 0.0]), 200)
    r = results[-1]
    assert r.twist_base_des[1] == pytest.approx(2.0 / THESIS.damping_base[1], rel=1e-9)
    # the relative EE state stays at rest: the grasp (absolute twist = base twist carried to the
    # grasp + relative twist) simply rides along with the base
    np.testing.assert_array_equal(r.x_error, 0.0)
    np.testing.assert_array_equal(r.twist_ee_rel_des, 0.0)


def test_is_stable_treats_a_pure_integrator_as_marginal() -> None:
    params = AdmittanceParams(stiffness=(0.0, 150.0, 500.0, 500.0, 500.0, 100.0))
    adm = TwoMassAdmittance(params)
    phi_x, _ = adm.discrete_system(DT)[0]
    assert np.min(np.abs(np.linalg.eigvals(phi_x) - 1.0)) < 1e-12
    assert is_stable(adm, DT)
    # and under a constant pull the grasp drifts at F / D_ee while the base stays at rest
    r = _run(adm, _unit(0, 8.0), ZERO_OBS, 300)[-1]
    assert r.twist_ee_rel_des[0] == pytest.approx(8.0 / params.damping_ee[0], rel=1e-6)
    assert r.twist_base_des[0] == 0.0


def test_jittered_dt_stops_computing_matrix_exponentials_after_a_warm_up() -> None:
    adm = TwoMassAdmittance(THESIS, cache_size=4)
    assert adm.step(np.zeros(6), ZERO_OBS, 0.0100000).expm_computed  # piece 10.0 ms
    assert not adm.step(np.zeros(6), ZERO_OBS, 0.0100002).expm_computed  # same microsecond
    assert adm.discretisation_count == 1
    assert adm.step(np.zeros(6), ZERO_OBS, 0.0100371).expm_computed  # piece 37 µs
    assert adm.step(np.zeros(6), ZERO_OBS, 0.0099000).expm_computed  # piece 9.9 ms
    assert not adm.step(np.zeros(6), ZERO_OBS, 0.0099371).expm_computed  # 9.9 ms + 37 µs
    assert adm.discretisation_count == 3
    rng = np.random.default_rng(24)
    jitter = 0.01 + rng.uniform(-3e-4, 3e-4, 3000)  # ±0.3 ms around 100 Hz
    computed = [adm.step(np.zeros(6), ZERO_OBS, float(dt)).expm_computed for dt in jitter]
    # at most the 99 fine pieces and the 7 coarse ones from 9.7 to 10.3 ms, then none
    assert adm.discretisation_count <= 2 + 99 + 7
    assert not any(computed[-500:])


def test_warming_a_dt_range_takes_every_exponential_out_of_the_steps_and_changes_no_bit() -> None:
    warmed, cold = TwoMassAdmittance(THESIS), TwoMassAdmittance(THESIS)
    n = warmed.warm(0.0015, 0.0025)
    assert n == 11 + 99  # coarse 1.5..2.5 ms in 100 µs, and every fine remainder
    assert warmed.warm(0.0015, 0.0025) == 0  # nothing left to compute
    rng = np.random.default_rng(5)
    f_ext = np.array([6.0, -1.0, 0.0, 0.2, 0.0, 0.5])
    for dt in 0.002 + rng.uniform(-4.9e-4, 4.9e-4, 2000):  # ±0.49 ms around 500 Hz
        a = warmed.step(f_ext, ZERO_OBS, float(dt))
        b = cold.step(f_ext, ZERO_OBS, float(dt))
        assert not a.expm_computed
        np.testing.assert_array_equal(a.twist_base_des, b.twist_base_des)
        np.testing.assert_array_equal(a.x_error, b.x_error)
    assert warmed.discretisation_count == n and cold.discretisation_count > 50
    with pytest.raises(InputError, match="lo <= hi"):
        warmed.warm(0.003, 0.002)


def test_composed_discretisation_equals_a_direct_one() -> None:
    adm = TwoMassAdmittance(THESIS)
    direct = TwoMassAdmittance(THESIS).discrete_system(0.012357)
    f_ext, f_obs = np.array([3.0, -2.0, 1.0, 0.5, -0.5, 0.2]), np.array([-1.0, 0.5, 0.1])
    r = adm.step(f_ext, f_obs, 0.012357)  # 123 × 100 µs + 57 µs
    for i, (_, gamma) in enumerate(direct):
        u = [f_ext[i]] + ([f_obs[BASE_INDEX[i]]] if i in BASE_INDEX else [])
        expected = gamma @ u  # from rest
        assert r.x_error[i] == pytest.approx(expected[0], rel=1e-12, abs=1e-16)
        assert r.twist_ee_rel_des[i] == pytest.approx(expected[1], rel=1e-12, abs=1e-16)
        if i in BASE_INDEX:
            assert r.twist_base_des[BASE_INDEX[i]] == pytest.approx(expected[2], rel=1e-12)


def test_x_error_from_poses_is_zero_at_equilibrium() -> None:
    p_eq, R_eq = equilibrium_pose_base(THESIS, RobotParams())
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R_eq, p_eq
    np.testing.assert_array_equal(x_error_from_poses(T, p_eq, R_eq), 0.0)


def test_x_error_from_poses_uses_the_shortest_path_in_base_axes() -> None:
    rng = np.random.default_rng(23)
    R_eq = matrix_from_rotvec([0.1, -0.2, 0.3])
    p_eq = np.array([1.0, 0.0, 0.8])
    T = np.eye(4)
    T[:3, :3] = yaw_matrix(1.5 * math.pi) @ R_eq  # 270° left is 90° right
    T[:3, 3] = p_eq + np.array([0.05, -0.02, 0.01])
    np.testing.assert_allclose(
        x_error_from_poses(T, p_eq, R_eq), [0.05, -0.02, 0.01, 0, 0, -math.pi / 2], atol=1e-12
    )
    for _ in range(30):
        r = rng.normal(size=3)
        r *= rng.uniform(0, 2 * math.pi) / np.linalg.norm(r)
        T[:3, :3] = matrix_from_rotvec(r) @ R_eq
        e = x_error_from_poses(T, p_eq, R_eq)
        assert np.linalg.norm(e[3:]) <= math.pi + 1e-12
        np.testing.assert_allclose(matrix_from_rotvec(e[3:]) @ R_eq, T[:3, :3], atol=1e-12)


def test_default_equilibrium_is_one_metre_ahead_of_the_arm_base() -> None:
    p_eq, R_eq = equilibrium_pose_base(THESIS, RobotParams())
    np.testing.assert_allclose(p_eq, [1.0, 0.0, 0.8], atol=1e-15)
    np.testing.assert_allclose(R_eq, np.eye(3), atol=0)


def test_malformed_inputs_raise_input_error() -> None:
    adm = TwoMassAdmittance(THESIS)
    with pytest.raises(InputError, match="wrench_ext"):
        adm.step(np.zeros(5), ZERO_OBS, DT)
    with pytest.raises(InputError, match="wrench_obs"):
        adm.step(np.zeros(6), [np.nan, 0.0, 0.0], DT)
    with pytest.raises(InputError, match="dt_s"):
        adm.discrete_system(0.0)


def test_back_calculation_pulls_the_virtual_base_to_within_the_bound_of_the_executed_twist() -> None:
    adm = TwoMassAdmittance(AdmittanceParams())
    for _ in range(50):  # 20 N pull: the virtual base settles at F / D_base = 1 m/s along x
        adm.step(np.array([20.0, 0, 0, 0, 0, 0]), np.zeros(3), 0.01)
    executed = np.array([0.2, 0.0, 0.0])
    held = adm.back_calculate_base(executed, 0.05, 0.1)
    # on the segment from the executed twist toward the virtual one, exactly the bound away
    assert held[0] == pytest.approx(0.25, abs=1e-12) and held[1] == 0.0 and held[2] == 0.0
    assert adm.state.twist_base[[0, 1, 5]] == pytest.approx(held, abs=0.0)
    # within the bound it changes nothing; the relative EE state is never touched
    before = adm.state
    again = adm.back_calculate_base(np.array([0.22, 0.01, 0.05]), 0.05, 0.1)
    assert again == pytest.approx(held, abs=0.0)
    after = adm.state
    assert np.array_equal(before.x_error, after.x_error)
    assert np.array_equal(before.twist_ee_rel, after.twist_ee_rel)
    # yaw is bounded on its own, with its own bound and sign
    adm.set_state(dataclasses.replace(after, twist_base=np.array([0.22, 0.01, 0, 0, 0, -0.5])))
    assert adm.back_calculate_base(np.array([0.22, 0.01, 0.0]), 0.05, 0.1)[2] == pytest.approx(-0.1)
