"""``paper-adaptive``: the paper's law plus online thrust-effectiveness (mass) estimation, an
acceleration feed-forward, body-torque and horizontal-force disturbance observers and an optional
bounded integral on the velocity error. A separate controller; ``paper`` is unchanged.

Disturbance observers (issue 19; derivation, Lyapunov and discrete stability argument in
docs/torque-rejection.md). A constant body torque (weak motor, centre-of-mass offset) leaves eq.
(17) a standing attitude error ``|J^-1 tau_d| / (k_R k_w)`` and through eq. (9)-(20) a standing
position error. ``(J w)' = tau - w x J w + tau_d`` is observed with ``y = J w``:
``yhat' = tau - w x J w + tauhat + L (y - yhat)``, ``tauhat' = gamma (y - yhat)``, ``L = 2 w_t``,
``gamma = w_t^2`` (``ADA_TQ_W``; 0 = off, eq. (17) untouched), ``tau`` the realised torque; the law
subtracts ``tauhat`` (bounded by ``ADA_TQ_MAX``). The same observer on the horizontal velocity
(``v_xy' = -theta_hat f/m_c (R e3)_xy + d_xy``, ``ADA_FXY_W``, ``ADA_FXY_MAX``) removes a constant
horizontal force (wind drag); its estimate is cancelled only on paths the rotors can fly (the
``ADA_FF_AMAX`` gate: a tether's pull is a constraint, not a disturbance).

Why. The paper's position law ``a_d = k_v e_v`` has no integral term (paper-notes erratum 4:
the text mentions "proportional-integral" and "adaptive", no equation has either). When the
mass grows from 4 to 6 kg while the law still assumes 4 kg, the rotors give only 2/3 of the
needed acceleration: the vertical velocity error must stand at ~3.3 m/s to hold altitude and
the vehicle sags. With ``k_v = 1.5 1/s`` (eq. 28) an integral on ``e_v`` alone cannot be fast:
the position/velocity/integral loop becomes unstable for integral gains above ~3 1/s at the
2/3 effectiveness, and at that gain it takes many seconds to recover a sag of a metre.

What. The mass appears as a gain on the thrust, so it is estimated as one: the vertical model
``v_z' = g - theta (f / m_c) (R e3)_z`` with ``theta = m_c / m`` (1 when the assumed mass
``m_c`` = ``CTRL_MASS`` is right). A velocity observer of that model,

    vhat' = g - theta_hat u + L (v_z - vhat),      u = f_realised / m_c * R[2, 2],
    theta_hat' = -gamma u (v_z - vhat)             (Lyapunov: V = e^2/2 + theta_err^2/(2 gamma)),

needs no differentiated velocity. Linearised, the estimation error obeys
``e'' + L e' + gamma u^2 e = 0``; with ``u ~ g``, ``gamma = (w_e / g)^2`` and ``L = 2 w_e``
(``ADA_EST_W``) give a critically damped estimate of bandwidth ``w_e``. The law then runs with
the mass ``m_hat = m_c / theta_hat``. At a steady state the estimate also absorbs any constant
vertical force (a tether's vertical pull, drag), so the vertical steady-state error goes to
zero: the estimator doubles as a vertical disturbance observer. An optional integral on the
velocity error, ``a_I' = k_i e_v`` (``ADA_KI_Z`` vertical, ``ADA_KI_XY`` horizontal), is added
to ``a_d``; both default to 0 because the estimator already removes constant vertical forces,
and the integral's phase lag on the paper's slow ``k_v`` loop made the responses worse
(on a circle the horizontal error also rotates, which an integrator lags).

Default ``w_e = 25 rad/s``, chosen from hover and case 2c runs (docs/tuning.md). The observer is
discrete with period dt: keep ``2 w_e dt`` below ~1 (it is 0.2 at 250 Hz). Motor lag is not
modelled by the estimator: with a lag time constant comparable to ``1/w_e`` lower ``ADA_EST_W``.

Acceleration feed-forward (``ADA_FF``, derivation and measurements in docs/feedforward.md).
Eq. (20) ``a_d = k_v (v1 - v)`` has none: on a curved path the acceleration v1 asks for is made
by a standing velocity error, and on a circle that is a radial offset e with
``e (r + e) = V^2 / (k_v k_p)`` (0.53 m at 2 m/s on r = 2 m). Here ``a_d = k_v (v1 - v) + a_ff``
with ``a_ff`` the derivative of eq. (9)'s v1 along the flight (:func:`v1_rate`). By default
(``ADA_FF = 1``) only its path term ``x_d''(t1) t1'``: zero at a hold point, so the hover loop
stays the paper's, and on a path a function of the state only through t1'. The other term,
``k_p (x_d'(t1) t1' - v)`` (``ADA_FF = 2``), is velocity feedback: it raises the velocity gain
from k_v to k_v + k_p and, with the eq. (28) attitude gains, leaves the attitude mode with a
damping ratio of 0.06 (the flip case then ends in a 0.056 rad oscillation). ``ADA_FF_AMAX`` keeps
the feed-forward off paths whose acceleration the rotors cannot produce (cases 2a-2c ask for
55 m/s^2; the tether carries it): feeding it forward would saturate the rotors and fight the
tether. A hold point has x_d'' = 0: no feed-forward (case 3 is unchanged).

Bounds and anti-windup.
* ``m_hat`` is projected onto ``[ADA_MRAT_MIN, ADA_MRAT_MAX] * m_c`` (``theta_hat`` clipped).
* The estimator learns only while the data are informative: the realised thrust is above
  ``ADA_EST_FMIN`` of the assumed weight and the body is within 60 deg of level
  (``R[2,2] > 0.5``). It uses the wrench actually realised after allocation/saturation when
  the flight stack reports it (:meth:`observe_realised_wrench`), else the commanded thrust.
* The integral is clipped to ``|a_I| <= ADA_I_MAX`` per axis and frozen while the rotors
  saturate in the direction the integral would push (realised thrust below the command while
  more thrust is asked for, or above it while less is).
* :meth:`freeze_adaptation` (for a landed detector) stops both. Resting on the ground looks to
  the observer like a very light vehicle; the bounds limit what that can do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from autopilot.laws.controllers.paper import PaperController, paper_law
from autopilot.laws.disturbance_observer import observer_correct, observer_predict
from autopilot.laws.position_control import position_control
from autopilot.laws.rate_feedforward import desired_rate_update, rate_feedforward_torque
from autopilot.laws.trajectory import Trajectory, interpolate_into
from autopilot.laws.types import ControlOutput, VehicleState
from sitl_common.jit import njit
from sitl_common.params import ParamSpec, read_params

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "ADA_EST_W",
        25.0,
        0.0,
        50.0,
        "rad/s",
        "Bandwidth of the thrust-effectiveness (mass) estimator; 0 = no estimation.",
    ),
    ParamSpec(
        "ADA_EST_FMIN",
        0.3,
        0.0,
        2.0,
        "",
        "The mass estimator learns only while the thrust exceeds this fraction of the assumed weight.",
    ),
    ParamSpec("ADA_MRAT_MIN", 0.5, 0.05, 1.0, "", "Lower bound of the estimated mass, as a fraction of CTRL_MASS."),
    ParamSpec("ADA_MRAT_MAX", 3.0, 1.0, 20.0, "", "Upper bound of the estimated mass, as a multiple of CTRL_MASS."),
    ParamSpec(
        "ADA_KI_Z",
        0.0,
        0.0,
        20.0,
        "1/s",
        "Integral gain on the vertical velocity error (desired acceleration per m/s per s).",
    ),
    ParamSpec("ADA_KI_XY", 0.0, 0.0, 20.0, "1/s", "Integral gain on the horizontal velocity error (0 = none)."),
    ParamSpec("ADA_I_MAX", 5.0, 0.0, 50.0, "m/s^2", "Bound of each component of the integral acceleration term."),
    ParamSpec(
        "ADA_FF",
        1,
        0,
        2,
        "",
        "Acceleration feed-forward dv1/dt (docs/feedforward.md): 0 = off (the paper's eq. (20)), "
        "1 = path term x_d''(t1) dt1/dt, 2 = full derivative of eq. (9).",
        type="int",
        values={0: "off", 1: "path term", 2: "full dv1/dt"},
    ),
    ParamSpec(
        "ADA_FF_AMAX",
        10.0,
        0.0,
        1000.0,
        "m/s^2",
        "Path acceleration |x_d''(t1)| up to which the feed-forward is applied in full; it fades to 0 at "
        "twice this value (a path the rotors cannot fly); 0 = no limit.",
    ),
    ParamSpec(
        "ADA_TQ_W",
        60.0,
        0.0,
        200.0,
        "rad/s",
        "Bandwidth of the body-torque disturbance observer (docs/torque-rejection.md); 0 = off (eq. (17) as printed). "
        "Used up to 0.5 / control period (the discrete observer's stability margin).",
    ),
    ParamSpec(
        "ADA_TQ_MAX",
        12.0,
        0.0,
        100.0,
        "N m",
        "Bound of each component of the estimated body torque disturbance (the paper vehicle's rotors make at most "
        "12.8 N m of roll/pitch torque).",
    ),
    ParamSpec(
        "ADA_FXY_W",
        5.0,
        0.0,
        30.0,
        "rad/s",
        "Bandwidth of the horizontal force (acceleration) disturbance observer; 0 = off.",
    ),
    ParamSpec(
        "ADA_FXY_MAX", 2.0, 0.0, 20.0, "m/s^2", "Bound of each component of the estimated horizontal disturbance."
    ),
    ParamSpec(
        "ADA_WFF_W",
        20.0,
        0.0,
        200.0,
        "rad/s",
        "Angular-rate feed-forward of eq. (15) (docs/torque-rejection.md section 6): bandwidth of the low-pass "
        "on the reference attitude's rate Omega_d; 0 = off (eq. (15) as printed); up to 0.5 / control period.",
    ),
    ParamSpec("ADA_WFF_MAX", 2.0, 0.0, 20.0, "rad/s", "Bound of the norm of the fed-forward desired rate Omega_d."),
)

# Layout of the adaptive memory array (one float64 array, updated in place by the kernel).
M_THETA = 0  # theta_hat = m_c / m_hat
M_VHAT = 1  # observer's vertical velocity [m/s]
M_U = 2  # vertical specific thrust of the previous period, u = f / m_c * R[2,2] [m/s^2]
M_F_CMD = 3  # thrust commanded in the previous period [N]
M_F_REAL = 4  # thrust realised in the previous period [N] (= commanded unless reported)
M_READY = 5  # 1.0 once the observer has a previous period
M_I = 6  # integral acceleration term a_I, NED [m/s^2], 3 entries
M_FROZEN = 9  # 1.0: adaptation frozen
M_R22 = 10  # R[2, 2] of the previous period: the thrust axis the last command acted along
# torque observer (docs/torque-rejection.md): y = J w, body FRD
M_HHAT = 11  # observer's angular momentum J w_hat [N m s], 3 entries
M_TQHAT = 14  # estimated body torque disturbance tau_hat [N m], 3 entries
M_TQE = 17  # the last innovation J w - hhat [N m s], 3 entries
M_TQCMD = 20  # the torque commanded in the previous period [N m], 3 entries
# horizontal force observer (docs/torque-rejection.md section 5): y = v_xy, NED
M_VXYHAT = 23  # observer's horizontal velocity [m/s], 2 entries
M_DXY = 25  # estimated horizontal disturbance acceleration [m/s^2], 2 entries
M_EXY = 27  # the last innovation v_xy - vhat_xy [m/s], 2 entries
M_UXY = 29  # horizontal specific thrust of the previous period, f / m_c (R e3)_xy [m/s^2], 2 entries
# angular-rate feed-forward (docs/torque-rejection.md section 6)
M_RD = 31  # R_d of the previous period, row-major, 9 entries
M_WD = 40  # low-passed Omega_d [rad/s], desired body frame, 3 entries
M_RD_READY = 43  # 1.0 once M_RD holds a previous R_d
M_SIZE = 44

_LEVEL_R22 = 0.5  # learn only within 60 deg of level
FF_OFF, FF_PATH, FF_FULL = 0, 1, 2
# dt1/dt divides by |x_d'|^2 + (x_d - x) . x_d'' (the nearest-point condition differentiated); it
# vanishes at the centre of curvature, where the nearest point is not unique. Below this fraction
# of |x_d'|^2 the denominator is held (on a circle: closer to the centre than r / 2, where t1'
# would exceed twice the schedule's rate at the nominal speed).
_TDOT_DEN_MIN = 0.5
_TINY_SPEED2 = 1e-12  # |x_d'|^2 [m^2/s^2] below which the reference point is at rest
_SAT_TOL_N = 1e-6
_OBS_WDT_MAX = 0.5  # largest observer bandwidth x control period used (Jury's limit: 0.83)


@njit
def adaptive_update(mem, v_ned_m_s, v1_ned_m_s, dt_s, gamma, theta_min, theta_max, f_min_n, ki_xy, ki_z, i_max):
    """Advance the estimator and the integral by one period (in place on ``mem``).

    ``v_ned_m_s`` is the velocity measured now, ``v1_ned_m_s`` the eq. (9) velocity now; the
    previous period's command is in ``mem``.
    """
    if mem[M_READY] > 0.0 and mem[M_FROZEN] == 0.0:
        e = v_ned_m_s[2] - mem[M_VHAT]
        u = mem[M_U]
        if gamma > 0.0 and mem[M_F_REAL] > f_min_n and mem[M_R22] > _LEVEL_R22:
            th = mem[M_THETA] - gamma * u * e * dt_s
            mem[M_THETA] = min(theta_max, max(theta_min, th))
        # vertical integral, frozen while saturation blocks its direction (NED: a_I,z < 0 asks
        # for more thrust)
        ez = v1_ned_m_s[2] - v_ned_m_s[2]
        short = mem[M_F_REAL] < mem[M_F_CMD] - _SAT_TOL_N  # rotors gave less than asked
        excess = mem[M_F_REAL] > mem[M_F_CMD] + _SAT_TOL_N  # rotors gave more than asked
        dz = ki_z * ez * dt_s
        if not ((short and dz < 0.0) or (excess and dz > 0.0)):
            mem[M_I + 2] = min(i_max, max(-i_max, mem[M_I + 2] + dz))
        if ki_xy > 0.0 and not (short or excess):
            for k in range(2):
                d = ki_xy * (v1_ned_m_s[k] - v_ned_m_s[k]) * dt_s
                mem[M_I + k] = min(i_max, max(-i_max, mem[M_I + k] + d))
    else:
        mem[M_VHAT] = v_ned_m_s[2]
    return mem[M_THETA]


@njit
def adaptive_predict(mem, v_ned_m_s, thrust_n, R22, dt_s, gravity_m_s2, mass_model_kg, gain_L):
    """Store this period's command and propagate the observer to the next period."""
    e = v_ned_m_s[2] - mem[M_VHAT] if mem[M_READY] > 0.0 else 0.0
    u = thrust_n / mass_model_kg * R22
    mem[M_VHAT] = mem[M_VHAT] + dt_s * (gravity_m_s2 - mem[M_THETA] * u + gain_L * e)
    mem[M_U] = u
    mem[M_F_CMD] = thrust_n
    mem[M_F_REAL] = thrust_n
    mem[M_R22] = R22
    mem[M_READY] = 1.0


