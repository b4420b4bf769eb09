"""Geometric tracking controller on SE(3): Lee, Leok & McClamroch 2010 (the paper's ref. [20]).

Lee's frame is already NED-like (e3 down, thrust ``-f R e3``), so the law is written as published
(equation numbers are those of Lee et al. 2010, "Geometric tracking control of a quadrotor UAV on
SE(3)", CDC 2010)::

    e_x = x - x_d(t),  e_v = v - v_d(t)                                        (Lee 6, 7)
    A   = -k_x e_x - k_v e_v - m g e3 + m x_d''
    b_3c = -A / |A|,   f = -A . R e3                                           (Lee 12, 15)
    b_2c = (b_3c x b_1d) / |b_3c x b_1d|,   R_c = [b_2c x b_3c, b_2c, b_3c]
    Omega_c = (R_c^T R_c')^vee
    e_R = 1/2 (R_c^T R - R^T R_c)^vee,   e_Omega = Omega - R^T R_c Omega_c    (Lee 10, 11)
    M = -k_R e_R - k_Omega e_Omega + Omega x J Omega
        - J (hat(Omega) R^T R_c Omega_c - R^T R_c Omega_c')                   (Lee 16)

The reference is time-indexed: ``x_d(t) = trajectory.sample(state.t_s)``. ``R_c'`` is analytic:
``A'`` uses the trajectory jerk and the acceleration the model predicts for the thrust the
actuator will realise (``g e3 - f'/m R e3``, see below; drag and tether are unknown to the law),
``b_1d'`` the yaw rate (a backward difference of the sampled yaw across control periods).
``Omega_c'`` is a backward difference of ``Omega_c`` across control periods through a
first-order low-pass (``LEE_WDOT_TAU``); Lee et al. leave its computation open.

Deviation needed for rotor actuators: the thrust in the A' prediction. Lee 2010 predicts the
acceleration with the commanded f, which may be negative (upside down, paper case 3: f = -39 N).
Rotors cannot realise that (eq. (7): thrust >= 0; the allocator gives the ~2 N the roll torque
needs) nor more than their maximum (~162 N here). With f < 0 the predicted A', hence Omega_c, is
wrong, and the feed-forward -k_Omega e_Omega (e_Omega = Omega - R^T R_c Omega_c) outweighs
-k_R e_R, which is only sin(2 deg) k_R near the inverted equilibrium: M_x = +0.17 N m turned the
vehicle further upside down and it fell 100 m. So the prediction uses
``f' = clip(f, f_lo, f_hi)``, the thrust the actuator is expected to realise
(:meth:`LeeController.thrust_prediction_bounds`): the flight stack reports the realised thrust
after allocation (:meth:`LeeController.observe_realised_wrench`); where it exceeded the command
the actuator has a floor there (f_lo = realised), where it fell short a ceiling (f_hi =
realised), where it matched nothing is assumed. Before any report (first period after a reset)
f' >= 0 unless the actuator is known to push (told by :meth:`set_actuator_can_push`, or learnt
from a negative realised thrust; this is a property of the actuator and survives ``reset``). The
commanded f, R_c and the moment law are Lee's; with the ideal-wrench actuator (realised =
commanded) the law is exactly Lee 2010.

Known property, not corrected (it is the law, not its implementation): the A' prediction knows
no external force. On the tethered high-speed circle (paper case 2) the tether tension is
200-550 N (50-140 m/s^2 on 4 kg), so Omega_c is far off and the vehicle tumbles, with the ideal
actuator as much as with rotors; predicting A' from the measured acceleration instead (an
experiment, not Lee's law) kept it upright.

Set-point limits (beyond Lee 2010, as PX4's multicopter position controller has them; issue 26:
a 2 m step at full speed or a landing from 2 m/s flipped the vehicle). Lee's translational law
is a velocity loop around a position loop: ``-k_x e_x - k_v e_v = k_v (v_sp - v)`` with
``v_sp = v_d - (k_x / k_v) e_x``. :func:`limit_acceleration` clamps ``v_sp`` (``LEE_XY_VEL_MAX``
horizontally, ``LEE_Z_VEL_MAX`` vertically), then the commanded acceleration
``a_sp = k_v / m (v_sp - v) + x_d''`` (``LEE_ACC_HOR_MAX`` horizontally; ``LEE_ACC_UP_MAX`` up,
``LEE_ACC_DN_MAX`` down, so that the thrust vector ``g e3 - a_sp`` keeps pointing up: beyond g
down, Lee's ``b_3c = -A / |A|`` is an upside-down attitude), then the tilt of the thrust vector
(``LEE_TILT_MAX``, PX4's MPC_TILTMAX_AIR) by shortening its horizontal part. When nothing is
clamped Lee's law runs unchanged, bit for bit (:func:`lee_step` on the given reference); when
something is, it runs on the reference ``x_d = x, v_d = v, x_d'' = a_sp`` (limited), jerk 0, and
``k_x = k_v = 0``, so that ``A = m (a_sp - g e3)``, ``A' = 0`` (no feed-forward through a
saturation, as PX4), and ``R_c``, ``f``, the moment law are Lee's for that acceleration.

Default gains. Lee's numerical example (m = 4.34 kg, J = diag(0.0820, 0.0845, 0.1377)) uses
k_x = 16 m, k_v = 5.6 m, k_R = 8.81, k_Omega = 2.54. The translational gains are declared per unit
mass (``LEE_KX`` = 16 1/s^2, ``LEE_KV`` = 5.6 1/s) and multiplied by the *assumed* mass, which keeps
Lee's translational closed loop (omega_n = 4 rad/s, zeta = 0.7) for our 4 kg vehicle
(k_x = 64 N/m, k_v = 22.4 N s/m). Our J_xx = J_yy = 0.082 equals Lee's J_xx (and is within 3 % of
his J_yy), so k_R = 8.81 N m/rad and k_Omega = 2.54 N m s/rad keep his roll/pitch loop
(omega_n ~ 10.4 rad/s, zeta ~ 1.5); with our J_zz = 0.149 (Lee 0.1377) yaw is ~8 % slower.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from autopilot.laws.controllers.base import Controller
from autopilot.laws.so3 import rotation_angle
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ControlOutput, VehicleState
from sitl_common.jit import njit
from sitl_common.params import ParamSpec, read_params

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "LEE_KX",
        16.0,
        0.0,
        1000.0,
        "1/s^2",
        "Lee position gain per unit assumed mass: k_x = LEE_KX * m (Lee 2010 example: 16).",
    ),
    ParamSpec(
        "LEE_KV",
        5.6,
        0.0,
        200.0,
        "1/s",
        "Lee velocity gain per unit assumed mass: k_v = LEE_KV * m (Lee 2010 example: 5.6).",
    ),
    ParamSpec("LEE_KR", 8.81, 0.0, 1000.0, "N m/rad", "Lee attitude gain k_R (Lee 2010 example: 8.81)."),
    ParamSpec(
        "LEE_KOMEGA", 2.54, 0.0, 200.0, "N m s/rad", "Lee angular-velocity gain k_Omega (Lee 2010 example: 2.54)."
    ),
    ParamSpec(
        "LEE_WDOT_TAU",
        0.02,
        0.0,
        1.0,
        "s",
        "Time constant of the low-pass on the finite-difference Omega_c' feed-forward.",
    ),
)

LIMIT_PARAMS = (
    ParamSpec(
        "LEE_LIMITS",
        1,
        0,
        1,
        "",
        "Lee: 1 = the set-point limits LEE_*_MAX act (PX4-like), 0 = Lee 2010 exactly, unlimited.",
        type="int",
        values={0: "off (Lee 2010)", 1: "on"},
    ),
    ParamSpec(
        "LEE_TILT_MAX",
        math.radians(45.0),
        math.radians(5.0),
        math.radians(89.0),
        "rad",
        "Lee: limit on the tilt of the commanded thrust vector (PX4 MPC_TILTMAX_AIR, 45 deg).",
    ),
    ParamSpec(
        "LEE_XY_VEL_MAX", 12.0, 0.1, 50.0, "m/s", "Lee: limit on the horizontal velocity set-point v_d - k_x/k_v e_x."
    ),
    ParamSpec("LEE_Z_VEL_MAX", 5.0, 0.1, 50.0, "m/s", "Lee: limit on the vertical velocity set-point (up and down)."),
    ParamSpec("LEE_ACC_HOR_MAX", 15.0, 0.1, 200.0, "m/s^2", "Lee: limit on the horizontal commanded acceleration."),
    ParamSpec(
        "LEE_ACC_UP_MAX",
        30.0,
        0.1,
        200.0,
        "m/s^2",
        "Lee: limit on the upward commanded acceleration (the paper's quadrotor: ~30 beyond gravity).",
    ),
    ParamSpec(
        "LEE_ACC_DN_MAX",
        0.9 * 9.80665,
        0.1,
        9.5,
        "m/s^2",
        "Lee: limit on the downward commanded acceleration (below g: the thrust vector keeps pointing up).",
    ),
)
_LIMIT_NAMES = tuple(sp.name for sp in LIMIT_PARAMS[1:])
PARAMS = PARAMS + LIMIT_PARAMS
_L_TILT, _L_XY_VEL, _L_Z_VEL, _L_ACC_HOR, _L_ACC_UP, _L_ACC_DN = range(len(_LIMIT_NAMES))
_CLAMP_TOL = 1e-12  # a clamp that moves a value by less is no clamp (round-off)

_DEGENERATE = 1e-9  # |A| [N] or |b3 x b1d| below which a direction is undefined
_THRUST_TOL_N = 1e-6  # realised and commanded thrust differing by less [N] count as equal
_GAP_PERIODS = 5.0  # a time step longer than this many control periods restarts the differences

# Layout of the controller's memory array (kept in one float64 array so one kernel call does it all).
_M_HAS_PREV, _M_T_PREV, _M_YAW_PREV, _M_YAW_RATE = 0, 1, 2, 3
_M_WC_PREV = 4  # 3 entries: Omega_c of the previous period [rad/s]
_M_WC_DOT = 7  # 3 entries: filtered Omega_c' [rad/s^2]
_MEM_SIZE = 10


@njit
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit
def desired_rotation(b3, b3_dot, yaw_rad, yaw_rate_rad_s, R):
    """R_c = [b_2c x b_3c, b_2c, b_3c] with b_2c = b_3c x b_1d / |.|, b_1d = [cos yaw, sin yaw, 0].

    Also returns R_c' from ``b3_dot`` [1/s] and the yaw rate [rad/s]. When b_3c is (nearly) along
    b_1d the heading is undefined; the current body x axis (then y axis) of ``R`` stands in for
    b_1d, with zero derivative.

    Returns:
        (R_c (3, 3), R_c' (3, 3) [1/s]), body FRD -> NED.
    """
    b1d = np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])
    b1d_dot = yaw_rate_rad_s * np.array([-math.sin(yaw_rad), math.cos(yaw_rad), 0.0])
    c = _cross(b3, b1d)
    nc = _norm(c)
    if nc < 1e-6:
        b1d_dot = np.zeros(3)
        b1d = R[:, 0].copy()
        c = _cross(b3, b1d)
        nc = _norm(c)
        if nc < 1e-6:
            b1d = R[:, 1].copy()
            c = _cross(b3, b1d)
            nc = _norm(c)
    c_dot = _cross(b3_dot, b1d) + _cross(b3, b1d_dot)
    b2 = c / nc
    b2_dot = (c_dot - b2 * _dot(b2, c_dot)) / nc
    b1 = _cross(b2, b3)
    b1_dot = _cross(b2_dot, b3) + _cross(b2, b3_dot)
    Rc = np.empty((3, 3))
    Rc_dot = np.empty((3, 3))
    for i in range(3):
        Rc[i, 0], Rc[i, 1], Rc[i, 2] = b1[i], b2[i], b3[i]
        Rc_dot[i, 0], Rc_dot[i, 1], Rc_dot[i, 2] = b1_dot[i], b2_dot[i], b3_dot[i]
    return Rc, Rc_dot


@njit
def lee_command(x, v, R, xd, vd, ad, jd, yaw_rad, yaw_rate_rad_s, k_x, k_v, mass_kg, gravity_m_s2, f_lo_n, f_hi_n):
    """Translational part of Lee's law: thrust, commanded attitude and its angular velocity.

    Args:
        x, v: position [m] and velocity [m/s], NED, (3,).
        R: attitude body FRD -> NED, (3, 3).
        xd, vd, ad, jd: x_d(t) and its first three derivatives, NED, (3,).
        yaw_rad, yaw_rate_rad_s: heading of b_1d and its rate.
        k_x [N/m], k_v [N s/m]: absolute gains. mass_kg, gravity_m_s2: the assumed model.
        f_lo_n, f_hi_n: bounds [N] of the thrust the actuator is expected to realise for this
            command (-inf, inf: it realises f exactly, Lee 2010). Only the acceleration that
            predicts A' (hence Omega_c) uses ``clip(f, f_lo_n, f_hi_n)``; f itself is returned
            unclipped.

    Returns:
        (f [N] along -z body (negative allowed), R_c (3, 3), Omega_c [rad/s] (3,) body frame of R_c).
    """
    m, g = mass_kg, gravity_m_s2
    A = np.empty(3)
    for i in range(3):
        A[i] = -k_x * (x[i] - xd[i]) - k_v * (v[i] - vd[i]) + m * ad[i]
    A[2] -= m * g
    Re3 = R[:, 2].copy()
    f = -_dot(A, Re3)  # Lee (15)
    # A' with the model-predicted acceleration for the thrust the actuator will realise (see the
    # module docstring: rotors cannot realise f < 0 nor more than their maximum).
    f_real = min(max(f, f_lo_n), f_hi_n)
    A_dot = np.empty(3)
    for i in range(3):
        a_pred = -f_real / m * Re3[i]
        if i == 2:
            a_pred += g
        A_dot[i] = -k_x * (v[i] - vd[i]) - k_v * (a_pred - ad[i]) + m * jd[i]
    nA = _norm(A)
    if nA < _DEGENERATE:
        b3 = Re3
        b3_dot = np.zeros(3)
    else:
        u = A / nA
        b3 = -u  # Lee (12)
        b3_dot = -(A_dot - u * _dot(u, A_dot)) / nA
    Rc, Rc_dot = desired_rotation(b3, b3_dot, yaw_rad, yaw_rate_rad_s, R)
    W = Rc.T @ Rc_dot  # skew-symmetric up to rounding; take its antisymmetric part
    Wc = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
    return f, Rc, Wc


@njit
def lee_moment(R, omega, Rc, Wc, Wc_dot, k_R, k_omega, J):
    """Lee (16): M [N m] body FRD, and the angle of R^T R_c [rad] in [0, pi]."""
    E = Rc.T @ R
    e_R = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])  # Lee (10)
    Q = R.T @ Rc
    QW = Q @ Wc
    QWd = Q @ Wc_dot
    Jw = J @ omega
    ff = _cross(omega, QW) - QWd  # hat(Omega) R^T R_c Omega_c - R^T R_c Omega_c'
    Jff = J @ ff
    gyro = _cross(omega, Jw)
    M = np.empty(3)
    for i in range(3):
        e_w = omega[i] - QW[i]  # Lee (11)
        M[i] = -k_R * e_R[i] - k_omega * e_w + gyro[i] - Jff[i]
    return M, rotation_angle(Q)


@njit
def lee_step(t_s, x, v, R, omega, xd, vd, ad, jd, yaw_rad, gains, mass_kg, gravity_m_s2, J, dt_s, f_lo_n, f_hi_n, mem):
    """One control period of Lee's law; updates ``mem`` (the differences' memory) in place.

    ``gains`` = [k_x N/m, k_v N s/m, k_R N m/rad, k_Omega N m s/rad, Omega_c' filter tau s];
    ``f_lo_n``, ``f_hi_n``: the realisable-thrust bounds of :func:`lee_command`.
    Returns ``(f, M, R_c, att_err)``.
    """
    h = t_s - mem[_M_T_PREV]
    fresh = mem[_M_HAS_PREV] == 0.0 or h < 0.0 or h > _GAP_PERIODS * dt_s
    if fresh:
        yaw_rate = 0.0
    elif h > 0.0:
        dyaw = (yaw_rad - mem[_M_YAW_PREV] + math.pi) % (2.0 * math.pi) - math.pi  # wrap to [-pi, pi)
        yaw_rate = dyaw / h
    else:  # same instant again: keep the previous period's estimates
        yaw_rate = mem[_M_YAW_RATE]
    f, Rc, Wc = lee_command(
        x, v, R, xd, vd, ad, jd, yaw_rad, yaw_rate, gains[0], gains[1], mass_kg, gravity_m_s2, f_lo_n, f_hi_n
    )
    Wc_dot = np.empty(3)
    alpha = h / (gains[4] + h) if h > 0.0 else 0.0
    for i in range(3):
        if fresh:
            Wc_dot[i] = 0.0
        else:
            raw = (Wc[i] - mem[_M_WC_PREV + i]) / h if h > 0.0 else 0.0
            Wc_dot[i] = mem[_M_WC_DOT + i] + alpha * (raw - mem[_M_WC_DOT + i])
    M, att_err = lee_moment(R, omega, Rc, Wc, Wc_dot, gains[2], gains[3], J)
    if fresh or h > 0.0:
        mem[_M_HAS_PREV] = 1.0
        mem[_M_T_PREV] = t_s
        mem[_M_YAW_PREV] = yaw_rad
        mem[_M_YAW_RATE] = yaw_rate
        for i in range(3):
            mem[_M_WC_PREV + i] = Wc[i]
            mem[_M_WC_DOT + i] = Wc_dot[i]
    return f, M, Rc, att_err


@njit
def _clamp_norm2(a, b, limit):
    """(a, b) scaled to norm at most ``limit``; and whether it was."""
    n = math.sqrt(a * a + b * b)
    if n > limit * (1.0 + _CLAMP_TOL) and n > 0.0:
        return a * limit / n, b * limit / n, True
    return a, b, False


@njit
def limit_acceleration(x, v, xd, vd, ad, k_x, k_v, mass_kg, gravity_m_s2, limits):
    """The commanded acceleration of Lee's translational law [m/s^2, NED] within the set-point
    limits (module docstring), and whether any limit acted.

    ``limits`` = [tilt rad, xy velocity m/s, z velocity m/s, horizontal accel, up accel, down
    accel m/s^2] (the order of ``LIMIT_PARAMS`` after LEE_LIMITS); ``k_x`` [N/m], ``k_v`` [N s/m] absolute."""
    kx, kv = k_x / mass_kg, k_v / mass_kg
    a = np.empty(3)
    limited = False
    if kv > 0.0:
        v_sp = np.empty(3)
        for i in range(3):
            v_sp[i] = vd[i] - kx / kv * (x[i] - xd[i])
        v_sp[0], v_sp[1], c = _clamp_norm2(v_sp[0], v_sp[1], limits[_L_XY_VEL])
        limited = limited or c
        vz = min(max(v_sp[2], -limits[_L_Z_VEL]), limits[_L_Z_VEL])
        if abs(vz - v_sp[2]) > _CLAMP_TOL * (1.0 + abs(v_sp[2])):
            limited = True
        v_sp[2] = vz
        for i in range(3):
            a[i] = kv * (v_sp[i] - v[i]) + ad[i]
    else:
        for i in range(3):
            a[i] = -kx * (x[i] - xd[i]) + ad[i]
    a[0], a[1], c = _clamp_norm2(a[0], a[1], limits[_L_ACC_HOR])
    limited = limited or c
    az = min(max(a[2], -limits[_L_ACC_UP]), limits[_L_ACC_DN])  # NED: up is negative
    if abs(az - a[2]) > _CLAMP_TOL * (1.0 + abs(a[2])):
        limited = True
    a[2] = az
    # tilt of the thrust vector g e3 - a (its vertical part g - a_z > 0 after the clamp above)
    a[0], a[1], c = _clamp_norm2(a[0], a[1], (gravity_m_s2 - a[2]) * math.tan(limits[_L_TILT]))
    return a, limited or c


@njit
def lee_step_limited(t_s, x, v, R, omega, xd, vd, ad, jd, yaw_rad, gains, mass_kg, gravity_m_s2, J, dt_s, f_lo_n,
                     f_hi_n, limits, mem):  # fmt: skip
    """:func:`lee_step` within the set-point limits (module docstring); returns its
    ``(f, M, R_c, att_err)`` and whether a limit acted."""
    a_sp, limited = limit_acceleration(x, v, xd, vd, ad, gains[0], gains[1], mass_kg, gravity_m_s2, limits)
    if not limited:
        f, M, Rc, att_err = lee_step(
            t_s, x, v, R, omega, xd, vd, ad, jd, yaw_rad, gains, mass_kg, gravity_m_s2, J, dt_s, f_lo_n, f_hi_n, mem
        )
        return f, M, Rc, att_err, False
    # Lee's own step keeps its memory (yaw rate, Omega_c and its filtered derivative) continuous
    # for when the limits let go; the command is the law for the limited acceleration with no
    # feed-forward through the saturation (Omega_c from the yaw rate only, Omega_c' = 0). Feeding
    # Lee's A' through (measured): its model-predicted acceleration follows the vehicle's own
    # attitude and a landing from 2 m/s oscillated 15-100 deg in tilt and flipped; keeping Lee's
    # Omega_c beside the limited R_c tumbled the flip recovery (paper case 3) after the righting;
    # a memory that saw Omega_c jump at each switch spiked Omega_c' and did the same.
    lee_step(t_s, x, v, R, omega, xd, vd, ad, jd, yaw_rad, gains, mass_kg, gravity_m_s2, J, dt_s, f_lo_n, f_hi_n, mem)
    zero = np.zeros(3)
    f, Rc, Wc = lee_command(
        x, v, R, x, v, a_sp, zero, yaw_rad, mem[_M_YAW_RATE], 0.0, 0.0, mass_kg, gravity_m_s2, f_lo_n, f_hi_n
    )
    M, att_err = lee_moment(R, omega, Rc, Wc, zero, gains[2], gains[3], J)
    return f, M, Rc, att_err, True
    # Lee's own step (its Omega_c and Omega_c' continue, and its memory), then R_c, f and the
    # moment for the limited acceleration
    lee_step(t_s, x, v, R, omega, xd, vd, ad, jd, yaw_rad, gains, mass_kg, gravity_m_s2, J, dt_s, f_lo_n, f_hi_n, mem)
    A = mass_kg * a_sp
    A[2] -= mass_kg * gravity_m_s2
    Re3 = R[:, 2].copy()
    f = -_dot(A, Re3)
    b3 = -A / _norm(A)  # |A| >= m (g - LEE_ACC_DN_MAX) > 0
    Rc, _ = desired_rotation(b3, np.zeros(3), yaw_rad, mem[_M_YAW_RATE], R)
    Wc = mem[_M_WC_PREV : _M_WC_PREV + 3].copy()
    Wc_dot = mem[_M_WC_DOT : _M_WC_DOT + 3].copy()
    M, att_err = lee_moment(R, omega, Rc, Wc, Wc_dot, gains[2], gains[3], J)
    return f, M, Rc, att_err, True


class LeeController(Controller):
    """Lee, Leok & McClamroch 2010 geometric tracking on SE(3), time-indexed reference."""

    name = "lee"
    ctrl_type = 2  # CTRL_TYPE value, fixed
    PARAMS = PARAMS

    def configure(self, params: Mapping[str, float]) -> None:
        p = read_params(PARAMS, params)
        m = float(self.model.mass_kg)
        self._gains = np.array([p["LEE_KX"] * m, p["LEE_KV"] * m, p["LEE_KR"], p["LEE_KOMEGA"], p["LEE_WDOT_TAU"]])
        self._J = np.ascontiguousarray(self.model.inertia_kg_m2, dtype=float)
        self._m = m
        self._g = float(self.model.gravity_m_s2)
        self._limits = np.array([p[n] for n in _LIMIT_NAMES], dtype=float)
        self._limits_on = bool(p["LEE_LIMITS"])
        self.limited = False  # the last update clamped the set-point (module docstring)

    def reset(self) -> None:
        self._mem = np.zeros(_MEM_SIZE)
        # What the actuator realised for the last command (none observed yet after a reset).
        self._f_cmd_last = math.nan
        self._f_real_last = math.nan
        if not hasattr(self, "_can_push"):
            self._can_push = False  # a property of the actuator: kept across resets

    @property
    def actuator_can_push(self) -> bool:
        """True when the actuator is known to realise negative thrust (ideal wrench)."""
        return self._can_push

    def set_actuator_can_push(self, can_push: bool) -> None:
        """Tell the law whether the actuator realises negative thrust (default: it does not,
        until :meth:`observe_realised_wrench` reports a negative realised thrust)."""
        self._can_push = bool(can_push)

    def observe_realised_wrench(self, thrust_n: float, torque_frd_nm=None) -> None:
        """The thrust [N] the actuator realised for the last command (after allocation and
        saturation); the next A' prediction uses it. Called by
        :class:`autopilot.laws.flight_stack.FlightStack` after allocation."""
        f = float(thrust_n)
        self._f_real_last = f
        if f < 0.0:
            self._can_push = True

    def thrust_prediction_bounds(self) -> tuple[float, float]:
        """(f_lo, f_hi) [N]: the range the next command's realised thrust is predicted to lie in.

        Before any observation: [0, inf) (rotors cannot push), or unbounded if the actuator can
        push. After one: where the last realised thrust differed from the command, the actuator
        saturated on that side and the realised value bounds the prediction on that side;
        where they agree, nothing more is assumed (an exact actuator keeps Lee 2010 exactly).
        """
        f_lo = -math.inf if self._can_push else 0.0
        f_hi = math.inf
        cmd, real = self._f_cmd_last, self._f_real_last
        if math.isfinite(cmd) and math.isfinite(real):
            tol = _THRUST_TOL_N + 1e-9 * abs(cmd)
            if real > cmd + tol:
                f_lo = max(f_lo, real)
            elif real < cmd - tol:
                f_hi = real
                f_lo = min(f_lo, f_hi)
            else:
                f_lo = -math.inf  # realised as commanded: no bound learned, none assumed
        return f_lo, f_hi

    @property
    def gains(self) -> dict[str, float]:
        """Absolute gains in use: k_x [N/m], k_v [N s/m], k_R [N m/rad], k_Omega [N m s/rad]."""
        g = self._gains
        return {"k_x": g[0], "k_v": g[1], "k_R": g[2], "k_Omega": g[3], "wdot_tau_s": g[4]}

    def update(self, state: VehicleState, trajectory: Trajectory) -> ControlOutput:
        """One control period at ``state.t_s``."""
        t = state.t_s
        ref = trajectory.sample(t)
        f_lo, f_hi = self.thrust_prediction_bounds()
        args = (
            t,
            state.position_ned_m,
            state.velocity_ned_m_s,
            state.R,
            state.omega_frd_rad_s,
            ref.position_ned_m,
            ref.velocity_ned_m_s,
            ref.acceleration_ned_m_s2,
            ref.jerk_ned_m_s3,
            ref.yaw_rad,
            self._gains,
            self._m,
            self._g,
            self._J,
            self.dt_s,
            f_lo,
            f_hi,
        )
        if self._limits_on:
            f, M, Rc, att_err, self.limited = lee_step_limited(*args, self._limits, self._mem)
        else:
            f, M, Rc, att_err = lee_step(*args, self._mem)
            self.limited = False
        self._f_cmd_last = f
        self._f_real_last = math.nan  # until the stack reports what this command realised
        return ControlOutput(
            thrust_n=f,
            torque_frd_nm=M,
            R_desired=Rc,
            att_err_rad=att_err,
            v_desired_ned_m_s=ref.velocity_ned_m_s,
            x_ref_ned_m=ref.position_ned_m,
            t1_s=t,
        )
