"""Offboard (PX4's OFFBOARD): the flight stack follows the offboard input
(:class:`autopilot.vehicle.offboard.OffboardInput`): the live setpoint path, an upload of
trajectory samples, or an attitude / rate target (:mod:`autopilot.vehicle.attitude_offboard`).
An upload that ends holds at its last sample. The stream-loss failsafes are the commander's link
checks. Pure."""

from __future__ import annotations

from autopilot.laws.trajectory import Trajectory
from autopilot.vehicle.attitude_offboard import AttitudeError, AttitudeFields, AttitudeSetpoint, decode_attitude_target
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Level, Outcome
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch, hold_path
from autopilot.vehicle.offboard import OffboardInput, Setpoint, SetpointError
from sitl_common.params import ParamSpec
from sitl_common.rotation import yaw_of

COM_OF_LOSS_T = ParamSpec(
    "COM_OF_LOSS_T",
    1.0,
    0.1,
    60.0,
    "s",
    "Offboard: live setpoint stream silent this long (wall clock) triggers COM_OBL_ACT.",
)
COM_OF_UPL_H = ParamSpec(
    "COM_OF_UPL_H",
    300.0,
    0.0,
    3600.0,
    "s",
    "Offboard: setpoints stamped at least 1 ms and at most this far in the future are "
    "uploaded trajectory samples; 0 = every setpoint is live.",
)


class OffboardMode(FlightMode):
    """State OFFBOARD over ``offboard`` (module docstring)."""

    name = "offboard"
    state = FlightState.OFFBOARD
    PARAMS = (COM_OF_LOSS_T, COM_OF_UPL_H)
    needs_vehicle = False  # an upload's end is judged on the clock alone

    def __init__(self, offboard: OffboardInput) -> None:
        super().__init__()
        self.offboard = offboard

    def source_ok(self, ctx: ModeContext) -> bool:
        """The input has something to fly: an upload not yet over, or a live or attitude stream
        fresh within COM_OF_LOSS_T."""
        ob = self.offboard
        if ob.source == "upload":
            return ob.upload_ready(ctx.t_s)
        return ob.source in ("live", "attitude") and ob.stream_ok(ctx.wall_s, ctx.param(COM_OF_LOSS_T))

    def take_setpoint(self, ctx: ModeContext, fields: Setpoint, period_s: float, sender, active: bool) -> Decision:
        """One SET_POSITION_TARGET_LOCAL_NED from ``sender`` ((sysid, compid); keys the
        offset-clock streamer test of :mod:`autopilot.vehicle.offboard`), at any time (``active``:
        this mode flies); DENIED with the reason when rejected (the input's texts are told)."""
        v, ob = ctx.vehicle, self.offboard
        try:
            kind = ob.submit(
                fields,
                ctx.t_s,
                ctx.wall_s,
                period_s,
                ctx.param(COM_OF_LOSS_T),
                ctx.param(COM_OF_UPL_H),
                None if v is None else v.position_ned_m,
                None if v is None else v.velocity_ned_m_s,
                None if v is None else yaw_of(v.q_wxyz),
                sender=sender,
            )
        except SetpointError as exc:
            return Decision(Outcome.DENIED, str(exc))
        finally:
            for text in ob.events:
                ctx.emit(Level.NOTICE, text)
            ob.events.clear()
        if active:
            self.on_input(ctx, kind, None)
        return ACCEPTED

    def take_attitude(self, ctx: ModeContext, fields: AttitudeFields, active: bool) -> Decision:
        """One SET_ATTITUDE_TARGET (:mod:`autopilot.vehicle.attitude_offboard`): the newest
        source; DENIED with the reason when refused (nothing changes)."""
        try:
            sp = decode_attitude_target(fields)
        except AttitudeError as exc:
            self.offboard.rejected += 1
            return Decision(Outcome.DENIED, str(exc))
        was = self.offboard.source
        self.offboard.note_attitude(sp, ctx.wall_s)
        if active:
            self.on_input(ctx, "attitude", was)
        return ACCEPTED

    def take_upload(self, ctx: ModeContext, samples, active: bool) -> Decision:
        """A whole upload at once (:meth:`OffboardInput.upload_batch`; ``samples`` = (time_boot_ms,
        position, velocity, acceleration, yaw)); DENIED with the reason when rejected."""
        try:
            self.offboard.upload_batch(*samples, ctx.t_s, ctx.param(COM_OF_UPL_H))
        except SetpointError as exc:
            return Decision(Outcome.DENIED, str(exc))
        if active:
            self.on_input(ctx, None, None)
        return ACCEPTED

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
