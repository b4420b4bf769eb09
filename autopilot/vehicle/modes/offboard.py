"""Offboard (PX4's OFFBOARD): the flight stack follows the offboard input
(:class:`autopilot.vehicle.offboard.OffboardInput`): the live setpoint path, an upload of
trajectory samples, or an attitude / rate target (:mod:`autopilot.vehicle.attitude_offboard`).
An upload that ends holds at its last sample. The stream-loss failsafes are the commander's link
checks. Pure."""

from __future__ import annotations

from autopilot.laws.trajectory import Trajectory
from autopilot.vehicle.attitude_offboard import AttitudeSetpoint
from autopilot.vehicle.decisions import FlightState
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch, hold_path
from autopilot.vehicle.offboard import OffboardInput


class OffboardMode(FlightMode):
    """State OFFBOARD over ``offboard`` (module docstring)."""

    name = "offboard"
    state = FlightState.OFFBOARD
    needs_vehicle = False  # an upload's end is judged on the clock alone

    def __init__(self, offboard: OffboardInput) -> None:
        super().__init__()
        self.offboard = offboard

    def path(self, ctx: ModeContext) -> Trajectory:
        """The input's path; for an attitude target (no path) a hold here, which the core does
        not fly while :attr:`attitude_setpoint` is set but keeps every path-based check (land
        detector, failsafes) defined."""
        traj = self.offboard.trajectory()
        return traj if traj is not None else hold_path(ctx)

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        if self.offboard.source == "upload":
            self.offboard.commit_upload()  # started: complete, whatever its uploader does next
        self.trajectory = self.path(ctx)
        return None

    def on_input(self, ctx: ModeContext, kind: str | None, was: str | None) -> None:
        """The input took a setpoint of ``kind`` ('live', 'upload', 'attitude'; None: a whole
        upload) while its source was ``was``: follow what it says now."""
        ob = self.offboard
        if kind == "attitude":
            if was != "attitude" and ctx.vehicle is not None:
                self.trajectory = self.path(ctx)
        elif kind is None or kind == "live" or self.trajectory is not ob.upload:
            self.trajectory = ob.trajectory()

    def update(self, ctx: ModeContext) -> Switch | None:
        ob = self.offboard
        if ob.source != "upload" or ob.upload_ready(ctx.t_s):
            return None
        last = ob.upload.sample(ob.upload.t_end_s) if ob.upload is not None else None
        ob.clear_upload()
        text = "offboard upload finished: holding"
        if last is None:
            return Switch(FlightState.HOLD, text)
        return Switch(FlightState.HOLD, text, position_ned_m=last.position_ned_m, yaw_rad=last.yaw_rad)

    @property
    def attitude_setpoint(self) -> AttitudeSetpoint | None:
        """The attitude/rate target to fly (the input's source is 'attitude'), else None."""
        ob = self.offboard
        return ob.attitude if ob.source == "attitude" else None
