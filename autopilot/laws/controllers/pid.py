"""Cascaded PID baseline, laid out the way PX4's multicopter stack is (mc_pos_control +
mc_att_control + mc_rate_control), in SI units.

::

    position P      v_sp = v_d(t) + K_p,pos (x_d(t) - x)               clamped to the speed limits
    velocity PID    a_sp = a_d(t) (x PID_ACC_FF) + K_p e_v + I - K_d dv/dt   (D on measurement)
    acceleration    a_lim = a_sp clamped to PID_ACC_HOR_MAX, PID_ACC_UP_MAX, PID_ACC_DN_MAX (PID_ACC_LIMITS 1)
    thrust vector   T = g e3 - a_lim (specific force along body z), tilt limit and T_z >= 0.1 g;
                    b_3d = T / |T|; R_d from b_3d and b_1d = [cos yaw, sin yaw, 0]
                    (the same construction as Lee's law)
    thrust          f = m |T| clamp(cos(tilt) / cos(PID_TILT_MAX), 0, 1),  cos(tilt) = (R e3) . e3
    attitude P      omega_sp = K_att log(R^T R_d)^vee                  (SO(3) error, no Euler angles)
    rate PID        alpha_sp = K_p e_w + I - K_d d(omega)/dt          (D on measurement)
    torque          tau = J alpha_sp + omega x J omega

Thrust cut beyond the tilt limit: rotors push only along the body axis. Upside down (paper case
3) a thrust |T| drives the vehicle downwards, and the vertical loop raises it as the vehicle
falls (this diverged with the ideal actuator and fell 18 m with rotors). So the collective
thrust is scaled down while the vehicle's own tilt exceeds the tilt limit, to zero at 90 deg and
beyond: the vehicle rights itself first with the thrust near idle (rotors: what the roll/pitch
torque needs), then climbs. With the default 60 deg limit the factor is ArduPilot's "inverted
factor" clamp(2 cos(tilt), 0, 1) (AC_AttitudeControl_Multi, angle boost). Within the tilt limit
nothing changes, so normal flight is unaffected. (PX4 applies |T| whatever the attitude.)

Set-point limits (issue 26, PX4's MPC_*): tilt (``PID_TILT_MAX``, MPC_TILTMAX_AIR), velocity
(``PID_XY_VEL_MAX``, ``PID_Z_VEL_MAX``) and minimum vertical thrust have always been part of this
baseline, and the results in docs/ were flown with them; the acceleration limits
(``PID_ACC_HOR_MAX``, ``PID_ACC_UP_MAX``, ``PID_ACC_DN_MAX``, PX4's MPC_ACC_HOR_MAX /
MPC_ACC_UP_MAX / MPC_ACC_DOWN_MAX) are new and switched by ``PID_ACC_LIMITS`` (scenario runs set
it 0, as they set LEE_LIMITS 0, so published results do not move). Within them the cascade is
unchanged bit for bit. Why PID_* and LEE_* rather than one shared MPC_* set: the two baselines
were published with different limits (PID 60 deg, Lee 45 deg; PID's limits always on, Lee's
switched), so one shared set would change one baseline's defaults and results; each law declares
its own once, with the same defaults where they mean the same thing (the acceleration limits).

Anti-windup: each velocity integrator component stops integrating while the tilt/thrust limit
clips the acceleration in the direction its error pushes, all of them while the thrust is cut
as above (the commanded acceleration is not being applied, so the velocity error is no evidence
of a force to learn; otherwise the integrators wind up while the vehicle rights itself and
falls, and it then hovers off the setpoint for seconds), and each is clamped to
``PID_VEL_I_MAX``; the rate integrators are clamped to ``PID_RATE_I_MAX``. Both are in output units (m/s^2,
rad/s^2), so the clamps do not move when an I gain is retuned.

Default gains (chosen for m = 4 kg, J = diag(0.082, 0.082, 0.149), control at 100-500 Hz; see the
``PARAMS`` descriptions). The loops are spaced in bandwidth as a PX4 tune is: rate ~20 rad/s
(yaw ~10), attitude 6.5 1/s (PX4's MC_ROLL_P default), velocity 4 1/s, position 1.5 1/s
horizontally (PX4 MPC_XY_P 0.95: raised because it halved the circle-tracking lag here without
overshoot) and 1 1/s vertically (PX4 MPC_Z_P 1, MPC_Z_VEL_P_ACC 4, MPC_Z_VEL_I_ACC 2). The rate D
term is small: it mainly adds damping against the one-period delay at 100 Hz. The tilt limit is 60
deg (PX4 default 45 deg; raised so that the
baseline is not handicapped on fast circles; it is a parameter).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from autopilot.laws.controllers.base import Controller
from autopilot.laws.controllers.lee import desired_rotation
from autopilot.laws.so3 import log_so3
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ControlOutput, VehicleState
from sitl_common.jit import njit
from sitl_common.params import ParamSpec, read_params

PARAMS = (
    ParamSpec(
        "PID_POS_XY_P", 1.5, 0.0, 20.0, "1/s", "Horizontal position gain (velocity setpoint per metre of error)."
    ),
    ParamSpec("PID_POS_Z_P", 1.0, 0.0, 20.0, "1/s", "Vertical position gain (velocity setpoint per metre of error)."),
    ParamSpec(
        "PID_XY_VEL_MAX", 12.0, 0.0, 50.0, "m/s", "Limit on the horizontal velocity setpoint (feed-forward included)."
    ),
    ParamSpec(
        "PID_Z_VEL_MAX", 5.0, 0.0, 50.0, "m/s", "Limit on the vertical velocity setpoint (feed-forward included)."
    ),
    ParamSpec("PID_VEL_XY_P", 4.0, 0.0, 50.0, "1/s", "Horizontal velocity P gain (m/s^2 per m/s)."),
    ParamSpec("PID_VEL_XY_I", 1.0, 0.0, 50.0, "1/s^2", "Horizontal velocity I gain (m/s^2 per m)."),
    ParamSpec("PID_VEL_XY_D", 0.1, 0.0, 5.0, "", "Horizontal velocity D gain on the measured acceleration."),
    ParamSpec("PID_VEL_Z_P", 4.0, 0.0, 50.0, "1/s", "Vertical velocity P gain (m/s^2 per m/s)."),
    ParamSpec("PID_VEL_Z_I", 2.0, 0.0, 50.0, "1/s^2", "Vertical velocity I gain (m/s^2 per m)."),
    ParamSpec("PID_VEL_Z_D", 0.0, 0.0, 5.0, "", "Vertical velocity D gain on the measured acceleration."),
    ParamSpec("PID_VEL_I_MAX", 5.0, 0.0, 50.0, "m/s^2", "Bound on each velocity-integrator component."),
    ParamSpec("PID_ACC_FF", 1.0, 0.0, 1.0, "", "Weight of the trajectory acceleration feed-forward (0 = off)."),
    ParamSpec("PID_TILT_MAX", math.radians(60.0), 0.0, math.radians(89.0), "rad", "Tilt limit of the thrust vector."),
    ParamSpec("PID_ATT_P", 6.5, 0.0, 50.0, "1/s", "Roll/pitch attitude P gain (rate setpoint per radian)."),
    ParamSpec("PID_ATT_YAW_P", 2.8, 0.0, 50.0, "1/s", "Yaw attitude P gain (rate setpoint per radian)."),
    ParamSpec("PID_RATE_MAX", 3.8, 0.0, 50.0, "rad/s", "Limit on each body-rate setpoint component."),
    ParamSpec("PID_RATE_P", 20.0, 0.0, 500.0, "1/s", "Roll/pitch rate P gain (rad/s^2 per rad/s)."),
    ParamSpec("PID_RATE_I", 10.0, 0.0, 500.0, "1/s^2", "Roll/pitch rate I gain (rad/s^2 per rad)."),
    ParamSpec("PID_RATE_D", 0.05, 0.0, 5.0, "", "Roll/pitch rate D gain on the measured angular acceleration."),
    ParamSpec("PID_YAWRATE_P", 10.0, 0.0, 500.0, "1/s", "Yaw rate P gain (rad/s^2 per rad/s)."),
    ParamSpec("PID_YAWRATE_I", 5.0, 0.0, 500.0, "1/s^2", "Yaw rate I gain (rad/s^2 per rad)."),
    ParamSpec("PID_RATE_I_MAX", 10.0, 0.0, 500.0, "rad/s^2", "Bound on each rate-integrator component."),
    ParamSpec("PID_D_LPF_HZ", 30.0, 0.1, 1000.0, "Hz", "Cut-off of the low-pass on both measured derivatives."),
    # Acceleration set-point limits (issue 26; PX4 MPC_ACC_HOR_MAX / MPC_ACC_UP_MAX / MPC_ACC_DOWN_MAX,
    # with Lee's LEE_ACC_* defaults): appended, so the gain indices above keep their places.
    ParamSpec(
        "PID_ACC_LIMITS",
        1,
        0,
        1,
        "",
        "PID: 1 = the acceleration set-point limits PID_ACC_*_MAX act (PX4-like), 0 = off (the baseline as published).",
        type="int",
        values={0: "off", 1: "on"},
    ),
    ParamSpec("PID_ACC_HOR_MAX", 15.0, 0.1, 200.0, "m/s^2", "PID: limit on the horizontal acceleration set-point."),
    ParamSpec("PID_ACC_UP_MAX", 30.0, 0.1, 200.0, "m/s^2", "PID: limit on the upward acceleration set-point."),
    ParamSpec(
        "PID_ACC_DN_MAX",
        0.9 * 9.80665,
        0.1,
        9.5,
        "m/s^2",
        "PID: limit on the downward acceleration set-point (below g: the thrust vector keeps pointing up).",
    ),
)

# Order of the gains array the kernel reads (one array: one kernel call per update).
_GAIN_NAMES = tuple(s.name for s in PARAMS)
(
    _G_POS_XY_P,
    _G_POS_Z_P,
    _G_XY_VMAX,
    _G_Z_VMAX,
    _G_VXY_P,
    _G_VXY_I,
    _G_VXY_D,
    _G_VZ_P,
    _G_VZ_I,
    _G_VZ_D,
    _G_VI_MAX,
    _G_ACC_FF,
    _G_TILT,
    _G_ATT_P,
    _G_ATT_YAW_P,
    _G_RATE_MAX,
    _G_R_P,
    _G_R_I,
    _G_R_D,
    _G_Y_P,
    _G_Y_I,
    _G_RI_MAX,
    _G_LPF_HZ,
    _G_ACC_ON,
    _G_ACC_HOR,
    _G_ACC_UP,
    _G_ACC_DN,
) = range(len(PARAMS))

_MIN_TZ_G = 0.1  # the thrust vector keeps at least this fraction of g pointing up (PX4: MPC_THR_MIN)
_GAP_PERIODS = 5.0  # a time step longer than this many control periods restarts the derivatives

# Memory layout
_M_HAS_PREV, _M_T_PREV = 0, 1
_M_VEL_I, _M_RATE_I, _M_V_PREV, _M_W_PREV, _M_ACC_F, _M_WDOT_F = 2, 5, 8, 11, 14, 17
_MEM_SIZE = 20


@njit
def pid_step(t_s, x, v, R, omega, xd, vd, ad, yaw_rad, gains, mass_kg, gravity_m_s2, J, dt_s, mem):
    """One control period of the cascade; updates ``mem`` (integrators, filters) in place.

    Args: state (NED position [m], velocity [m/s], R body FRD -> NED, omega FRD [rad/s]), the
    reference x_d, v_d, a_d (NED) and yaw [rad] at ``t_s``, ``gains`` in the order of ``PARAMS``,
    the assumed model, the nominal control period ``dt_s`` [s].

    Returns ``(f [N], tau [N m] FRD, R_d, att_err [rad], v_sp [m/s] NED)``.
    """
    g = gravity_m_s2
    h = t_s - mem[_M_T_PREV]
    fresh = mem[_M_HAS_PREV] == 0.0 or h < 0.0 or h > _GAP_PERIODS * dt_s
    step = (not fresh) and h > 0.0  # a new period: differentiate and integrate over h
    if fresh:
        h = 0.0
    # Derivatives on measurement through one low-pass each.
    alpha = 0.0
    if step:
        tau_f = 1.0 / (2.0 * math.pi * gains[_G_LPF_HZ])
        alpha = h / (tau_f + h)
    acc_f = np.empty(3)
    wdot_f = np.empty(3)
    for i in range(3):
        if fresh:
            acc_f[i] = 0.0
            wdot_f[i] = 0.0
        elif step:
            acc_f[i] = mem[_M_ACC_F + i] + alpha * ((v[i] - mem[_M_V_PREV + i]) / h - mem[_M_ACC_F + i])
            wdot_f[i] = mem[_M_WDOT_F + i] + alpha * ((omega[i] - mem[_M_W_PREV + i]) / h - mem[_M_WDOT_F + i])
        else:
            acc_f[i] = mem[_M_ACC_F + i]
            wdot_f[i] = mem[_M_WDOT_F + i]
    vel_i = np.empty(3)
    rate_i = np.empty(3)
    for i in range(3):
        vel_i[i] = 0.0 if fresh else mem[_M_VEL_I + i]
        rate_i[i] = 0.0 if fresh else mem[_M_RATE_I + i]

    # Position P -> velocity setpoint, feed-forward included, clamped like PX4's.
    v_sp = np.empty(3)
    v_sp[0] = vd[0] + gains[_G_POS_XY_P] * (xd[0] - x[0])
    v_sp[1] = vd[1] + gains[_G_POS_XY_P] * (xd[1] - x[1])
    v_sp[2] = vd[2] + gains[_G_POS_Z_P] * (xd[2] - x[2])
    vxy = math.hypot(v_sp[0], v_sp[1])
    if vxy > gains[_G_XY_VMAX]:
        v_sp[0] *= gains[_G_XY_VMAX] / vxy
        v_sp[1] *= gains[_G_XY_VMAX] / vxy
    v_sp[2] = min(gains[_G_Z_VMAX], max(-gains[_G_Z_VMAX], v_sp[2]))

    # Velocity PID -> acceleration setpoint.
    e_v = v_sp - v
    kp = (gains[_G_VXY_P], gains[_G_VXY_P], gains[_G_VZ_P])
    ki = (gains[_G_VXY_I], gains[_G_VXY_I], gains[_G_VZ_I])
    kd = (gains[_G_VXY_D], gains[_G_VXY_D], gains[_G_VZ_D])
    a_sp = np.empty(3)
    for i in range(3):
        a_sp[i] = gains[_G_ACC_FF] * ad[i] + kp[i] * e_v[i] + vel_i[i] - kd[i] * acc_f[i]

    # Acceleration set-point limits (PX4's MPC_ACC_*): a value is assigned only where a limit is
    # exceeded, so within them the cascade is the unlimited one bit for bit. The thrust vector is
    # built from the limited a_lim; the anti-windup below compares a_sp with what is applied, so a
    # component these limits clip stops integrating as one the tilt limit clips does.
    a_lim = a_sp.copy()
    if gains[_G_ACC_ON] != 0.0:
        axy = math.hypot(a_lim[0], a_lim[1])
        if axy > gains[_G_ACC_HOR]:
            a_lim[0] *= gains[_G_ACC_HOR] / axy
            a_lim[1] *= gains[_G_ACC_HOR] / axy
        if a_lim[2] < -gains[_G_ACC_UP]:  # NED: up is negative
            a_lim[2] = -gains[_G_ACC_UP]
        elif a_lim[2] > gains[_G_ACC_DN]:
            a_lim[2] = gains[_G_ACC_DN]

    # Thrust vector T = g e3 - a_sp (specific force along +z body), with PX4's priorities:
    # keep a minimum vertical component, then limit the tilt by shortening the horizontal part.
    T = -a_lim
    T[2] += g
    T[2] = max(T[2], _MIN_TZ_G * g)
    txy = math.hypot(T[0], T[1])
    txy_max = T[2] * math.tan(gains[_G_TILT])
    if txy > txy_max:
        T[0] *= txy_max / txy
        T[1] *= txy_max / txy
    a_sat = -T
    a_sat[2] += g
    nT = math.sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2])
    b3 = T / nT
    # Collective thrust: |T|, cut while the vehicle itself is tilted beyond the tilt limit, to
    # zero at 90 deg and beyond (ArduPilot's "inverted factor": with the default 60 deg limit the
    # factor is clamp(2 cos(tilt), 0, 1), as in its angle boost). Rotors push only along the
    # body axis: upside down, thrust would drive the vehicle downwards (and the vertical loop
    # would raise it as it falls), so the vehicle rights itself first with thrust near idle.
    cos_tilt = R[2, 2]  # (R e3) . e3
    thr_factor = min(1.0, max(0.0, cos_tilt / math.cos(gains[_G_TILT])))
    f = mass_kg * nT * thr_factor
    Rd, _ = desired_rotation(b3, np.zeros(3), yaw_rad, 0.0, R)

    # Conditional integration: freeze a component while the limits clip it in the direction
    # its error pushes, and all of them while the thrust is cut (the commanded acceleration is
    # not being applied, so the velocity error says nothing about a force to learn).
    for i in range(3):
        clipped = a_sp[i] - a_sat[i]
        if thr_factor >= 1.0 and not (abs(clipped) > 1e-9 and clipped * e_v[i] > 0.0):
            vel_i[i] += ki[i] * e_v[i] * h
        vel_i[i] = min(gains[_G_VI_MAX], max(-gains[_G_VI_MAX], vel_i[i]))

    # Attitude P on the SO(3) error (body frame) -> rate setpoint.
    e_R = log_so3(R.T @ Rd)
    att_err = math.sqrt(e_R[0] * e_R[0] + e_R[1] * e_R[1] + e_R[2] * e_R[2])
    w_sp = np.empty(3)
    w_sp[0] = gains[_G_ATT_P] * e_R[0]
    w_sp[1] = gains[_G_ATT_P] * e_R[1]
    w_sp[2] = gains[_G_ATT_YAW_P] * e_R[2]

    # Rate PID -> angular acceleration -> torque.
    rkp = (gains[_G_R_P], gains[_G_R_P], gains[_G_Y_P])
    rki = (gains[_G_R_I], gains[_G_R_I], gains[_G_Y_I])
    rkd = (gains[_G_R_D], gains[_G_R_D], 0.0)
    alpha_sp = np.empty(3)
    for i in range(3):
        w_sp[i] = min(gains[_G_RATE_MAX], max(-gains[_G_RATE_MAX], w_sp[i]))
        e_w = w_sp[i] - omega[i]
        alpha_sp[i] = rkp[i] * e_w + rate_i[i] - rkd[i] * wdot_f[i]
        rate_i[i] += rki[i] * e_w * h
        rate_i[i] = min(gains[_G_RI_MAX], max(-gains[_G_RI_MAX], rate_i[i]))
    Jw = J @ omega
    tau = J @ alpha_sp
    tau[0] += omega[1] * Jw[2] - omega[2] * Jw[1]
    tau[1] += omega[2] * Jw[0] - omega[0] * Jw[2]
    tau[2] += omega[0] * Jw[1] - omega[1] * Jw[0]

    if fresh or step:
        mem[_M_HAS_PREV] = 1.0
        mem[_M_T_PREV] = t_s
        for i in range(3):
            mem[_M_VEL_I + i] = vel_i[i]
            mem[_M_RATE_I + i] = rate_i[i]
            mem[_M_V_PREV + i] = v[i]
            mem[_M_W_PREV + i] = omega[i]
            mem[_M_ACC_F + i] = acc_f[i]
            mem[_M_WDOT_F + i] = wdot_f[i]
    return f, tau, Rd, att_err, v_sp


class PidController(Controller):
    """PX4-style cascaded PID (position P, velocity PID, attitude P on SO(3), rate PID)."""

    name = "pid"
    ctrl_type = 3  # CTRL_TYPE value, fixed
    PARAMS = PARAMS

    def configure(self, params: Mapping[str, float]) -> None:
        p = read_params(PARAMS, params)
        self._gains = np.array([p[n] for n in _GAIN_NAMES], dtype=float)
        self._J = np.ascontiguousarray(self.model.inertia_kg_m2, dtype=float)
        self._m = float(self.model.mass_kg)
        self._g = float(self.model.gravity_m_s2)

    def reset(self) -> None:
        self._mem = np.zeros(_MEM_SIZE)

    @property
    def velocity_integrator_m_s2(self) -> np.ndarray:
        """Velocity-loop integrator (NED) [m/s^2], a copy."""
        return self._mem[_M_VEL_I : _M_VEL_I + 3].copy()

    @property
    def rate_integrator_rad_s2(self) -> np.ndarray:
        """Rate-loop integrator (FRD) [rad/s^2], a copy."""
        return self._mem[_M_RATE_I : _M_RATE_I + 3].copy()

    def update(self, state: VehicleState, trajectory: Trajectory) -> ControlOutput:
        """One control period at ``state.t_s``."""
        t = state.t_s
        ref = trajectory.sample(t)
        f, tau, Rd, att_err, v_sp = pid_step(
            t,
            state.position_ned_m,
            state.velocity_ned_m_s,
            state.R,
            state.omega_frd_rad_s,
            ref.position_ned_m,
            ref.velocity_ned_m_s,
            ref.acceleration_ned_m_s2,
            ref.yaw_rad,
            self._gains,
            self._m,
            self._g,
            self._J,
            self.dt_s,
            self._mem,
        )
        return ControlOutput(
            thrust_n=f,
            torque_frd_nm=tau,
            R_desired=Rd,
            att_err_rad=att_err,
            v_desired_ned_m_s=v_sp,
            x_ref_ned_m=ref.position_ned_m,
            t1_s=t,
        )
