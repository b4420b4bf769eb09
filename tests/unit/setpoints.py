"""What the MAVLink side does with one SET_POSITION_TARGET_LOCAL_NED before the vehicle sees it
(autopilot.mavlink.commands): decode it against the vehicle's pose, then hand the commander the
LOCAL NED setpoint; a setpoint that does not decode is DENIED with the reason."""

from __future__ import annotations

from autopilot.mavlink.position_target import SetpointFields, decode_setpoint
from autopilot.vehicle.decisions import Decision, Outcome
from autopilot.vehicle.offboard import SetpointError
from sitl_common.rotation import yaw_of


def send_setpoint(commander, fields: SetpointFields, now_s: float, wall_s: float, state, sender=None) -> Decision:
    try:
        sp = decode_setpoint(fields, None if state is None else state.position_ned_m,
                             None if state is None else yaw_of(state.q_wxyz))  # fmt: skip
    except SetpointError as exc:
        return Decision(Outcome.DENIED, str(exc))
    return commander.on_setpoint(sp, now_s, wall_s, state, sender=sender)