@njit
def torque_update(mem, inertia_kg_m2, omega_frd_rad_s, dt_s, gamma_t, tq_max_nm):
    """Measurement step of the torque observer (docs/torque-rejection.md, eq. (TR-2)): returns
    nothing; ``mem[M_TQHAT:+3]`` is the body torque disturbance estimate [N m] to subtract.

    The observed rate is the body angular momentum ``y = J w`` [N m s], body FRD. Before the first
    period, while frozen and while off (``gamma_t = 0``) the observer only follows the measurement.
    """
    J = inertia_kg_m2
    w = omega_frd_rad_s
    y = np.empty(3)
    for i in range(3):
        y[i] = J[i, 0] * w[0] + J[i, 1] * w[1] + J[i, 2] * w[2]
    if mem[M_READY] > 0.0 and mem[M_FROZEN] == 0.0 and gamma_t > 0.0:
        observer_correct(mem[M_HHAT : M_HHAT + 3], mem[M_TQHAT : M_TQHAT + 3], y, gamma_t, dt_s, tq_max_nm,
                         mem[M_TQE : M_TQE + 3])  # fmt: skip
    else:
        for i in range(3):
            mem[M_HHAT + i] = y[i]
            mem[M_TQE + i] = 0.0


@njit
def torque_predict(mem, inertia_kg_m2, omega_frd_rad_s, torque_frd_nm, dt_s, gain_L_t):
    """Time step of the torque observer with this period's command (eq. (1)'s rotational part:
    ``(J w)' = tau - w x J w + tau_d``); the realised torque replaces it when reported."""
    J = inertia_kg_m2
    w = omega_frd_rad_s
    Jw = np.empty(3)
    for i in range(3):
        Jw[i] = J[i, 0] * w[0] + J[i, 1] * w[1] + J[i, 2] * w[2]
    m = np.empty(3)
    m[0] = torque_frd_nm[0] - (w[1] * Jw[2] - w[2] * Jw[1])
    m[1] = torque_frd_nm[1] - (w[2] * Jw[0] - w[0] * Jw[2])
    m[2] = torque_frd_nm[2] - (w[0] * Jw[1] - w[1] * Jw[0])
    observer_predict(mem[M_HHAT : M_HHAT + 3], mem[M_TQHAT : M_TQHAT + 3], mem[M_TQE : M_TQE + 3], m, dt_s, gain_L_t)
    for i in range(3):
        mem[M_TQCMD + i] = torque_frd_nm[i]


