"""The vehicle logic's words as MAVLink and PX4 say them: modes, results, severities, states."""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.vehicle.decisions import Decision, FlightState, Health, LandedState, Level, Mode, Outcome
from sitl_common import px4

MAV_RESULT = {
    Outcome.ACCEPTED: mavlink2.MAV_RESULT_ACCEPTED,
    Outcome.TEMPORARILY_REJECTED: mavlink2.MAV_RESULT_TEMPORARILY_REJECTED,
    Outcome.DENIED: mavlink2.MAV_RESULT_DENIED,
    Outcome.UNSUPPORTED: mavlink2.MAV_RESULT_UNSUPPORTED,
    Outcome.FAILED: mavlink2.MAV_RESULT_FAILED,
}
MAV_SEVERITY = {
    Level.CRITICAL: mavlink2.MAV_SEVERITY_CRITICAL,
    Level.ERROR: mavlink2.MAV_SEVERITY_ERROR,
    Level.WARNING: mavlink2.MAV_SEVERITY_WARNING,
    Level.NOTICE: mavlink2.MAV_SEVERITY_NOTICE,
    Level.INFO: mavlink2.MAV_SEVERITY_INFO,
}
MAV_STATE = {
    Health.STANDBY: mavlink2.MAV_STATE_STANDBY,
    Health.ACTIVE: mavlink2.MAV_STATE_ACTIVE,
    Health.CRITICAL: mavlink2.MAV_STATE_CRITICAL,
    Health.DEGRADED: mavlink2.MAV_STATE_CRITICAL,  # PX4's state in a failsafe; SYS_STATUS says which sensors
}
MAV_LANDED_STATE = {
    LandedState.ON_GROUND: mavlink2.MAV_LANDED_STATE_ON_GROUND,
    LandedState.IN_AIR: mavlink2.MAV_LANDED_STATE_IN_AIR,
    LandedState.TAKEOFF: mavlink2.MAV_LANDED_STATE_TAKEOFF,
    LandedState.LANDING: mavlink2.MAV_LANDED_STATE_LANDING,
}
_BASE_MODE = (
    mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    | mavlink2.MAV_MODE_FLAG_AUTO_ENABLED
    | mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
    | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED
)
_MANUAL_MAINS = (
    px4.PX4_MAIN_MANUAL,
    px4.PX4_MAIN_ALTCTL,
    px4.PX4_MAIN_POSCTL,
    px4.PX4_MAIN_ACRO,
    px4.PX4_MAIN_STABILIZED,
)
_REQUESTS = {
    (px4.PX4_MAIN_OFFBOARD, None): Mode.OFFBOARD,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LOITER): Mode.HOLD,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LAND): Mode.LAND,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_TAKEOFF): Mode.TAKEOFF,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_RTL): Mode.RTL,
    (px4.PX4_MAIN_POSCTL, None): Mode.POSCTL,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_MISSION): Mode.MISSION,
}


def px4_mode(state: FlightState, offboard_shown: bool) -> int:
    """The PX4 custom_mode a flight state reports (OFFBOARD shown: the offboard mode)."""
    s = state
    if offboard_shown:
        return px4.OFFBOARD_MODE
    if s is FlightState.TAKEOFF:
        return px4.TAKEOFF_MODE
    if s is FlightState.LAND:
        return px4.LAND_MODE
    if s is FlightState.RTL:
        return px4.RTL_MODE
    if s is FlightState.POSCTL:
        return px4.POSCTL_MODE
    if s is FlightState.MISSION:
        return px4.MISSION_MODE
    if s is FlightState.ORBIT:
        return px4.ORBIT_MODE
    return px4.HOLD_MODE


def custom_mode(commander: Any) -> int:
    """:func:`px4_mode` of a commander (anything with ``state`` and ``offboard_shown``)."""
    return px4_mode(commander.state, commander.offboard_shown)


def base_mode(armed: bool) -> int:
    """HEARTBEAT.base_mode (also HIL_ACTUATOR_CONTROLS.mode): custom modes, + armed."""
    return _BASE_MODE | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if armed else _BASE_MODE


def requested_mode(main: int, sub: int = 0) -> Mode | Decision:
    """The :class:`Mode` a PX4 (main, sub) mode asks for, or the DENIED decision saying why not."""
    main, sub = int(main), int(sub)
    mode = _REQUESTS.get((main, None), _REQUESTS.get((main, sub)))
    if mode is not None:
        return mode
    if main in _MANUAL_MAINS:
        return Decision(
            Outcome.DENIED, f"mode {main}.{sub} denied: of the manual modes only Position (3) is here (MANUAL_CONTROL)"
        )
    return Decision(
        Outcome.DENIED,
        f"mode {main}.{sub} unsupported: use OFFBOARD (6), Position (3), Hold (4.3), Takeoff (4.2), Land (4.6), "
        "Return (4.5) or Mission (4.4)",
    )


def available_modes() -> tuple[tuple[int, int], ...]:
    """The PX4 (main, sub) modes a ground station may ask for, from the request table above (the
    one list: the standard modes protocol lists these, ``autopilot.mavlink.standard_modes``)."""
    return tuple((main, 0 if sub is None else sub) for main, sub in _REQUESTS)
