"""Flight after the loss of one rotor of the '+' quadrotor: relaxed hover (Mueller & D'Andrea 2014).

Pure code. The derivation, the equilibrium of the paper's vehicle and the measured results are in
docs/rotor-loss.md; in short:

- Rotor k lost: rotor k' opposite it is turned off as well, and the vehicle flies on the remaining
  pair (a, b), which spin the same way (s = +1 for motors 1, 3; -1 for 2, 4). Their summed reaction
  torque ``s kappa (T_a + T_b)`` (kappa = c_M / c_T) cannot be cancelled, so the vehicle spins about
  its body z axis until rotational drag balances it: ``r = s kappa (T_a + T_b) / c_z``.
- Relaxed hover (the symmetric one): T_a = T_b = m g / 2, primary axis n = -e3 (body up), omega =
  (0, 0, r). The thrust difference gives the one torque left, about the pair's torque axis:
  ``tau_xy = g_u (T_a - T_b)``.
- Reduced attitude: ``d_b = R^T d`` is the desired thrust direction (world, up) in the body; near
  the equilibrium d_b = (n_x, n_y, -1) and, with omega = (p, q, r), Euler's equation with the
  rotors' angular momentum ``h_z e3`` gives the linear time-invariant system (body frame)::

      p'   = -a q + tau_x / J_x        a = ((J_z - J_x) r + h_z) / J_x
      q'   =  a p + tau_y / J_y
      n_x' =  r n_y + q                (d_b' = d_b x omega)
      n_y' = -r n_x - p

  controllable with one torque axis while the body spins (a, r not both 0). An LQR gain on
  (p, q, n_x, n_y), scheduled on the measured spin rate r, gives ``T_a - T_b``. The plant's rotor
  inertia (h_z) is not known: the gain is the design that stays most stable over a range of it,
  FT_ROTOR_J_MIN..FT_ROTOR_J (0: also sitl-sim's default plant, which has none).
- Position: a PD (+I) law gives the desired acceleration, hence the thrust vector
  ``F = m (a_cmd - g e3)``, its direction d and the collective thrust ``F . (-R e3)``.

Frames: NED, body FRD, R body -> NED. Units SI. Motor numbers 1-based as in sitl_common.airframe.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from autopilot.laws.model import VehicleModel
from sitl_common.params import ParamSpec, read_param

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("FT_POS_P", 2.0, 0.0, 20.0, "1/s^2", "Rotor-loss flight: position gain."),
    ParamSpec("FT_POS_D", 2.5, 0.0, 20.0, "1/s", "Rotor-loss flight: velocity gain."),
    ParamSpec("FT_POS_I", 0.0, 0.0, 10.0, "1/s^3", "Rotor-loss flight: position integral gain."),
    ParamSpec("FT_ACC_XY_MAX", 6.0, 0.1, 10.0, "m/s^2", "Rotor-loss flight: horizontal acceleration limit."),
    ParamSpec("FT_LQR_Q_RATE", 1.0, 1e-4, 1e4, "", "Rotor-loss flight: LQR weight of the body rates p, q."),
    ParamSpec("FT_LQR_Q_AXIS", 200.0, 1e-4, 1e4, "", "Rotor-loss flight: LQR weight of the axis error n_x, n_y."),
    ParamSpec(
        "FT_DIFF_MAX",
        1.0,
        0.01,
        1.0,
        "",
        "Rotor-loss flight: largest thrust difference of the pair, as a share of the weight m g.",
    ),
    ParamSpec("FT_LQR_R", 0.02, 1e-6, 1e4, "1/N^2", "Rotor-loss flight: LQR weight of the thrust difference."),
    ParamSpec(
        "FT_ROTOR_J",
        8.0e-5,
        0.0,
        0.1,
        "kg m^2",
        "Largest rotor inertia the rotor-loss law must fly with (gyroscopic coupling of the pair).",
    ),
    ParamSpec(
        "FT_ROTOR_J_MIN",
        0.0,
        0.0,
        0.1,
        "kg m^2",
        "Smallest rotor inertia the rotor-loss law must fly with (0: also a plant without any, as "
        "sitl-sim by default); = FT_ROTOR_J: the law designed for that one value.",
    ),
    ParamSpec(
        "FT_ROT_DAMP_Z",
        0.01707,
        1e-4,
        10.0,
        "N m s/rad",
        "Yaw damping the rotor-loss law assumes: only the reported equilibrium uses it.",
    ),
)
_SPECS = {s.name: s for s in PARAMS}

# the spin rates the LQR gain is tabulated over [rad/s] (the measured rate is clamped into it)
_SPIN_TABLE_RAD_S = np.linspace(-60.0, 60.0, 241)
# robust table: designs at these shares of [h_min, h_max] and these scalings of the axis weight;
# each judged on plants at these shares (docs/rotor-loss.md, "Without rotor inertia")
_DESIGN_SHARES = (0.0, 0.5, 1.0)
_AXIS_WEIGHT_SCALES = (1.0, 0.1, 0.01)
_PLANT_SHARES = (0.0, 0.5, 1.0)


def opposite_motor(motor: int) -> int:
    """The rotor across the '+' frame from ``motor`` (1-based): 1 <-> 3, 2 <-> 4."""
    return (motor + 1) % 4 + 1


def flying_pair(lost_motor: int) -> tuple[int, int]:
    """The two rotors (1-based) the vehicle flies on after ``lost_motor`` and its opposite are off."""
    if lost_motor not in (1, 2, 3, 4):
        raise ValueError(f"lost motor must be 1..4, got {lost_motor!r}")
    a = lost_motor % 4 + 1
    return a, opposite_motor(a)


@dataclass(frozen=True)
class PairGeometry:
    """What the pair can do. torque_axis_frd_m: tau_xy per newton of (T_a - T_b), body FRD [m];
    spin: +1 counter-clockwise seen from above (both rotors); kappa_m: c_M / c_T [m]."""

    motors: tuple[int, int]
    torque_axis_frd_m: np.ndarray
    spin: int
    kappa_m: float


def pair_geometry(model: VehicleModel, lost_motor: int) -> PairGeometry:
    a, b = flying_pair(lost_motor)
    eff = model.rotors.effectiveness()
    c_t = model.rotors.thrust_coefficient
    axis = eff[1:4, a - 1].copy() / c_t
    axis[2] = 0.0
    if not np.allclose(eff[1:3, b - 1], -eff[1:3, a - 1]) or np.sign(eff[3, a - 1]) != np.sign(eff[3, b - 1]):
        raise ValueError("the rotor-loss law needs the '+' quadrotor of eq. (7) (opposite rotors, same spin)")
    return PairGeometry((a, b), axis, int(np.sign(eff[3, a - 1])), model.rotors.moment_coefficient / c_t)


@dataclass(frozen=True)
class RelaxedHover:
    """The relaxed-hover equilibrium (docs/rotor-loss.md).

    Attributes:
        lost_motor, off_motor: the lost rotor and the one turned off with it (1-based).
        thrusts_n: each rotor's thrust [N] (4,); speeds_rad_s: their speeds (4,).
        spin_rate_rad_s: omega_z [rad/s], body FRD (+: clockwise seen from above).
        axis_frd: the primary axis n (unit, body FRD; points up in the world).
        omega_frd_rad_s: the angular velocity r n, body FRD [rad/s] (3,).
        speed_margin: max speed / the pair's speed (how much harder they can push).
    """

    lost_motor: int
    off_motor: int
    thrusts_n: np.ndarray
    speeds_rad_s: np.ndarray
    spin_rate_rad_s: float
    axis_frd: np.ndarray
    omega_frd_rad_s: np.ndarray
    speed_margin: float


def relaxed_hover(model: VehicleModel, lost_motor: int, yaw_damping_nm_s_per_rad: float) -> RelaxedHover:
    """The symmetric relaxed hover after ``lost_motor``: T_a = T_b = m g / 2, n = -e3,
    r = s kappa m g / c_z (c_z = ``yaw_damping_nm_s_per_rad``, body z; tau_d = -c_z r).

    Exact for any rotor inertia: with omega = (0, 0, r) both omega x J omega and omega x h vanish.
    """
    if not yaw_damping_nm_s_per_rad > 0.0:
        raise ValueError("relaxed hover needs a yaw damping > 0 (without it the spin grows for ever)")
    geo = pair_geometry(model, lost_motor)
    weight = model.mass_kg * model.gravity_m_s2
    thrusts = np.zeros(4)
    for m in geo.motors:
        thrusts[m - 1] = weight / 2.0
    speeds = np.sqrt(thrusts / model.rotors.thrust_coefficient)
    r = geo.spin * geo.kappa_m * weight / yaw_damping_nm_s_per_rad
    return RelaxedHover(
        lost_motor=lost_motor,
        off_motor=opposite_motor(lost_motor),
        thrusts_n=thrusts,
        speeds_rad_s=speeds,
        spin_rate_rad_s=float(r),
        axis_frd=np.array([0.0, 0.0, -1.0]),
        omega_frd_rad_s=np.array([0.0, 0.0, r]),
        speed_margin=float(model.max_speed_rad_s / speeds[geo.motors[0] - 1]),
    )


def reduced_attitude_model(
    model: VehicleModel, geo: PairGeometry, spin_rate_rad_s: float, h_z: float
) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the linear model in the module docstring; state (p, q, n_x, n_y), input T_a - T_b [N]."""
    jx, jy, jz = (float(model.inertia_kg_m2[i, i]) for i in range(3))
    r = spin_rate_rad_s
    a_x = ((jz - jy) * r + h_z) / jx
    a_y = ((jz - jx) * r + h_z) / jy
    A = np.array(
        [
            [0.0, -a_x, 0.0, 0.0],
            [a_y, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, r],
            [-1.0, 0.0, -r, 0.0],
        ]
    )
    B = np.array([[geo.torque_axis_frd_m[0] / jx], [geo.torque_axis_frd_m[1] / jy], [0.0], [0.0]])
    return A, B


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K = R^-1 B^T P, P the stabilising solution of the continuous algebraic Riccati equation,
    from the stable invariant subspace of the Hamiltonian (no scipy in the autopilot's laws)."""
    n = A.shape[0]
    r_inv = np.linalg.inv(R)
    H = np.block([[A, -B @ r_inv @ B.T], [-Q, -A.T]])
    w, v = np.linalg.eig(H)
    stable = v[:, w.real < 0.0]
    if stable.shape[1] != n:
        raise np.linalg.LinAlgError("the Hamiltonian has eigenvalues on the imaginary axis (not stabilisable)")
    P = np.real(stable[n:, :] @ np.linalg.inv(stable[:n, :]))
    return r_inv @ B.T @ (0.5 * (P + P.T))


def _closed_loop_abscissa(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> float:
    """The largest real part of the eigenvalues of A - B K [1/s] (> 0: unstable)."""
    return float(np.linalg.eigvals(A - B @ K).real.max())


def _gain_at(
    model: VehicleModel, geo: PairGeometry, r: float, h_range: tuple[float, float], Q: np.ndarray, R: np.ndarray
) -> np.ndarray:
    """The gain at spin rate ``r`` for a rotor momentum anywhere in ``h_range`` (h_z [N m s]).

    One value (h_min = h_max): the LQR of that model. A range: the plant's rotor inertia is not
    known to the autopilot (sitl-sim has none by default, a real rotor has some); the sign of the
    coupling ``a`` then differs across the range for small r, and the LQR of one end destabilises
    the other (docs/rotor-loss.md). Of the LQR designs at ``_DESIGN_SHARES`` of the range with the
    axis weight scaled by ``_AXIS_WEIGHT_SCALES``, the one whose worst closed loop over plants at
    ``_PLANT_SHARES`` of the range is the most stable.
    """
    h_lo, h_hi = h_range
    if h_lo == h_hi:
        return lqr_gain(*reduced_attitude_model(model, geo, r, h_lo), Q, R)[0]
    plants = [reduced_attitude_model(model, geo, r, h_lo + f * (h_hi - h_lo)) for f in _PLANT_SHARES]
    best, best_worst = None, math.inf
    for f in _DESIGN_SHARES:
        A, B = reduced_attitude_model(model, geo, r, h_lo + f * (h_hi - h_lo))
        for scale in _AXIS_WEIGHT_SCALES:
            Qs = Q.copy()
            Qs[2:, 2:] *= scale
            try:
                K = lqr_gain(A, B, Qs, R)
            except np.linalg.LinAlgError:
                continue
            worst = max(_closed_loop_abscissa(Ap, Bp, K) for Ap, Bp in plants)
            if worst < best_worst:
                best, best_worst = K[0], worst
    if best is None:
        raise np.linalg.LinAlgError("no design stabilisable at this spin rate")
    return best


def _gain_table(
    model: VehicleModel, geo: PairGeometry, h_range: tuple[float, float], Q: np.ndarray, R: np.ndarray
) -> np.ndarray:
    """Gains over ``_SPIN_TABLE_RAD_S`` (``_gain_at``). Where no design is stabilisable (a = 0: the
    spin rate at which the body's gyroscopic coupling cancels the rotors', p and q decouple) the
    gain is interpolated from the neighbouring rates."""
    gains = np.full((_SPIN_TABLE_RAD_S.size, 4), np.nan)
    for i, r in enumerate(_SPIN_TABLE_RAD_S):
        try:
            gains[i] = _gain_at(model, geo, float(r), h_range, Q, R)
        except np.linalg.LinAlgError:
            continue
    good = np.all(np.isfinite(gains), axis=1)
    for j in range(4):
        gains[:, j] = np.interp(_SPIN_TABLE_RAD_S, _SPIN_TABLE_RAD_S[good], gains[good, j])
    return gains


class RotorLossLaw:
    """Reduced-attitude + position control on the remaining pair (module docstring).

    ``update(state, x_d, v_d, a_d)`` returns the rotor speed commands [rad/s] (n,), the lost rotor
    and its opposite at the minimum speed.
    """

    def __init__(self, model: VehicleModel, lost_motor: int, params: Mapping[str, float], dt_s: float):
        self.model = model
        self.lost_motor = int(lost_motor)
        self.geo = pair_geometry(model, self.lost_motor)
        self.dt_s = float(dt_s)
        p = {name: float(read_param(spec, params)) for name, spec in _SPECS.items()}
        self.kp, self.kd, self.ki = p["FT_POS_P"], p["FT_POS_D"], p["FT_POS_I"]
        self.acc_xy_max = p["FT_ACC_XY_MAX"]
        self.diff_max_n = p["FT_DIFF_MAX"] * model.mass_kg * model.gravity_m_s2
        self.rotor_inertia = p["FT_ROTOR_J"]
        self.rotor_inertia_min = min(p["FT_ROTOR_J_MIN"], self.rotor_inertia)
        c_t = model.rotors.thrust_coefficient
        self.thrust_max_n = c_t * model.max_speed_rad_s**2
        self.thrust_min_n = c_t * model.min_speed_rad_s**2
        # the pair's angular momentum along body z at hover thrust (the gain table's h_z), over
        # the range of rotor inertia the law must fly with
        w_hover = math.sqrt(model.mass_kg * model.gravity_m_s2 / (2.0 * c_t))
        h_ends = sorted(-self.geo.spin * j * 2.0 * w_hover for j in (self.rotor_inertia_min, self.rotor_inertia))
        h_range = (h_ends[0], h_ends[1])
        Q = np.diag([p["FT_LQR_Q_RATE"]] * 2 + [p["FT_LQR_Q_AXIS"]] * 2)
        R = np.array([[p["FT_LQR_R"]]])
        self._gains = _gain_table(model, self.geo, h_range, Q, R)
        self.reset()

    def reset(self) -> None:
        self._integral = np.zeros(3)

    def gain(self, spin_rate_rad_s: float) -> np.ndarray:
        """The LQR gain (1 x 4 row as (4,)) at the spin rate, interpolated in the table."""
        r = min(max(spin_rate_rad_s, _SPIN_TABLE_RAD_S[0]), _SPIN_TABLE_RAD_S[-1])
        return np.array([np.interp(r, _SPIN_TABLE_RAD_S, self._gains[:, i]) for i in range(4)])

    def thrust_vector_ned_n(self, state, x_d, v_d, a_d) -> np.ndarray:
        """F = m (a_cmd - g e3) [N], NED: the thrust the position law asks for."""
        e_x = np.asarray(x_d, dtype=float) - state.position_ned_m
        e_v = np.asarray(v_d, dtype=float) - state.velocity_ned_m_s
        self._integral = np.clip(self._integral + e_x * self.dt_s, -2.0, 2.0)
        a_cmd = np.asarray(a_d, dtype=float) + self.kp * e_x + self.kd * e_v + self.ki * self._integral
        h = math.hypot(a_cmd[0], a_cmd[1])
        if h > self.acc_xy_max:
            a_cmd[:2] *= self.acc_xy_max / h
        a_cmd[2] = min(max(a_cmd[2], -4.0), 0.6 * self.model.gravity_m_s2)
        return self.model.mass_kg * (a_cmd - np.array([0.0, 0.0, self.model.gravity_m_s2]))

    def update(self, state, x_d, v_d, a_d) -> np.ndarray:
        F = self.thrust_vector_ned_n(state, x_d, v_d, a_d)
        d_world = F / np.linalg.norm(F)
        d_body = state.R.T @ d_world  # desired up direction seen from the body
        p, q, r = (float(w) for w in state.omega_frd_rad_s)
        x = np.array([p, q, d_body[0], d_body[1]])
        u = -float(self.gain(r) @ x)  # T_a - T_b [N]
        # altitude first: the vertical part of F over the body axis' vertical share (tilt
        # compensation, at most 2 m g: beyond ~60 deg of tilt nothing holds the height anyway)
        up = -state.R[:, 2]
        thrust = max(-F[2] / max(-up[2], 0.5), 0.0) if -up[2] > 0.0 else 0.0
        u = min(max(u, -self.diff_max_n), self.diff_max_n)
        lim = abs(u)
        thrust = min(max(thrust, lim + 2.0 * self.thrust_min_n), 2.0 * self.thrust_max_n - lim)
        thrusts = np.full(4, self.thrust_min_n)
        a, b = self.geo.motors
        thrusts[a - 1] = 0.5 * (thrust + u)
        thrusts[b - 1] = 0.5 * (thrust - u)
        speeds = np.sqrt(np.clip(thrusts, 0.0, None) / self.model.rotors.thrust_coefficient)
        return np.clip(speeds, self.model.min_speed_rad_s, self.model.max_speed_rad_s)
