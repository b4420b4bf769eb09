"""The inner loop of each controller alone: an attitude or body-rate target plus a collective
thrust -> a wrench. It flies SET_ATTITUDE_TARGET offboard (PX4's attitude and rate offboard), where
an external controller closes the outer loops itself. Pure: no sockets, no clocks.

Each controller's own attitude/rate part, with its own gains (the ones its ``configure`` read):

* ``paper`` and ``paper-adaptive`` (eq. (12)-(17)): attitude target R_d:
  ``tau = J k_w (k_R log(R^T R_d)^vee - w) + w x J w``; rate target w_d: eq. (16) with w_d given,
  ``tau = J k_w (w_d - w) + w x J w``.
* ``lee`` (Lee 2010, eq. (16) with Omega_c = Omega_c' = 0 for an attitude target):
  ``M = -k_R e_R - k_Omega Omega + Omega x J Omega``; rate target: ``M = -k_Omega (Omega - w_d) +
  Omega x J Omega`` (Lee's moment law with R_c = R and Omega_c = w_d held constant).
* ``pid`` (PX4's mc_att_control + mc_rate_control, as ``pid_step``'s inner cascade): attitude P on
  the SO(3) error -> rate setpoint (clamped to PID_RATE_MAX) -> rate PI (integrator clamped to
  PID_RATE_I_MAX) -> ``tau = J alpha + w x J w``. The rate D term on measurement is left out here
  (its filter lives in the full cascade's memory); the integrator is this loop's own and starts
  at zero when the inner loop starts.

The thrust [N] is passed through (the caller maps MAVLink's normalised thrust to newtons).
Adaptive estimates of ``paper-adaptive`` are not fed during inner-loop flight: its estimator
models the position loop's commands, which are not flown here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from autopilot.laws.attitude_control import attitude_control
from autopilot.laws.controllers import pid
from autopilot.laws.so3 import log_so3, rotation_angle
from autopilot.laws.types import ControlOutput, VehicleState

_NAN3 = np.full(3, math.nan)


class InnerTarget(NamedTuple):
    """What the inner loop flies: exactly one of ``R_desired`` (body FRD -> NED, (3, 3)) and
    ``omega_frd_rad_s`` (body rates [rad/s], (3,)), and the collective thrust ``thrust_n`` [N]."""

    R_desired: np.ndarray | None
    omega_frd_rad_s: np.ndarray | None
    thrust_n: float


def _gyro(J: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.cross(w, J @ w)


class InnerLoop:
    """The attitude/rate part of ``controller`` (one of the registry's), see the module docstring.
    The gains are read from the controller at each update, so a parameter change applies at once."""

    def __init__(self, controller):
        self.controller = controller
        self.reset()

    def reset(self) -> None:
        self._rate_i = np.zeros(3)  # pid's rate integrator [rad/s^2]
        self._t_prev: float | None = None

    def update(self, state: VehicleState, target: InnerTarget) -> ControlOutput:
        c = self.controller
        R, w = state.R, state.omega_frd_rad_s
        J = np.asarray(c.model.inertia_kg_m2, dtype=float)
        name = c.name
        if name in ("paper", "paper-adaptive"):
            tau, R_d, angle = self._paper(R, w, J, target)
        elif name == "lee":
            tau, R_d, angle = self._lee(R, w, J, target)
        elif name == "pid":
            tau, R_d, angle = self._pid(state.t_s, R, w, J, target)
        else:
            raise ValueError(f"no inner loop for controller {name!r}")
        return ControlOutput(float(target.thrust_n), tau, R_d, angle, _NAN3, state.position_ned_m, float(state.t_s))

    def _paper(self, R, w, J, target):
        c = self.controller
        if target.R_desired is not None:
            tau, _, angle = attitude_control(R, w, target.R_desired, J, c.k_R, c.k_w)  # eq. (12)-(17)
            return tau, target.R_desired, float(angle)
        tau = J @ (c.k_w * (target.omega_frd_rad_s - w)) + _gyro(J, w)  # eq. (16), w_d given
        return tau, R, 0.0

    def _lee(self, R, w, J, target):
        k_R, k_omega = float(self.controller._gains[2]), float(self.controller._gains[3])
        if target.R_desired is not None:
            Rc = target.R_desired
            E = Rc.T @ R
            e_R = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])  # Lee (10)
            M = -k_R * e_R - k_omega * w + _gyro(J, w)  # Lee (16), Omega_c = 0
            return M, Rc, float(rotation_angle(R.T @ Rc))
        M = -k_omega * (w - target.omega_frd_rad_s) + _gyro(J, w)
        return M, R, 0.0

    def _pid(self, t_s, R, w, J, target):
        # the gains array of the full cascade, in its layout (pid._G_*)
        g = self.controller._gains
        h = 0.0 if self._t_prev is None else max(0.0, min(t_s - self._t_prev, 5.0 * self.controller.dt_s))
        self._t_prev = t_s
        if target.R_desired is not None:
            e_R = log_so3(R.T @ target.R_desired)
            w_sp = np.array([g[pid._G_ATT_P] * e_R[0], g[pid._G_ATT_P] * e_R[1], g[pid._G_ATT_YAW_P] * e_R[2]])
            R_d, angle = target.R_desired, float(np.linalg.norm(e_R))
        else:
            w_sp = np.array(target.omega_frd_rad_s, dtype=float)
            R_d, angle = R, 0.0
        w_sp = np.clip(w_sp, -g[pid._G_RATE_MAX], g[pid._G_RATE_MAX]) if target.R_desired is not None else w_sp
        kp = np.array([g[pid._G_R_P], g[pid._G_R_P], g[pid._G_Y_P]])
        ki = np.array([g[pid._G_R_I], g[pid._G_R_I], g[pid._G_Y_I]])
        e_w = w_sp - w
        alpha = kp * e_w + self._rate_i
        self._rate_i = np.clip(self._rate_i + ki * e_w * h, -g[pid._G_RI_MAX], g[pid._G_RI_MAX])
        return J @ alpha + _gyro(J, w), R_d, angle
