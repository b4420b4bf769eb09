"""The paper's controller (Section 3): differential trajectory + position + attitude control.

Per control period ``dt``:

1. eq. (9), sign corrected (:class:`autopilot.laws.differential_trajectory.DifferentialTrajectory`):
   nearest point ``x_d(t1)`` and ``v1 = k_p (x_d(t1) - x) + x_d'(t1)`` (no feed-forward at the
   end of the path). The paper's gain is ``k_p = 1/dt`` (``PAP_KP_LIT = 1``); the default is the
   finite gain ``PAP_KP``, because ``1/dt`` makes the position loop a stiff, barely damped spring
   (measurements at :data:`DEFAULT_KP_1_S`); ``PAP_VCOR_MAX`` optionally saturates the
   correction ``k_p (x_d(t1) - x)``. The first search of a flight (or of a new trajectory)
   starts at the current time ``state.t_s``, so t1 begins on the loop being flown now.
2. eq. (19)-(20) (:mod:`autopilot.laws.position_control`): ``a_d = k_v (v1 - v)``,
   ``f_d = ||m (g e3 - a_d)||``, ``b3d`` its direction.
3. eq. (10)-(11): ``R_d`` from ``b3d`` and the yaw ``psi_d`` of the trajectory at ``t1``.
4. eq. (12)-(17) (:mod:`autopilot.laws.attitude_control`): ``tau = J k_w (k_R e_R - w) + w x J w``.

Thrust: ``f = f_d`` (paper), or with ``CTRL_THR_PROJ = 1`` ``f = max(0, m (g e3 - a_d) . R e3)``.
The mass and inertia are the :class:`VehicleModel`'s (``CTRL_MASS``), not the simulator's.

Steps 2-4 are one numba kernel, :func:`paper_law`, so an update costs one nearest-point search
plus one compiled call.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from autopilot.laws.attitude_control import attitude_control
from autopilot.laws.controllers.base import Controller
from autopilot.laws.differential_trajectory import DifferentialTrajectory
from autopilot.laws.position_control import position_control
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ControlOutput, VehicleState
from sitl_common.jit import njit
from sitl_common.params import ParamSpec, read_params

# The finite eq. (9) gain [1/s] used unless PAP_KP_LIT = 1, chosen from closed-loop runs that
# balance path error against overshoot (the table: docs/tuning.md).
DEFAULT_KP_1_S = 2.0

# Defaults of k_R, k_w, k_v: the paper's gains, eq. (28).
PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "PAP_KR",
        11.0,
        0.0,
        200.0,
        "1/s",
        "Attitude gain k_R of eq. (16)-(17): desired body rate per radian of attitude error.",
    ),
    ParamSpec(
        "PAP_KW",
        4.8,
        0.0,
        200.0,
        "1/s",
        "Rate gain k_w of eq. (16)-(17): desired angular acceleration per rad/s of rate error.",
    ),
    ParamSpec(
        "PAP_KV",
        1.5,
        0.0,
        100.0,
        "1/s",
        "Velocity gain k_v of eq. (20): desired acceleration per m/s of velocity error.",
    ),
    ParamSpec(
        "PAP_KP",
        DEFAULT_KP_1_S,
        0.01,
        1000.0,
        "1/s",
        "Finite gain of the eq. (9) position correction (used when PAP_KP_LIT is 0).",
    ),
    ParamSpec(
        "PAP_KP_LIT",
        0,
        0,
        1,
        "",
        "Eq. (9) gain: 0 = finite gain PAP_KP, 1 = paper-literal 1/dt (control period).",
        type="int",
        values={0: "finite PAP_KP", 1: "paper-literal 1/dt"},
    ),
    ParamSpec(
        "PAP_VCOR_MAX", 0.0, 0.0, 100.0, "m/s", "Saturation of the eq. (9) position-correction velocity; 0 = no limit."
    ),
    ParamSpec(
        "PAP_SRCH_WIN",
        0.5,
        0.001,
        100.0,
        "s",
        "Eq. (9) nearest-point search: half-width of the window around the previous t1; "
        "keep it shorter than one loop of a repeating path.",
    ),
    ParamSpec(
        "PAP_SRCH_FAR",
        1.0,
        0.001,
        1000.0,
        "m",
        "Eq. (9) nearest-point search: a local answer farther than this triggers a bounded "
        "global search of the whole path.",
    ),
)


# CTRL_THR_PROJ is declared by autopilot.laws.flight_stack (the stack owns CTRL_*); the controllers
# read it with this spec's default when the mapping lacks it.
_THR_PROJ_DEFAULT = 0


@njit
def paper_law(
    v1_ned_m_s,
    velocity_ned_m_s,
    R,
    omega_frd_rad_s,
    yaw_rad,
    mass_kg,
    gravity_m_s2,
    inertia_kg_m2,
    k_v,
    k_R,
    k_w,
    accel_bias_ned_m_s2,
    project_thrust,
):
    """Eq. (19)-(20), (10)-(11), (12)-(17) given ``v1`` of eq. (9).

    Returns:
        (thrust_n, torque_frd_nm (3,), R_d (3, 3), attitude error angle [rad], a_d (3,)).
    """
    f, R_d, a_d = position_control(
        v1_ned_m_s, velocity_ned_m_s, R, yaw_rad, mass_kg, gravity_m_s2, k_v, accel_bias_ned_m_s2, project_thrust
    )
    tau, e_R, angle = attitude_control(R, omega_frd_rad_s, R_d, inertia_kg_m2, k_R, k_w)
    return f, tau, R_d, angle, a_d


def _as_f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


class PaperController(Controller):
    """The paper's law (Section 3, eq. (9)-(20)); see the module docstring.

    Parameters read: PAP_KR, PAP_KW, PAP_KV, PAP_KP, PAP_KP_LIT, PAP_VCOR_MAX, PAP_SRCH_WIN,
    PAP_SRCH_FAR, CTRL_THR_PROJ. Absent names take their declared defaults.
    """

    name = "paper"
    ctrl_type = 0  # CTRL_TYPE value, fixed
    PARAMS = PARAMS

    def configure(self, params: Mapping[str, float]) -> None:
        if not (self.dt_s > 0.0 and math.isfinite(self.dt_s)):
            raise ValueError(f"control period dt_s must be positive and finite, got {self.dt_s!r}")
        p = read_params(PARAMS, params)
        thr_proj = params.get("CTRL_THR_PROJ", _THR_PROJ_DEFAULT)
        if thr_proj not in (0, 1, 0.0, 1.0):
            raise ValueError(f"CTRL_THR_PROJ must be 0 or 1, got {thr_proj!r}")
        self.k_R = float(p["PAP_KR"])
        self.k_w = float(p["PAP_KW"])
        self.k_v = float(p["PAP_KV"])
        self.kp_literal = bool(p["PAP_KP_LIT"])
        self.k_p = 1.0 / self.dt_s if self.kp_literal else float(p["PAP_KP"])
        vcor = float(p["PAP_VCOR_MAX"])
        self.correction_limit_m_s = math.inf if vcor == 0.0 else vcor
        self.project_thrust = bool(thr_proj)
        self._search_window_s = float(p["PAP_SRCH_WIN"])
        self._far_m = float(p["PAP_SRCH_FAR"])
        self._mass_kg = float(self.model.mass_kg)
        self._g = float(self.model.gravity_m_s2)
        J = _as_f64(self.model.inertia_kg_m2)
        if J.shape != (3, 3) or not np.all(np.isfinite(J)):
            raise ValueError(f"model.inertia_kg_m2 must be a finite (3, 3) matrix, got {J!r}")
        if not (self._mass_kg > 0.0 and math.isfinite(self._mass_kg)):
            raise ValueError(f"model.mass_kg must be positive and finite, got {self.model.mass_kg!r}")
        self._J = J
        self._zero3 = np.zeros(3)
        fresh = DifferentialTrajectory(  # validates the eq. (9) settings
            self.k_p, self.correction_limit_m_s, search_window_s=self._search_window_s, far_m=self._far_m
        )
        old = getattr(self, "_difftraj", None)
        if old is None:
            self._difftraj = fresh
        else:
            # configure() keeps internal state: the warm-started search point survives.
            old.gain_1_s = fresh.gain_1_s
            old.correction_limit_m_s = fresh.correction_limit_m_s
            old.search_window_s = fresh.search_window_s
            old.far_m = fresh.far_m

    def reset(self) -> None:
        self._difftraj.reset()

    def _reference(self, state: VehicleState, trajectory: Trajectory):
        """The state arrays (validated where they entered, ``VehicleState``) and eq. (9) for them."""
        x = state.position_ned_m
        # no previous t1 (new flight, new trajectory): start the search at the current time
        ref = self._difftraj.update(x, trajectory, t_hint_s=float(state.t_s))
        return x, state.velocity_ned_m_s, state.R, state.omega_frd_rad_s, ref

    def update(self, state: VehicleState, trajectory: Trajectory) -> ControlOutput:
        x, v, R, w, ref = self._reference(state, trajectory)
        f, tau, R_d, angle, _ = paper_law(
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
            self._zero3,
            self.project_thrust,
        )
        return ControlOutput(f, tau, R_d, angle, ref.v1_ned_m_s, ref.x_ref_ned_m, ref.t1_s)
