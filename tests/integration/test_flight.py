"""Arm, take off, hold, land, auto-disarm over MAVLink, with the real processes.

Criteria: NAV_TAKEOFF to 2 m reaches 2 m above home (NED z = -2) within the takeoff acceptance
radius NAV_ACC_RAD (0.3 m) and then settles within 0.1 m (no disturbance acts on the vehicle:
no wind, no drag, the controller's mass is the true mass, so the position loop's steady-state
error is zero); HOLD keeps the position within 0.1 m for 5 s of simulated time; LAND brings it
down to the ground plane (z = 0) and the autopilot disarms by itself, reporting ON_GROUND.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, HOLD_MODE, LAND_MODE, SIM_COMP, TAKEOFF_MODE

ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED


def landed_state(gcs, timeout=10.0, want=None):
    return gcs.wait_for(
        "EXTENDED_SYS_STATE", None if want is None else (lambda m: m.landed_state == want), timeout, AUTOPILOT_COMP
    ).landed_state


def take_off(gcs, altitude_m: float = 2.0, settle_s: float = 6.0):
    """Arm + NAV_TAKEOFF, until the autopilot reports HOLD (takeoff complete), then ``settle_s`` of
    simulated time for the position loop's overshoot to die out; returns a fresh position."""
    assert gcs.arm().result == ACCEPTED
    gcs.wait_armed(True)
    ack = gcs.takeoff(altitude_m)
    assert ack.result == ACCEPTED, gcs.texts
    gcs.wait_mode(HOLD_MODE, armed=True, timeout=30.0)
    return gcs.wait_sim_time(gcs.sim_time_s() + settle_s)


def test_takeoff_hold_land_disarm(rig):
    gcs = rig.gcs
    assert landed_state(gcs) == mavlink2.MAV_LANDED_STATE_ON_GROUND
    home = gcs.position()
    assert gcs.arm().result == ACCEPTED
    gcs.wait_armed(True)
    assert gcs.takeoff(2.0).result == ACCEPTED
    gcs.wait_mode(TAKEOFF_MODE, armed=True)
    assert landed_state(gcs, want=mavlink2.MAV_LANDED_STATE_TAKEOFF) == mavlink2.MAV_LANDED_STATE_TAKEOFF
    gcs.wait_mode(HOLD_MODE, armed=True, timeout=30.0)
    at_hold = gcs.position()
    assert abs(at_hold.z - (home.z - 2.0)) < 0.3 + 0.05  # NAV_ACC_RAD, plus one telemetry period of climb
    assert landed_state(gcs, want=mavlink2.MAV_LANDED_STATE_IN_AIR) == mavlink2.MAV_LANDED_STATE_IN_AIR

    gcs.wait_sim_time(at_hold.time_boot_ms * 1e-3 + 5.0)  # settle
    hold = gcs.collect_positions(5.0)
    x0, y0 = home.x, home.y
    for m in hold:
        assert math.hypot(m.x - x0, m.y - y0) < 0.1, m
        assert abs(m.z - (home.z - 2.0)) < 0.1, m
        assert math.sqrt(m.vx**2 + m.vy**2 + m.vz**2) < 0.2, m
    assert gcs.heartbeat().custom_mode == HOLD_MODE

    assert gcs.land().result == ACCEPTED
    gcs.wait_mode(LAND_MODE, armed=True)
    assert landed_state(gcs, want=mavlink2.MAV_LANDED_STATE_LANDING) == mavlink2.MAV_LANDED_STATE_LANDING
    gcs.wait_armed(False, timeout=60.0)
    assert landed_state(gcs, want=mavlink2.MAV_LANDED_STATE_ON_GROUND) == mavlink2.MAV_LANDED_STATE_ON_GROUND
    down = gcs.position()
    assert abs(down.z - home.z) < 0.05 and math.hypot(down.x - x0, down.y - y0) < 0.2, down
    assert any("landed" in t for _, _, t in gcs.texts), gcs.texts
    rig.assert_alive()


def test_disarm_in_flight_is_denied_unless_forced(rig):
    gcs = rig.gcs
    take_off(gcs, 1.5)
    ack = gcs.disarm()
    assert ack.result == mavlink2.MAV_RESULT_DENIED
    assert gcs.wait_heartbeat().base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    assert gcs.disarm(force=True).result == ACCEPTED
    gcs.wait_armed(False)
    # Motors off in the air: it falls to the ground (z = 0) and stays there.
    gcs.wait_for("LOCAL_POSITION_NED", lambda m: m.z > -0.05, 20.0, AUTOPILOT_COMP)


def test_unknown_command_is_unsupported_and_takeoff_needs_arming(rig):
    gcs = rig.gcs
    assert gcs.command_long(31999).result == mavlink2.MAV_RESULT_UNSUPPORTED
    assert gcs.takeoff(2.0).result == mavlink2.MAV_RESULT_DENIED
    ack = gcs.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    assert ack.result == ACCEPTED
    ver = gcs.wait_for("AUTOPILOT_VERSION", None, 5.0, AUTOPILOT_COMP)
    assert ver.capabilities & mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    # a PX4 interface version QGroundControl accepts (>= 1.4.1), this project's name beside it
    assert ver.flight_sw_version >> 16 >= (1 << 8) | 4
    assert bytes(ver.flight_custom_version).startswith(b"dtsitl")
    # a broadcast command nobody in the system knows is answered too, not left to time out
    gcs.mav.command_long_send(1, 0, 31998, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = gcs.wait_for("COMMAND_ACK", lambda m: m.command == 31998, 5.0, AUTOPILOT_COMP)
    assert ack.result == mavlink2.MAV_RESULT_UNSUPPORTED


def test_heartbeat_keeps_coming_while_the_simulator_is_paused(rig):
    """Telemetry runs on simulated time; the heartbeat must not stop with it, or ground stations
    drop the vehicle (MAVSDK after ~3 s)."""
    gcs = rig.gcs
    gcs.wait_heartbeat()
    ack = gcs.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 0.0, target_component=SIM_COMP)
    assert ack.result == ACCEPTED
    gcs.drain(0.3)
    last_time_s = lambda: gcs.latest[("LOCAL_POSITION_NED", AUTOPILOT_COMP)].time_boot_ms * 1e-3  # noqa: E731
    paused_at = last_time_s()
    seen = []
    gcs.observers.append(
        lambda m: seen.append(m) if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == AUTOPILOT_COMP else None
    )
    gcs.drain(3.5)
    assert last_time_s() == paused_at, "simulated time went on while paused"
    assert len(seen) >= 3, f"{len(seen)} autopilot heartbeats in 3.5 s of wall time while paused"
    assert gcs.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 1.0, target_component=SIM_COMP).result == ACCEPTED
    assert gcs.wait_sim_time(paused_at + 1.0).time_boot_ms * 1e-3 > paused_at
