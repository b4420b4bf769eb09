"""Orbit (MAV_CMD_DO_ORBIT, PX4's Orbit): the circle of :mod:`autopilot.vehicle.orbit` flown
until another mode is asked for; a new DO_ORBIT while orbiting changes it from where the vehicle
is. Pure."""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.vehicle import navigation
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Level, Outcome
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch
from autopilot.vehicle.orbit import (
    CHUNK_S,
    DEFAULT_RADIUS_M,
    DEFAULT_SPEED_M_S,
    MAX_ALT_M,
    MAX_FROM_HOME_M,
    MAX_RADIUS_M,
    MIN_ALT_M,
    MIN_RADIUS_M,
    RENEW_BEFORE_S,
    YAW_FRONT_TO_CENTRE,
    OrbitSpec,
    circle_samples,
    orbit_path,
    phase_of,
)
from sitl_common.rotation import yaw_of


class OrbitMode(FlightMode):
    """State ORBIT flying :attr:`spec`; :meth:`plan` checks a DO_ORBIT first."""

    name = "orbit"
    state = FlightState.ORBIT
    word = "orbit"
    retry_accepted = False  # a new DO_ORBIT changes the orbit

    def __init__(self) -> None:
        super().__init__()
        self.spec: OrbitSpec | None = None
        self.active = False  # between activate and deactivate

    def change(self, ctx: ModeContext) -> bool:
        self.fly(ctx, changed=True)
        return True

    def deactivate(self, ctx: ModeContext) -> None:
        self.active = False

    def plan(
        self,
        ctx: ModeContext,
        centre_ned_m,
        radius_m: float | None = None,
        speed_m_s: float | None = None,
        yaw_behaviour: float | None = None,
    ) -> Decision:
        """The orbit asked for (``centre_ned_m`` [m, NED] with NaN = unset; None = unset: the
        current orbit's while orbiting, else the defaults); refused: nothing changes."""
        spec = self._spec(ctx, self.spec if self.active else None, centre_ned_m, radius_m, speed_m_s, yaw_behaviour)
        if isinstance(spec, str):
            return Decision(Outcome.DENIED, f"orbit denied: {spec}")
        self.spec = spec
        return ACCEPTED

    def _spec(self, ctx: ModeContext, old, centre_ned_m, radius_m, speed_m_s, yaw_behaviour) -> OrbitSpec | str:
        v = ctx.vehicle
        if radius_m is None:
            radius_m = old.radius_m if old is not None else DEFAULT_RADIUS_M
        if not (math.isfinite(radius_m) and MIN_RADIUS_M <= abs(radius_m) <= MAX_RADIUS_M):
            return f"radius {radius_m:g} m: |r| must be in [{MIN_RADIUS_M:g}, {MAX_RADIUS_M:g}] m"
        if speed_m_s is None:
            speed_m_s = old.speed_m_s if old is not None else DEFAULT_SPEED_M_S
        v_max = ctx.param(navigation._SPECS["MPC_XY_VEL_MAX"])
        if not (math.isfinite(speed_m_s) and 0.0 < abs(speed_m_s) <= v_max):
            return f"velocity {speed_m_s:g} m/s: |v| must be in (0, {v_max:g}] (MPC_XY_VEL_MAX)"
        if speed_m_s < 0:
            radius_m, speed_m_s = -radius_m, -speed_m_s
        v_cap = math.sqrt(ctx.param(navigation._SPECS["MPC_ACC_HOR"]) * abs(radius_m))
        if speed_m_s > v_cap:
            ctx.emit(Level.NOTICE, f"orbit: {speed_m_s:g} m/s lowered to {v_cap:.2f} m/s (MPC_ACC_HOR on r)")
            speed_m_s = v_cap
        if yaw_behaviour is None:
            yaw_behaviour = old.yaw_behaviour if old is not None else YAW_FRONT_TO_CENTRE
        if yaw_behaviour not in (0, 1, 2, 3, 4):
            return f"yaw behaviour {yaw_behaviour:g} unknown (ORBIT_YAW_BEHAVIOUR 0-4)"
        centre = np.array(centre_ned_m, dtype=float)
        if centre.shape != (3,) or np.any(np.isinf(centre)):
            return "the centre is not a point"
        base = old.centre_ned_m if old is not None else np.asarray(v.position_ned_m, dtype=float)
        keep = np.isnan(centre)
        centre[keep] = base[keep]
        home = ctx.home_ned_m
        if math.hypot(*(centre[:2] - home[:2])) > MAX_FROM_HOME_M:
            return f"centre more than {MAX_FROM_HOME_M:g} m from home"
        if not MIN_ALT_M <= home[2] - centre[2] <= MAX_ALT_M:
            return f"altitude {home[2] - centre[2]:.1f} m above home, not in [{MIN_ALT_M:g}, {MAX_ALT_M:g}] m"
        hold = old.yaw_hold_rad if old is not None else yaw_of(v.q_wxyz)
        return OrbitSpec(centre, float(radius_m), float(speed_m_s), int(yaw_behaviour), hold)

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        self.active = True
        self.fly(ctx, changed=False)
        return None

    def fly(self, ctx: ModeContext, changed: bool) -> None:
        """Fly :attr:`spec` from where the vehicle is (at activation, or ``changed`` while active)."""
        spec = self.spec
        self.trajectory = orbit_path(spec, ctx.t_s, ctx.vehicle, ctx.navigator.limits())
        c = spec.centre_ned_m
        ctx.emit(
            Level.INFO,
            f"orbit{' changed' if changed else ''}: r {spec.radius_m:+.1f} m, {spec.speed_m_s:.1f} m/s"
            f" around N {c[0]:.1f} E {c[1]:.1f} D {c[2]:.1f}",
        )

    def update(self, ctx: ModeContext) -> Switch | None:
        """Extend the circle before it ends (same phase and speed)."""
        traj, now_s = self.trajectory, ctx.t_s
        if traj is None or now_s < traj.t_end_s - RENEW_BEFORE_S:
            return None
        ref = traj.sample(now_s)
        theta = phase_of(self.spec, ref.position_ned_m)
        speed = float(np.linalg.norm(ref.velocity_ned_m_s[:2]))
        self.trajectory = Trajectory.from_arrays(*circle_samples(self.spec, now_s, theta, speed, CHUNK_S))
        return None
