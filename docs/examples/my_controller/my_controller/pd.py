"""PD on position, then PD on SO(3) (Lee et al. 2010's attitude error), for difftraj-sitl.
NED, body FRD, R body -> NED, thrust along -z_body; SI units."""

import numpy as np

from autopilot.laws.controllers.base import Controller
from autopilot.laws.types import ControlOutput
from sitl_common.params import ParamSpec


class PdController(Controller):
    name = "my-pd"  # what --controller, sweep files and reports call it
    ctrl_type = 100  # the CTRL_TYPE value that selects it (>= 100 for plugins)
    PARAMS = (  # MAVLink parameters: name, default, min, max, unit, description
        ParamSpec("MYPD_KP", 4.0, 0.0, 50.0, "1/s^2", "Position gain (acceleration per metre of error)."),
        ParamSpec("MYPD_KD", 2.8, 0.0, 20.0, "1/s", "Velocity gain."),
        ParamSpec("MYPD_KR", 64.0, 0.0, 500.0, "1/s^2", "Attitude gain (angular acceleration per rad)."),
        ParamSpec("MYPD_KW", 11.2, 0.0, 100.0, "1/s", "Body-rate gain."),
    )

    def configure(self, params):
        self.kp, self.kd, self.kr, self.kw = (float(params.get(s.name, s.default)) for s in PdController.PARAMS)

    def reset(self):
        pass  # no internal state

    def update(self, state, trajectory):
        m, g, J = self.model.mass_kg, self.model.gravity_m_s2, self.model.inertia_kg_m2
        ref = trajectory.sample(state.t_s)
        e_x, e_v = ref.position_ned_m - state.position_ned_m, ref.velocity_ned_m_s - state.velocity_ned_m_s
        a_cmd = ref.acceleration_ned_m_s2 + self.kp * e_x + self.kd * e_v  # [m/s^2, NED]
        f_vec = m * (g * np.array([0.0, 0.0, 1.0]) - a_cmd)  # thrust f R e3 must equal this [N]
        b3 = f_vec / np.linalg.norm(f_vec)
        b2 = np.cross(b3, ref.b1d_ned)
        b2 /= np.linalg.norm(b2)
        R_d = np.column_stack((np.cross(b2, b3), b2, b3))
        R, w = state.R, state.omega_frd_rad_s
        E = R_d.T @ R - R.T @ R_d
        e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])  # vee of the skew part
        tau = J @ (-self.kr * e_R - self.kw * w) + np.cross(w, J @ w)  # [N m, FRD]
        angle = float(np.arccos(np.clip((np.trace(R.T @ R_d) - 1.0) / 2.0, -1.0, 1.0)))
        thrust = float(f_vec @ R[:, 2])  # projected on the body axis
        return ControlOutput(thrust, tau, R_d, angle, ref.velocity_ned_m_s, ref.position_ned_m, ref.t_s)
