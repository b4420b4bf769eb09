"""Go to a point (MAV_CMD_DO_REPOSITION) and return to launch (MAV_CMD_NAV_RETURN_TO_LAUNCH)
over MAVLink, with the real processes: one flight, take-off, go-to, RTL.

Criteria: the go-to (COMMAND_INT, GLOBAL_RELATIVE_ALT_INT, latitude / longitude of a point
6 m north and 4 m east of home, 3 m above it) is ACCEPTED, reports Hold, reaches the point
within NAV_ACC_RAD (0.3 m) and, 2 s later, holds it within NAV_ACC_RAD for 3 s of simulated
time (the default law, the paper's, overshoots the end of a leg by up to ~0.8 m and settles
in an oscillation damped at zeta ~0.4: k_v = 1.5 1/s, k = 2 1/s). Position mode (DO_SET_MODE 3)
with MANUAL_CONTROL at half forward stick for 1 s moves the vehicle north (its heading) by more
than 0.5 m, then, sticks centred, it holds within 0.1 m; an axis out of range is ignored with a
STATUSTEXT. RTL is ACCEPTED, reports Return, climbs to
RTL_RETURN_ALT (set to 5 m) before it flies home (no sample more than 1 m from home horizontally
below 4.7 m on the way out), lands within 0.3 m of home and disarms by itself on the ground.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common import px4
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane

from .harness import HOLD_MODE
from .test_flight import take_off

ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED
TARGET_NED = (6.0, 4.0, -3.0)


def test_goto_holds_then_rtl_climbs_returns_lands_and_disarms(rig):
    gcs = rig.gcs
    home = gcs.position()
    assert gcs.set_param("RTL_RETURN_ALT", 5.0).param_value == 5.0
    # on the ground, or with a speed beyond MPC_XY_VEL_MAX: DENIED, with the reason in a STATUSTEXT
    for cmd, params, why in [
        (mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, (), "disarmed"),
        (mavlink2.MAV_CMD_DO_CHANGE_SPEED, (1.0, 50.0), "MPC_XY_VEL_MAX"),
    ]:
        ack = gcs.command_long(cmd, *params)
        assert ack.result == mavlink2.MAV_RESULT_DENIED
        gcs.wait_for("STATUSTEXT", lambda m, why=why: why in m.text)
    take_off(gcs, 2.0, settle_s=1.0)

    lat, lon, _ = LocalTangentPlane.at(DEFAULT_HOME).to_geodetic(TARGET_NED[0], TARGET_NED[1], 0.0)
    gcs.mav.command_int_send(
        1, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink2.MAV_CMD_DO_REPOSITION, 0, 0,
        -1.0, 1.0, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), -TARGET_NED[2],
    )  # fmt: skip
    ack = gcs.wait_for("COMMAND_ACK", lambda m: m.command == mavlink2.MAV_CMD_DO_REPOSITION)
    assert ack.result == ACCEPTED, gcs.texts
    assert gcs.heartbeat().custom_mode == HOLD_MODE

    def dist(m, p):
        return math.dist((m.x, m.y, m.z), p)

    arrived = gcs.wait_for("LOCAL_POSITION_NED", lambda m: dist(m, TARGET_NED) < 0.3, timeout=60.0)
    gcs.wait_sim_time(arrived.time_boot_ms * 1e-3 + 2.0)
    held = gcs.collect_positions(3.0)
    assert max(dist(m, TARGET_NED) for m in held) < 0.3, held[-1]

    # Position mode: half forward stick (the vehicle faces north) for 1 s, then sticks released
    assert gcs.set_mode(px4.PX4_MAIN_POSCTL).result == ACCEPTED, gcs.texts
    gcs.wait_mode(px4.POSCTL_MODE, armed=True)
    gcs.mav.manual_control_send(1, 5000, 0, 500, 0, 0)  # out of range: ignored, with the reason
    gcs.wait_for("STATUSTEXT", lambda m: "MANUAL_CONTROL ignored" in m.text)
    sticks = gcs.every(0.05, lambda: gcs.mav.manual_control_send(1, 500, 0, 500, 0, 0))
    start = gcs.position()
    gcs.wait_sim_time(start.time_boot_ms * 1e-3 + 1.0)
    gcs.cancel(sticks)
    gcs.mav.manual_control_send(1, 0, 0, 500, 0, 0)
    gcs.wait_sim_time(gcs.sim_time_s() + 4.0)  # brake, settle
    moved = gcs.collect_positions(1.0)
    north = [m.x - start.x for m in moved]
    assert 0.5 < min(north) and max(north) - min(north) < 0.1, north  # went north, then holds
    assert max(abs(m.y - start.y) for m in moved) < 0.3 and max(abs(m.z - start.z) for m in moved) < 0.3

    rtl_start = gcs.position()
    ack = gcs.command_long(mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, *([math.nan] * 7))
    assert ack.result == ACCEPTED, gcs.texts
    gcs.wait_mode(px4.RTL_MODE, armed=True)
    path = []
    gcs.observers.append(lambda m: path.append(m) if m.get_type() == "LOCAL_POSITION_NED" else None)
    gcs.wait_armed(False, timeout=120.0)
    landed = gcs.position()
    assert math.hypot(landed.x - home.x, landed.y - home.y) < 0.3, landed
    assert abs(landed.z - home.z) < 0.1, landed
    top = min(m.z for m in path)
    assert top < home.z - 4.7, top  # climbed to RTL_RETURN_ALT
    out = [m for m in path if m.z > home.z - 4.7]
    # below the return altitude it is either where RTL began (the climb) or over home (the descent)
    for m in out:
        near_target = math.hypot(m.x - rtl_start.x, m.y - rtl_start.y) < 1.0
        near_home = math.hypot(m.x - home.x, m.y - home.y) < 1.0
        assert near_target or near_home, m
    assert any("return to launch" in t for _, _, t in gcs.texts)