@njit
def lateral_update(mem, v_ned_m_s, dt_s, gamma_xy, a_max):
    """Measurement step of the horizontal force observer: ``mem[M_DXY:+2]`` [m/s^2], NED, is the
    horizontal acceleration the law does not command (drag, wind, a pull), to subtract from a_d.
    Same gating as :func:`torque_update`."""
    if mem[M_READY] > 0.0 and mem[M_FROZEN] == 0.0 and gamma_xy > 0.0:
        observer_correct(mem[M_VXYHAT : M_VXYHAT + 2], mem[M_DXY : M_DXY + 2], v_ned_m_s[0:2], gamma_xy, dt_s, a_max,
                         mem[M_EXY : M_EXY + 2])  # fmt: skip
    else:
        for i in range(2):
            mem[M_VXYHAT + i] = v_ned_m_s[i]
            mem[M_EXY + i] = 0.0


@njit
def lateral_predict(mem, thrust_n, R, theta, mass_model_kg, dt_s, gain_L_xy):
    """Time step of the horizontal force observer: ``v_xy' = -theta f / m_c (R e3)_xy + d_xy``."""
    m = np.empty(2)
    for i in range(2):
        u = thrust_n / mass_model_kg * R[i, 2]
        mem[M_UXY + i] = u
        m[i] = -theta * u
    observer_predict(mem[M_VXYHAT : M_VXYHAT + 2], mem[M_DXY : M_DXY + 2], mem[M_EXY : M_EXY + 2], m, dt_s, gain_L_xy)


