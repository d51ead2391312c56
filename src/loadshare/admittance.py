"""Two-mass admittance: F_ext and F_obs to the desired base twist and relative EE twist.

Implements (6.3)–(6.5) in the relative formulation of epfl-lasa/ridgeback_ur5_controller
(docs/spec.md §5.2). Per axis ``i`` of the control frame (origin ``grasp``, axes ``base_link``; x, y, z,
rx, ry, rz) the state is ``e`` = X_error (6.5) (grasp position error [m] / rotation vector [rad]
relative to X_eq, base axes), ``v`` = the grasp twist relative to the base (6.4) and ``w`` = the
base twist (6.3)::

    M_base ẇ = −D_base w + D v + K e + F_obs   (6.3; rows x, y, rz only; on z, rx, ry  w ≡ 0)
    M_ee   v̇ = −(D + D_ee) v − K e + F_ext     (6.4)
    ė = v                                        (6.5 differentiated)

Choices, and why:

* **Coupling damper sign.** The thesis prints ``−D Ẋ_ee`` in (6.3). A damper between the two
  masses acts with equal and opposite forces: ``−D v`` on the EE (as in (6.4)) and ``+D v`` on the
  base, which is also what the epfl-lasa code does (``+D ẋ_arm`` in its platform equation). We use
  ``+D v``; with the thesis default D = 0 (6.11) the two readings coincide.
* **One-way coupling.** ``w`` appears in neither the ``e`` nor the ``v`` equation: the base
  follows the spring, and the arm realises ``v`` on top of the base motion (the IK's secondary
  target is the base twist carried to the grasp plus ``v``, docs/spec.md §5.5). F_obs therefore moves the
  base, and the grasp with it, without changing the relative state; the human feels the obstacle
  because the base (and so the object) slows while the spring holds ``K e = F_ext``. With the
  thesis gains ``w`` is ``(K e + D v + F_obs) / D_base`` lagged by ``M_base/D_base`` (5 ms on x),
  so the base follows the spring closely, including its overshoot after a pulse.
* **Rotation rows** are linear per axis: ``ė = v`` treats the rotation-vector error as a
  small-angle coordinate (exact for rotation about a fixed axis). The state is virtual: the
  measured arm pose (:func:`x_error_from_poses`) enters it only when the controller starts or
  resumes (:meth:`TwoMassAdmittance.reset`), and the IK's pose correction (``ik.ee_position_gain``)
  steers the real grasp toward the virtual one. (An option to replace ``e`` by the measured one at
  every step, as epfl-lasa does, was never passed by any caller and went in issue 15.)
* **Exact zero-order-hold discretisation.** Per axis ``s' = A s + B u`` with ``s = (e, v, w)``
  (``(e, v)`` on z, rx, ry) and ``u = (F_ext, F_obs)`` held over the step; ``Φ = exp(A dt)`` and
  ``Γ = ∫₀^dt exp(A τ) dτ B`` come from one matrix exponential of the augmented matrix
  ``[[A, B], [0, 0]] dt``. For piecewise-constant input this is exact at any dt. Explicit Euler
  is not usable here: the thesis base is very light, ``M_base/D_base = 0.1/20 = 5 ms`` along x,
  a mode ``λ = −200 s⁻¹``; Euler's amplification ``1 + λ dt`` is −1 at 100 Hz (stability needs
  ``dt < 2 M_base/D_base = 10 ms``), so the base velocity rings at the Nyquist frequency without
  decaying (semi-implicit Euler is the same on this first-order mode). ZOH's factor is
  ``exp(−2) ≈ 0.14`` per step.
* **Measured dt** is clamped to ``[dt_min_s, dt_max_s]`` (``dt <= 0`` to ``dt_min_s``, an overrun
  to ``dt_max_s``) and the clamp is reported. It is then quantised to 1 µs and (Φ, Γ) are cached
  per quantised dt in a small LRU. One expm of the 24 × 24 augmented matrix (all six axes at once;
  its cross-axis blocks are forced to exact zeros) costs about 40 µs, a cached step about 4 µs.
  A measured dt jitters (ROS timing), so a plain per-µs cache would miss on most steps; a miss is
  therefore composed from two exactly discretised pieces, ``dt = n·100 µs + m·1 µs``, using the
  ZOH semigroup property ``Φ(a+b) = Φ(a) Φ(b)``, ``Γ(a+b) = Φ(a) Γ(b) + Γ(a)`` (exact for an input
  held over the whole step). Each piece is an expm computed once, so after a short warm-up
  (≈ 100 fine pieces and the few coarse ones around the nominal period) no step computes an
  expm. The value for a given quantised dt does not depend on the cache history.
* **The step** ``s ← Φ s + Γ u`` runs in one small compiled kernel
  (:func:`loadshare._admittance_kernels.propagate`, numba): numpy's matrix-vector products cost
  about 1 µs each at this size, mostly call overhead. It sums the same products as
  ``Φ @ s + Γ @ u`` in row order; BLAS may add them in another order, so a state can differ from
  numpy's in the last bits (about 1e-16 of the state's size).
* **Stability.** Φ of a damped axis has spectral radius < 1. With ``K = 0`` the error ``e`` is a
  pure integrator of a damped ``v`` (eigenvalue exactly 1, semisimple: the EE drifts a finite
  amount and stops), likewise ``w`` on a base axis with ``D_base = 0``;
  the one stability check, :func:`loadshare.safety.param_check.radius_without_integrators`
  (used by :func:`~loadshare.safety.param_check.require_stable`), counts these structural
  integrators as marginally stable.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from loadshare._admittance_kernels import propagate
from loadshare.arrays import FloatArray, all_finite
from loadshare.arrays import finite_vector as _vec
from loadshare.errors import InputError
from loadshare.params import AdmittanceParams, RobotParams
from loadshare.rotations import matrix_from_quat, rotvec_from_matrix, yaw_matrix

BASE_AXES = (0, 1, 5)  # control-frame axes (x, y, rz) that drive the base
_N_STATE = 15  # e (6), v (6), w on x, y, rz (3)
_N_INPUT = 9  # F_ext (6), F_obs on x, y, rz (3)
# axis each state / input belongs to; used to force exact zeros between axes
_STATE_AXIS = (*range(6), *range(6), *BASE_AXES)
_INPUT_AXIS = (*range(6), *BASE_AXES)
_COARSE_US = 100  # a quantised dt is composed from a multiple of this [µs] and a remainder


@dataclass
class AdmittanceState:
    """The admittance state (copies; editing them does not change the controller).

    Attributes:
        x_error: (6,) [m, rad] e = X_error (6.5), base axes.
        twist_ee_rel: (6,) [m/s, rad/s] v, grasp twist relative to the base, base axes.
        twist_base: (6,) [m/s, rad/s] w, base twist in base axes; z, rx, ry are always 0.
    """

    x_error: FloatArray
    twist_ee_rel: FloatArray
    twist_base: FloatArray


@dataclass
class AdmittanceResult:
    """Output of one :meth:`TwoMassAdmittance.step`.

    Attributes:
        twist_base_des: (3,) [m/s, m/s, rad/s] desired base twist (vx, vy, wz) in ``base_link``.
        twist_ee_rel_des: (6,) [m/s, rad/s] desired grasp twist relative to the base, base axes.
        x_error: (6,) [m, rad] e at the end of the step.
        dt_s: [s] the step actually integrated (clamped, quantised to 1 µs).
        dt_clamped: the measured dt was outside ``[dt_min_s, dt_max_s]``.
        expm_computed: a matrix exponential was computed in this step (a cold cache piece).
    """

    twist_base_des: FloatArray
    twist_ee_rel_des: FloatArray
    x_error: FloatArray
    dt_s: float
    dt_clamped: bool
    expm_computed: bool


class TwoMassAdmittance:
    """Two-mass admittance (6.3)–(6.5), exactly discretised; see the module docstring.

    Args:
        params: masses, dampings, stiffness (6.7)–(6.12) and the dt clamp.
        cache_size: number of composed discretisations (one per distinct quantised dt) kept in
            the LRU, >= 1.
    """

    def __init__(self, params: AdmittanceParams, cache_size: int = 64) -> None:
        if cache_size < 1:
            raise InputError(f"cache_size = {cache_size!r}: must be >= 1")
        self._params = params
        self._cache_size = int(cache_size)
        self._cache: OrderedDict[int, tuple[FloatArray, FloatArray]] = OrderedDict()
        # exactly discretised pieces by length [µs]: multiples of _COARSE_US, and 1.._COARSE_US-1
        self._pieces: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._A, self._B = self._continuous_system()
        self._discretisations = 0
        self._s = np.zeros(_N_STATE)

    @property
    def params(self) -> AdmittanceParams:
        """The parameters this admittance was built with."""
        return self._params

    @property
    def state(self) -> AdmittanceState:
        """A copy of the current state."""
        w = np.zeros(6)
        w[list(BASE_AXES)] = self._s[12:]
        return AdmittanceState(self._s[:6].copy(), self._s[6:12].copy(), w)

    @property
    def discretisation_count(self) -> int:
        """How many matrix exponentials :meth:`step` computed so far (cold pieces)."""
        return self._discretisations

    def set_state(self, state: AdmittanceState) -> None:
        """Continue from ``state`` (e.g. another admittance's, when parameters change at run time)."""
        self._s[:6] = _vec("x_error", state.x_error, 6)
        self._s[6:12] = _vec("twist_ee_rel", state.twist_ee_rel, 6)
        self._s[12:] = _vec("twist_base", state.twist_base, 6)[list(BASE_AXES)]

    def base_twist(self) -> FloatArray:
        """(3,) a copy of the virtual base twist (vx, vy, wz) [m/s, m/s, rad/s] (``state`` without
        building the whole state)."""
        return self._s[12:].copy()

    def set_base_twist(self, twist_base: FloatArray) -> None:
        """Set the virtual base twist (vx, vy, wz), keeping e and v: ``set_state`` of the state with
        that base twist (the same check: every state component finite)."""
        w = np.asarray(twist_base, dtype=np.float64)
        if w.shape == (3,) and all_finite(w) and all_finite(self._s[:12]):
            self._s[12:] = w
            return
        state = self.state  # a non-finite component: the full check (it raises)
        state.twist_base[list(BASE_AXES)] = w
        self.set_state(state)

    def back_calculate_base(
        self, twist_executed: ArrayLike, bound_linear_mps: float, bound_yaw_radps: float
    ) -> FloatArray:
        """Anti-windup: keep the virtual base twist within a bound of what was executed.

        Back-calculation (Åström & Hägglund): after the safety layer and the limits have cut the
        command, the virtual base velocity ``w`` of (6.3) is pulled back to within
        ``bound_linear_mps`` (planar, as a vector) and ``bound_yaw_radps`` of the executed twist,
        so that it cannot run ahead while a constraint holds the base and lunge when it releases.
        Only ``w`` changes: ``e`` and ``v`` (the EE, one-way coupled) are untouched, and with the
        light thesis base (M/D = 5 ms) ``w`` returns to the force balance within a step, so an
        unconstrained base is not slowed.

        Args:
            twist_executed: (3,) [m/s, m/s, rad/s] the commanded (vx, vy, wz) after every limit.
            bound_linear_mps: largest ``|w_xy − u_xy|`` kept [m/s], >= 0.
            bound_yaw_radps: largest ``|w_z − u_z|`` kept [rad/s], >= 0.

        Returns:
            (3,) the virtual base twist after the correction [m/s, m/s, rad/s].
        """
        u0, u1, u2 = _vec("twist_executed", twist_executed, 3).tolist()
        w = self._s[12:]
        w0, w1, w2 = w.tolist()  # plain floats: the same IEEE arithmetic as numpy's scalars
        dx, dy = w0 - u0, w1 - u1
        ahead = math.hypot(dx, dy)
        if ahead > bound_linear_mps:
            k = bound_linear_mps / ahead
            w[0], w[1] = u0 + k * dx, u1 + k * dy
        dz = w2 - u2
        if abs(dz) > bound_yaw_radps:
            w[2] = u2 + math.copysign(bound_yaw_radps, dz)
        return w.copy()

    def reset(self, x_error: ArrayLike | None = None) -> None:
        """Put the system at rest (v = w = 0) with error ``x_error`` (default zero).

        Args:
            x_error: (6,) [m, rad] initial e, e.g. from :func:`x_error_from_poses`.
        """
        self._s = np.zeros(_N_STATE)
        if x_error is not None:
            self._s[:6] = _vec("x_error", x_error, 6)

    def step(
        self,
        wrench_ext: ArrayLike,
        wrench_obs: ArrayLike,
        dt_s: float,
    ) -> AdmittanceResult:
        """Propagate the state over one control period with the inputs held (exact ZOH).

        Args:
            wrench_ext: (6,) [N, N·m] F_ext in the control frame (the human, from the wrench
                pipeline).
            wrench_obs: (3,) [N, N, N·m] F_obs on the base (fx, fy, tau_z), base axes.
            dt_s: [s] measured time since the previous step; clamped to ``[dt_min_s, dt_max_s]``.

        Returns:
            The :class:`AdmittanceResult` (state at the end of the step).

        Raises:
            InputError: on wrongly shaped or non-finite inputs, or a NaN ``dt_s``.
        """
        f_ext = _vec("wrench_ext", wrench_ext, 6)
        f_obs = _vec("wrench_obs", wrench_obs, 3)
        phi, gamma, h, clamped, computed = self.discretised(dt_s)
        self._s = propagate(phi, gamma, self._s, f_ext, f_obs)
        return AdmittanceResult(
            twist_base_des=self._s[12:].copy(),
            twist_ee_rel_des=self._s[6:12].copy(),
            x_error=self._s[:6].copy(),
            dt_s=h,
            dt_clamped=clamped,
            expm_computed=computed,
        )

    def discretised(self, dt_s: float) -> tuple[FloatArray, FloatArray, float, bool, bool]:
        """The exact ZOH step a :meth:`step` of ``dt_s`` integrates: (Φ, Γ, the step [s] (clamped
        to ``[dt_min_s, dt_max_s]``, quantised to 1 µs), whether ``dt_s`` was clamped, whether a
        matrix exponential was computed now).

        Raises:
            InputError: ``dt_s`` is NaN.
        """
        dt_raw = float(dt_s)
        if math.isnan(dt_raw):
            raise InputError(
                f"dt_s = {dt_s!r}: must be a number (it is clamped to "
                f"[{self._params.dt_min_s}, {self._params.dt_max_s}])"
            )
        p = self._params
        clamped = dt_raw < p.dt_min_s or dt_raw > p.dt_max_s
        key = max(1, round(min(max(dt_raw, p.dt_min_s), p.dt_max_s) * 1e6))
        phi, gamma, computed = self._lookup(key)
        return phi, gamma, key * 1e-6, clamped, computed

    @property
    def state_vector(self) -> FloatArray:
        """The live (15,) state (e, v, then w as (vx, vy, wz)) that compiled steps read; replace it
        with :meth:`replace_state_vector`, never in place."""
        return self._s

    def replace_state_vector(self, s: FloatArray) -> None:
        """Continue from the (15,) state ``s`` a compiled step computed from :attr:`state_vector`
        (kept as given, not checked: its producer checked it)."""
        self._s = s

    def warm(self, dt_lo_s: float, dt_hi_s: float) -> int:
        """Discretise ahead every piece a step with a dt in ``[dt_lo_s, dt_hi_s]`` composes.

        A loop on a measured clock (a ROS node) sees a new dt almost every cycle in its first
        seconds, and each new piece is a matrix exponential inside a cycle (about 0.1 ms, several
        times that when cold). Warming at start-up moves them out of the loop; the steps are the
        same to the bit (the same pieces, composed the same way).

        Args:
            dt_lo_s, dt_hi_s: the range [s] (clamped to ``[dt_min_s, dt_max_s]``), lo <= hi.

        Returns:
            The number of pieces computed now (0 when all were already there).
        """
        p = self._params
        if not (math.isfinite(dt_lo_s) and math.isfinite(dt_hi_s) and dt_lo_s <= dt_hi_s):
            raise InputError(
                f"dt range = [{dt_lo_s!r}, {dt_hi_s!r}]: must be finite with lo <= hi"
            )
        lo_us = max(1, round(min(max(dt_lo_s, p.dt_min_s), p.dt_max_s) * 1e6))
        hi_us = max(1, round(min(max(dt_hi_s, p.dt_min_s), p.dt_max_s) * 1e6))
        before = self._discretisations
        for coarse in range(lo_us // _COARSE_US, hi_us // _COARSE_US + 1):
            self._piece(coarse * _COARSE_US)
        for fine in range(1, min(_COARSE_US, hi_us + 1)):
            self._piece(fine)
        return self._discretisations - before

    def discrete_system(self, dt_s: float) -> list[tuple[FloatArray, FloatArray]]:
        """Per-axis exact ZOH discretisation at ``dt_s`` (not clamped, not quantised), for analysis.

        Args:
            dt_s: [s] step, > 0.

        Returns:
            Six ``(Φ, Γ)`` pairs for axes x, y, z, rx, ry, rz. On x, y, rz the state is (e, v, w)
            and the input (F_ext, F_obs): Φ is 3×3, Γ 3×2; on z, rx, ry the state is (e, v) and
            the input F_ext: Φ is 2×2, Γ 2×1.
        """
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise InputError(f"dt_s = {dt_s!r}: must be a finite number > 0")
        phi, gamma = self._discretise(dt_s)
        out = []
        for i in range(6):
            rows = [k for k, axis in enumerate(_STATE_AXIS) if axis == i]
            cols = [k for k, axis in enumerate(_INPUT_AXIS) if axis == i]
            out.append((phi[np.ix_(rows, rows)].copy(), gamma[np.ix_(rows, cols)].copy()))
        return out

    # ----------------------------------------------------------------------------------------------
    def _continuous_system(self) -> tuple[FloatArray, FloatArray]:
        """ẋ = A x + B u of (6.3)–(6.5), state x = (e, v, w), input u = (F_ext, F_obs rows x, y, rz).

        Implements (6.3)–(6.5) (see the module docstring for the coupling damper's sign).
        """
        p = self._params
        A = np.zeros((_N_STATE, _N_STATE))
        B = np.zeros((_N_STATE, _N_INPUT))
        for i in range(6):
            m = p.mass_ee[i]
            A[i, 6 + i] = 1.0  # (6.5): ė = v, e = X_error the relative pose minus X_eq
            A[6 + i, i] = -p.stiffness[i] / m  # (6.4): M_ee v̇ = −K e ...
            A[6 + i, 6 + i] = -(p.damping_coupling[i] + p.damping_ee[i]) / m  # (6.4) ... − (D + D_ee) v
            B[6 + i, i] = 1.0 / m  # (6.4) ... + F_ext  [1/kg]
        for j, i in enumerate(BASE_AXES):
            m = p.mass_base[i]
            A[12 + j, i] = p.stiffness[i] / m  # (6.3): M_base ẇ = K e ...
            A[12 + j, 6 + i] = p.damping_coupling[i] / m  # (6.3) ... + D v (equal and opposite)
            A[12 + j, 12 + j] = -p.damping_base[i] / m  # (6.3) ... − D_base w
            B[12 + j, 6 + j] = 1.0 / m  # (6.3) ... + F_obs  [1/kg]
        return A, B

    def _discretise(self, dt_s: float) -> tuple[FloatArray, FloatArray]:
        n = _N_STATE + _N_INPUT
        aug = np.zeros((n, n))
        aug[:_N_STATE, :_N_STATE] = self._A * dt_s
        aug[:_N_STATE, _N_STATE:] = self._B * dt_s
        E = scipy.linalg.expm(aug)
        state_axis, input_axis = np.array(_STATE_AXIS), np.array(_INPUT_AXIS)
        phi = np.where(state_axis[:, None] == state_axis, E[:_N_STATE, :_N_STATE], 0.0)
        gamma = np.where(state_axis[:, None] == input_axis, E[:_N_STATE, _N_STATE:], 0.0)
        return phi, gamma

    def _lookup(self, key_us: int) -> tuple[FloatArray, FloatArray, bool]:
        entry = self._cache.get(key_us)
        if entry is not None:
            self._cache.move_to_end(key_us)
            return entry[0], entry[1], False
        before = self._discretisations
        coarse_us, fine_us = divmod(key_us, _COARSE_US)
        phi_c, gamma_c = self._piece(coarse_us * _COARSE_US)
        phi_f, gamma_f = self._piece(fine_us)
        phi = phi_c @ phi_f
        gamma = phi_c @ gamma_f + gamma_c
        self._cache[key_us] = (phi, gamma)
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return phi, gamma, self._discretisations > before

    def _piece(self, length_us: int) -> tuple[FloatArray, FloatArray]:
        if length_us == 0:
            return np.eye(_N_STATE), np.zeros((_N_STATE, _N_INPUT))
        entry = self._pieces.get(length_us)
        if entry is None:
            entry = self._discretise(length_us * 1e-6)
            self._discretisations += 1
            self._pieces[length_us] = entry
        return entry


def x_error_from_poses(
    T_base_grasp: ArrayLike, p_eq_base: ArrayLike, R_eq_base: ArrayLike
) -> FloatArray:
    """X_error (6.5) from the measured grasp pose: position error and shortest-path rotation vector.

    The rotation part is ``log(R R_eqᵀ)``, expressed in base axes like the twists of the control
    frame (docs/spec.md §5.2 writes ``log(R_eq⁻¹ R)``, the same rotation expressed in the X_eq frame:
    ``log(R R_eqᵀ) = R_eq log(R_eqᵀ R)``; epfl-lasa computes ``q q_eq⁻¹``, i.e. ``R R_eqᵀ``).
    Its angle is at most π.

    Args:
        T_base_grasp: (4, 4) pose of ``grasp`` in ``base_link``.
        p_eq_base: (3,) [m] equilibrium grasp position in ``base_link``.
        R_eq_base: (3, 3) equilibrium grasp orientation in ``base_link``.

    Returns:
        (6,) [m, rad] (position error, rotation vector), base axes.
    """
    T = np.asarray(T_base_grasp, dtype=np.float64)
    if T.shape != (4, 4) or not all_finite(T):
        raise InputError(f"T_base_grasp = {T_base_grasp!r}: must be a finite 4×4 matrix")
    p_eq = _vec("p_eq_base", p_eq_base, 3)
    R_eq = np.asarray(R_eq_base, dtype=np.float64)
    if R_eq.shape != (3, 3):
        raise InputError(f"R_eq_base: shape {R_eq.shape} is not the required (3, 3)")
    # (6.5): X_error = X_base→ee − X_eq
    return np.concatenate([T[:3, 3] - p_eq, rotvec_from_matrix(T[:3, :3] @ R_eq.T)])


def equilibrium_pose_base(
    params: AdmittanceParams, robot: RobotParams
) -> tuple[FloatArray, FloatArray]:
    """X_eq (6.6) in ``base_link``: the ``arm_base_link`` position carried through the mount.

    With the defaults, (−1, 0, 0.5) in ``arm_base_link`` (mounted at (0, 0, 0.30), yaw π) is
    (1, 0, 0.8) in ``base_link``: 1 m ahead of the arm base, 0.5 m above it.

    Args:
        params: admittance parameters (``eq_position_arm_base_m``, ``eq_quat_base_xyzw``).
        robot: robot parameters (``arm_mount_xyz_m``, ``arm_mount_yaw_rad``).

    Returns:
        ``(p_eq_base (3,) [m], R_eq_base (3, 3))``.
    """
    # (6.2)/(6.6): the relative pose the spring holds, X_base→ee = X_eq at rest
    R_mount = yaw_matrix(robot.arm_mount_yaw_rad)
    p_eq = np.asarray(robot.arm_mount_xyz_m) + R_mount @ np.asarray(params.eq_position_arm_base_m)
    return p_eq, matrix_from_quat(params.eq_quat_base_xyzw)
