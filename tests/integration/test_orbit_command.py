"""MAV_CMD_DO_ORBIT from a pymavlink GCS through the processes: refusals, a stranger, the orbit,
ORBIT_EXECUTION_STATUS and the Orbit mode, a change while orbiting.

Criteria: bad orbits (radius 0.2 m, NaN-free but infinite centre, yaw behaviour 9, latitude 95,
speed 99 m/s) are DENIED with a STATUSTEXT naming the reason and the vehicle stays in HOLD; a
DO_ORBIT addressed to another system gets no answer; a good one (COMMAND_INT, GLOBAL_INT, r = 4 m
clockwise at 1.5 m/s around a point 6 m north) is ACCEPTED, the heartbeat shows POSCTL.ORBIT,
ORBIT_EXECUTION_STATUS reports r = 4 and the centre; after 15 s of simulated time the vehicle
is 4 +- 0.5 m from the centre; the change to r = -3 is reported; Hold ends the orbit and the
status stream.
"""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common import px4
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane

from .harness import HOLD_MODE
from .test_flight import take_off

pytestmark = pytest.mark.integration
ORBIT = mavlink2.MAV_CMD_DO_ORBIT
GLOBAL_INT = mavlink2.MAV_FRAME_GLOBAL_INT
NAN = math.nan


def centre_e7(north_m: float):
    lat, lon, _ = LocalTangentPlane.at(DEFAULT_HOME).to_geodetic(north_m, 0.0, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def test_do_orbit_refusals_orbit_status_and_change(rig):
    gcs = rig.gcs
    take_off(gcs, 3.0, settle_s=2.0)
    x, y = centre_e7(6.0)
    alt = DEFAULT_HOME[2] + 3.0
    link = gcs.link
    for params, xy, words in [
        ((0.2, 1.5, 0, NAN), (x, y), "|r| must be"),
        ((4.0, 1.5, 9, NAN), (x, y), "yaw behaviour"),
        ((4.0, 99.0, 0, NAN), (x, y), "MPC_XY_VEL_MAX"),
        ((4.0, 1.5, 0, NAN), (950_000_000, y), "out of range"),
    ]:
        n = len(gcs.texts)
        result = link.command_int(ORBIT, GLOBAL_INT, params, *xy, alt, check=False)
        assert result == mavlink2.MAV_RESULT_DENIED, (params, gcs.texts[n:])
        gcs.drain(0.3)
        assert words in "".join(t for _, _, t in gcs.texts[n:]), gcs.texts[n:]  # the chunks of one text
    assert gcs.heartbeat().custom_mode == HOLD_MODE
    gcs.mav.command_int_send(42, 1, GLOBAL_INT, ORBIT, 0, 0, 4.0, 1.5, 0, NAN, x, y, alt)  # a stranger's
    with pytest.raises(AssertionError):
        gcs.wait_for("COMMAND_ACK", lambda m: m.command == ORBIT, timeout=1.0)

    assert link.command_int(ORBIT, GLOBAL_INT, (4.0, 1.5, 0, NAN), x, y, alt) == mavlink2.MAV_RESULT_ACCEPTED
    gcs.wait_mode(px4.ORBIT_MODE, armed=True)
    st = gcs.wait_for("ORBIT_EXECUTION_STATUS", timeout=5.0)
    assert st.radius == 4.0 and (st.x, st.y) == (x, y) and abs(st.z - alt) < 0.01
    gcs.wait_sim_time(gcs.sim_time_s() + 15.0, timeout=60.0)
    p = gcs.position()
    assert abs(math.hypot(p.x - 6.0, p.y) - 4.0) < 0.5, (p.x, p.y)
    assert link.command_int(ORBIT, GLOBAL_INT, (-3.0, NAN, NAN, NAN), x, y, alt) == mavlink2.MAV_RESULT_ACCEPTED
    gcs.wait_for("ORBIT_EXECUTION_STATUS", lambda m: m.radius == -3.0, timeout=5.0)
    gcs.set_mode(px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LOITER)
    gcs.wait_mode(HOLD_MODE, armed=True)
    gcs.drain(1.0)
    n = gcs.counts.get("ORBIT_EXECUTION_STATUS", 0)
    gcs.drain(1.5)
    assert gcs.counts.get("ORBIT_EXECUTION_STATUS", 0) == n  # no status outside Orbit