@njit
def path_gate(t, pos, vel, acc, jerk, yaw, n, t1_s, a_max, buf):
    """``clip(2 - |x_d''(t1)| / a_max, 0, 1)``: 1 on a path the rotors can fly, 0 on one whose
    acceleration something else must carry (the tether of cases 2a-2c); 1 when ``a_max = 0``."""
    if a_max <= 0.0:
        return 1.0
    interpolate_into(t, pos, vel, acc, jerk, yaw, n, t1_s, buf)
    a_path = math.sqrt(buf[6] * buf[6] + buf[7] * buf[7] + buf[8] * buf[8])
    return min(1.0, max(0.0, 2.0 - a_path / a_max))


@njit
def v1_rate(t, pos, vel, acc, jerk, yaw, n, t1_s, at_end, x_ned_m, v_ned_m_s, k_p, corr_limit, mode, a_max, buf, out):
    """Acceleration feed-forward: dv1/dt of eq. (9) along the flight [m/s^2], NED, into ``out``.

    ``v1 = c + x_d'(t1)`` with the correction ``c = k_p (x_d(t1) - x)`` (saturated at
    ``corr_limit`` [m/s]); ``t, pos, ...`` are the trajectory's buffers, ``buf`` scratch (14,).
    The chain rule through t1 (docs/feedforward.md):

        dv1/dt = x_d''(t1) t1'  +  dc/dt,     dc/dt = k_p (x_d'(t1) t1' - v)  (unsaturated)   (FF-1)
        t1' = v . x_d'(t1) / (|x_d'(t1)|^2 + (x_d(t1) - x) . x_d''(t1))                      (FF-2)

    (t1' from differentiating the nearest-point condition ``(x_d(t1) - x) . x_d'(t1) = 0``).
    ``mode`` FF_PATH keeps the first term (what dv1/dt reduces to on the path), FF_FULL both,
    FF_OFF none. At the end of the path (and for a hold point) eq. (9) drops x_d', so only
    dc/dt with t1' = 0 remains. Feasibility gate ``a_max`` [m/s^2] > 0: the feed-forward is scaled
    by ``clip(2 - |x_d''(t1)| / a_max, 0, 1)`` (full up to a_max, none from 2 a_max on).
    Returns t1' [-].
    """
    for i in range(3):
        out[i] = 0.0
    if mode == FF_OFF:
        return 0.0
    interpolate_into(t, pos, vel, acc, jerk, yaw, n, t1_s, buf)
    tdot = 0.0
    if not at_end:
        s2 = buf[3] * buf[3] + buf[4] * buf[4] + buf[5] * buf[5]
        if s2 > _TINY_SPEED2:
            den = s2
            num = 0.0
            for i in range(3):
                den += (buf[i] - x_ned_m[i]) * buf[6 + i]
                num += v_ned_m_s[i] * buf[3 + i]
            den = max(den, _TDOT_DEN_MIN * s2)
            tdot = num / den
            # the nearest point cannot run back past the start of the path
            if t1_s <= t[0] and tdot < 0.0:
                tdot = 0.0
        for i in range(3):
            out[i] = buf[6 + i] * tdot
    if mode == FF_FULL:
        # dc/dt; the reference point moves at x_d' t1' (at rest at the end)
        dd = np.empty(3)
        dist2 = 0.0
        for i in range(3):
            dd[i] = (0.0 if at_end else buf[3 + i] * tdot) - v_ned_m_s[i]
            dist2 += (buf[i] - x_ned_m[i]) ** 2
        dist = math.sqrt(dist2)
        if k_p * dist > corr_limit:
            # c = L u, u = (x_d - x) / |x_d - x|: dc/dt = (L / |x_d - x|) (dd - u (u . dd))
            ud = 0.0
            for i in range(3):
                ud += (buf[i] - x_ned_m[i]) / dist * dd[i]
            for i in range(3):
                out[i] += corr_limit / dist * (dd[i] - (buf[i] - x_ned_m[i]) / dist * ud)
        else:
            for i in range(3):
                out[i] += k_p * dd[i]
    if a_max > 0.0:
        a_path = math.sqrt(buf[6] * buf[6] + buf[7] * buf[7] + buf[8] * buf[8])
        scale = min(1.0, max(0.0, 2.0 - a_path / a_max))
        for i in range(3):
            out[i] *= scale
    return tdot


@njit
def paper_adaptive_law(
    mem,
    v1_ned_m_s,
    velocity_ned_m_s,
    R,
    omega_frd_rad_s,
    yaw_rad,
    mass_model_kg,
    gravity_m_s2,
    inertia_kg_m2,
    k_v,
    k_R,
    k_w,
    project_thrust,
    dt_s,
    gamma,
    gain_L,
    theta_min,
    theta_max,
    f_min_n,
    ki_xy,
    ki_z,
    i_max,
    accel_ff_ned_m_s2,
    gamma_t,
    gain_L_t,
    tq_max_nm,
    gamma_xy,
    gain_L_xy,
    dxy_max,
    gate_xy,
    alpha_wff,
    wff_max,
):
    """Estimator + integral update, then the paper's law with ``m_hat`` and ``a_I + a_ff``, minus
    the estimated body torque disturbance; one call.

    ``accel_ff_ned_m_s2`` [m/s^2], NED: the acceleration feed-forward (:func:`v1_rate`), added to
    eq. (20)'s ``a_d = k_v (v1 - v)`` as the integral is. ``gamma_t`` [1/s^2], ``gain_L_t`` [1/s]
    and ``tq_max_nm`` [N m]: the torque observer (:func:`torque_update`); ``gamma_t = 0`` turns it
    off and leaves eq. (17)'s torque untouched. ``gamma_xy``, ``gain_L_xy``, ``dxy_max`` [m/s^2]:
    the horizontal force observer (:func:`lateral_update`), likewise off with ``gamma_xy = 0``;
    ``gate_xy`` in [0, 1] scales what of its estimate is cancelled (:func:`path_gate`), and, likewise,
    the angular-rate feed-forward (:mod:`autopilot.laws.rate_feedforward`; ``alpha_wff`` its
    low-pass factor ``1 - exp(-w_f dt)``, 0 = off, eq. (15) untouched; ``wff_max`` [rad/s] its bound).

    Returns ``(thrust_n, torque_frd_nm, R_d, attitude error angle, m_hat_kg)``.
    """
    theta = adaptive_update(
        mem, velocity_ned_m_s, v1_ned_m_s, dt_s, gamma, theta_min, theta_max, f_min_n, ki_xy, ki_z, i_max
    )
    m_hat = mass_model_kg / theta
    torque_update(mem, inertia_kg_m2, omega_frd_rad_s, dt_s, gamma_t, tq_max_nm)
    lateral_update(mem, velocity_ned_m_s, dt_s, gamma_xy, dxy_max)
    bias = mem[M_I : M_I + 3] + accel_ff_ned_m_s2
    if gamma_xy > 0.0:
        bias[0] -= gate_xy * mem[M_DXY]  # a_d is what the thrust must add to the disturbance
        bias[1] -= gate_xy * mem[M_DXY + 1]
    f, tau, R_d, angle, _ = paper_law(
        v1_ned_m_s,
        velocity_ned_m_s,
        R,
        omega_frd_rad_s,
        yaw_rad,
        m_hat,
        gravity_m_s2,
        inertia_kg_m2,
        k_v,
        k_R,
        k_w,
        bias,
        project_thrust,
    )
    if alpha_wff > 0.0:
        # (RF-1), added before the torque observer sees the command. Omega_d is the rate of R_ref, the
        # attitude eq. (10)-(11) give to a_d's feed-forward part alone (a_d without eq. (20)'s feedback
        # k_v (v1 - v)): the path's turning, not the loop's own transients or its sensor noise
        _, R_ref, _ = position_control(
            velocity_ned_m_s, velocity_ned_m_s, R, yaw_rad, m_hat, gravity_m_s2, k_v, bias, project_thrust
        )
        mem[M_RD_READY] = desired_rate_update(
            mem[M_RD : M_RD + 9], mem[M_WD : M_WD + 3], mem[M_RD_READY], R_ref, dt_s, alpha_wff, wff_max
        )
        rate_feedforward_torque(R, R_ref, mem[M_WD : M_WD + 3], inertia_kg_m2, k_w, gate_xy, tau)
    if gamma_t > 0.0:
        # certainty equivalence (TR-3): cancel the estimated disturbance torque
        for i in range(3):
            tau[i] -= mem[M_TQHAT + i]
        torque_predict(mem, inertia_kg_m2, omega_frd_rad_s, tau, dt_s, gain_L_t)
    if gamma_xy > 0.0:
        lateral_predict(mem, f, R, theta, mass_model_kg, dt_s, gain_L_xy)
    adaptive_predict(mem, velocity_ned_m_s, f, R[2, 2], dt_s, gravity_m_s2, mass_model_kg, gain_L)
    return f, tau, R_d, angle, m_hat


class PaperAdaptiveController(PaperController):
    """The paper's law with mass estimation, disturbance observers and a bounded integral (module docstring).

    Reads the :class:`PaperController` parameters plus every ``ADA_*`` of :data:`PARAMS`.

    Diagnostics: :attr:`mass_estimate_kg`, :attr:`integral_accel_ned_m_s2`,
    :attr:`torque_estimate_frd_nm`, :attr:`lateral_disturbance_ned_m_s2`.
    """

    name = "paper-adaptive"
    ctrl_type = 1  # CTRL_TYPE value, fixed
    PARAMS = PARAMS

    def configure(self, params: Mapping[str, float]) -> None:
        super().configure(params)
        p = read_params(PARAMS, params)
        w_e = float(p["ADA_EST_W"])
        g = self._g
        self._gamma = (w_e / g) ** 2 if g > 0 else 0.0
        self._gain_L = 2.0 * w_e
        self._theta_min = 1.0 / float(p["ADA_MRAT_MAX"])
        self._theta_max = 1.0 / float(p["ADA_MRAT_MIN"])
        self._f_min_n = float(p["ADA_EST_FMIN"]) * self._mass_kg * g
        self._ki_z = float(p["ADA_KI_Z"])
        self._ki_xy = float(p["ADA_KI_XY"])
        self._i_max = float(p["ADA_I_MAX"])
        self._ff_mode = int(p["ADA_FF"])
        self._ff_amax = float(p["ADA_FF_AMAX"])
        self._ff = np.zeros(3)
        self._ff_buf = np.empty(14)
        # the discrete observer is stable for w dt < 0.83 (docs/torque-rejection.md section 2): keep a margin
        w_t = min(float(p["ADA_TQ_W"]), _OBS_WDT_MAX / self.dt_s)
        self._gamma_t = w_t * w_t
        self._gain_L_t = 2.0 * w_t
        self._tq_max = float(p["ADA_TQ_MAX"])
        w_xy = min(float(p["ADA_FXY_W"]), _OBS_WDT_MAX / self.dt_s)
        self._gamma_xy = w_xy * w_xy
        self._gain_L_xy = 2.0 * w_xy
        self._dxy_max = float(p["ADA_FXY_MAX"])
        w_f = min(float(p["ADA_WFF_W"]), _OBS_WDT_MAX / self.dt_s)
        self._alpha_wff = 1.0 - math.exp(-w_f * self.dt_s)
        self._wff_max = float(p["ADA_WFF_MAX"])
        if getattr(self, "_mem", None) is not None:
            if w_t == 0.0:
                self._mem[M_TQHAT : M_TQHAT + 3] = 0.0  # off: nothing left to apply when turned on again
            np.clip(self._mem[M_TQHAT : M_TQHAT + 3], -self._tq_max, self._tq_max, out=self._mem[M_TQHAT : M_TQHAT + 3])
            if w_xy == 0.0:
                self._mem[M_DXY : M_DXY + 2] = 0.0
            if w_f == 0.0:
                self._mem[M_WD : M_WD + 3] = 0.0
                self._mem[M_RD_READY] = 0.0
            np.clip(self._mem[M_DXY : M_DXY + 2], -self._dxy_max, self._dxy_max, out=self._mem[M_DXY : M_DXY + 2])
            # keep the estimate, inside the (possibly new) bounds
            self._mem[M_THETA] = min(self._theta_max, max(self._theta_min, self._mem[M_THETA]))
            np.clip(self._mem[M_I : M_I + 3], -self._i_max, self._i_max, out=self._mem[M_I : M_I + 3])

    def reset(self) -> None:
        super().reset()
        self._mem = np.zeros(M_SIZE)
        self._mem[M_THETA] = 1.0

    @property
    def mass_estimate_kg(self) -> float:
        """m_hat [kg], the mass the law currently uses."""
        return self._mass_kg / float(self._mem[M_THETA])

    @property
    def torque_estimate_frd_nm(self) -> np.ndarray:
        """tau_hat [N m], body FRD: the disturbance torque the law currently cancels."""
        return self._mem[M_TQHAT : M_TQHAT + 3].copy()

    @property
    def lateral_disturbance_ned_m_s2(self) -> np.ndarray:
        """d_xy [m/s^2], NED north/east: the horizontal disturbance acceleration the law cancels."""
        return self._mem[M_DXY : M_DXY + 2].copy()

    @property
    def integral_accel_ned_m_s2(self) -> np.ndarray:
        """a_I [m/s^2], NED, the integral term added to a_d."""
        return self._mem[M_I : M_I + 3].copy()

    def freeze_adaptation(self, frozen: bool = True) -> None:
        """Stop (or resume) the estimator and the integral, e.g. while landed."""
        self._mem[M_FROZEN] = 1.0 if frozen else 0.0

    def observe_realised_wrench(self, thrust_n: float, torque_frd_nm=None) -> None:
        """The thrust [N] the actuators realised for the last command (after saturation).

        The estimator learns from it, and the integral freezes while it falls short of the
        command. Called by :class:`autopilot.laws.flight_stack.FlightStack` after allocation.
        """
        f = float(thrust_n)
        mem = self._mem
        if mem[M_READY] > 0.0:
            # re-propagate the observer with the realised instead of the commanded thrust
            u_real = f / self._mass_kg * mem[M_R22]
            mem[M_VHAT] -= self.dt_s * mem[M_THETA] * (u_real - mem[M_U])
            if self._gamma_xy > 0.0 and mem[M_F_CMD] > 0.0:
                # horizontal observer: the same thrust correction along (R e3)_xy
                ratio = f / mem[M_F_CMD]
                for i in range(2):
                    u_xy = mem[M_UXY + i] * ratio
                    mem[M_VXYHAT + i] -= self.dt_s * mem[M_THETA] * (u_xy - mem[M_UXY + i])
                    mem[M_UXY + i] = u_xy
            mem[M_U] = u_real
            mem[M_F_REAL] = f
            if torque_frd_nm is not None and self._gamma_t > 0.0:
                # the torque observer, likewise: the realised torque (saturation: no windup)
                tau = np.asarray(torque_frd_nm, dtype=float)
                mem[M_HHAT : M_HHAT + 3] += self.dt_s * (tau - mem[M_TQCMD : M_TQCMD + 3])
                mem[M_TQCMD : M_TQCMD + 3] = tau

    @property
    def desired_rate_rad_s(self) -> np.ndarray:
        """Omega_d [rad/s]: the low-passed rate of the reference attitude fed forward (zeros when off)."""
        return self._mem[M_WD : M_WD + 3].copy()

    @property
    def feedforward_accel_ned_m_s2(self) -> np.ndarray:
        """a_ff [m/s^2], NED, the acceleration feed-forward of the last update (zeros when off)."""
        return self._ff.copy()

    def update(self, state: VehicleState, trajectory: Trajectory) -> ControlOutput:
        x, v, R, w, ref = self._reference(state, trajectory)
        t, pos, vel, acc, jerk, yaw, n = trajectory.buffers()
        v1_rate(
            t,
            pos,
            vel,
            acc,
            jerk,
            yaw,
            n,
            ref.t1_s,
            ref.at_end,
            x,
            v,
            self.k_p,
            self.correction_limit_m_s,
            self._ff_mode,
            self._ff_amax,
            self._ff_buf,
            self._ff,
        )
        gate = 1.0
        if self._gamma_xy > 0.0 or self._alpha_wff > 0.0:
            gate = path_gate(t, pos, vel, acc, jerk, yaw, n, ref.t1_s, self._ff_amax, self._ff_buf)
        f, tau, R_d, angle, _ = paper_adaptive_law(
            self._mem,
            ref.v1_ned_m_s,
            v,
            R,
            w,
            ref.yaw_rad,
            self._mass_kg,
            self._g,
            self._J,
            self.k_v,
            self.k_R,
            self.k_w,
            self.project_thrust,
            self.dt_s,
            self._gamma,
            self._gain_L,
            self._theta_min,
            self._theta_max,
            self._f_min_n,
            self._ki_xy,
            self._ki_z,
            self._i_max,
            self._ff,
            self._gamma_t,
            self._gain_L_t,
            self._tq_max,
            self._gamma_xy,
            self._gain_L_xy,
            self._dxy_max,
            gate,
            self._alpha_wff,
            self._wff_max,
        )
        return ControlOutput(f, tau, R_d, angle, ref.v1_ned_m_s, ref.x_ref_ned_m, ref.t1_s)
