"""Fences and rally points through the mission protocol (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY)
over loopback UDP, in-process node (as test_mission_protocol.py): upload, download as uploaded,
clear per type and ALL, and the refusals of bad items, each with the MISSION_ACK error and the
reason, changing nothing.

Criteria: a polygon (4 vertices, inclusion) + a circle (exclusion) + MAVSDK's zero-radius
circle are accepted and held by the commander as 3 areas; downloaded items equal the uploaded
ones and carry the fence's mission_type; two rally points are held in NED; each bad upload
(NaN radius, negative radius, a vertex count that does not match its run, 2-vertex polygon,
unknown command, unsupported frame, missing latitude, too many items, a waypoint as a rally
point) is refused with its result and leaves the previous fence; a stranger's items are ignored.
"""

from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
from test_ground_links import Rig, Station  # noqa: E402
from test_mission_protocol import ask, latlon, upload  # noqa: E402

pytestmark = pytest.mark.process
FENCE, RALLY = mavlink2.MAV_MISSION_TYPE_FENCE, mavlink2.MAV_MISSION_TYPE_RALLY
GLOBAL, BODY, UNSET = mavlink2.MAV_FRAME_GLOBAL_INT, mavlink2.MAV_FRAME_BODY_FRD, 2**31 - 1
INC_V, EXC_V = mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
INC_C, EXC_C = mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


def fi(seq, command, north, east, p1, frame=GLOBAL):
    return (seq, frame, command, 0, 1, p1, 0.0, 0.0, 0.0, *latlon(north, east), 0.0)


SQUARE = [fi(i, INC_V, n, e, 4.0) for i, (n, e) in enumerate([(-20, -20), (20, -20), (20, 20), (-20, 20)])]
FENCE_OK = SQUARE + [fi(4, EXC_C, 10.0, 10.0, 3.0), fi(5, INC_C, 0.0, 0.0, 0.0)]
RALLY_OK = [fi(0, mavlink2.MAV_CMD_NAV_RALLY_POINT, 15.0, 0.0, 0.0), fi(1, mavlink2.MAV_CMD_NAV_RALLY_POINT, 0, -8, 0)]


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_fence_and_rally_upload_download_clear_and_refusals(rig):
    st = Station(rig, sock=rig.gcs_sock)
    ack, texts = upload(rig, st, FENCE_OK, FENCE)
    assert ack.type == mavlink2.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE, texts
    cmd = rig.ap.commander
    assert len(cmd.fence_areas) == 3 and [a.inclusion for a in cmd.fence_areas] == [True, False, True]
    count = ask(rig, st, st.mav.mission_request_list_encode(1, 1, FENCE), "MISSION_COUNT")
    assert count.count == 6 and count.mission_type == FENCE
    got = ask(rig, st, st.mav.mission_request_int_encode(1, 1, 4, FENCE), "MISSION_ITEM_INT")
    assert (got.command, got.param1, got.mission_type) == (EXC_C, 3.0, FENCE)
    assert (got.x, got.y) == latlon(10.0, 10.0)
    ack, _ = upload(rig, st, RALLY_OK, RALLY)
    assert ack.type == mavlink2.MAV_MISSION_ACCEPTED
    assert [tuple(round(c, 1) for c in p[:2]) for p in cmd.rally_ned_m] == [(15.0, 0.0), (0.0, -8.0)]
    assert ask(rig, st, st.mav.mission_request_list_encode(1, 1, 0), "MISSION_COUNT").count == 0  # mission apart

    bad_cases = [
        ([fi(0, INC_C, 0, 0, math.nan)], FENCE, mavlink2.MAV_MISSION_INVALID_PARAM1, "not finite"),
        ([fi(0, EXC_C, 0, 0, -1.0)], FENCE, mavlink2.MAV_MISSION_INVALID_PARAM1, "negative"),
        (SQUARE[:3], FENCE, mavlink2.MAV_MISSION_DENIED, "not all its vertices"),
        ([fi(i, INC_V, i, 0, 2.0) for i in range(2)], FENCE, mavlink2.MAV_MISSION_INVALID_PARAM1, "vertex count"),
        ([fi(0, 5005, 0, 0, 1.0)], FENCE, mavlink2.MAV_MISSION_UNSUPPORTED, "not a fence item"),
        ([fi(0, INC_C, 0, 0, 5.0, frame=BODY)], FENCE, mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, "frame"),
        ([(0, GLOBAL, INC_C, 0, 1, 5.0, 0, 0, 0, UNSET, 0, 0.0)], FENCE, mavlink2.MAV_MISSION_INVALID_PARAM5_X, "lat"),
        ([fi(0, mavlink2.MAV_CMD_NAV_WAYPOINT, 0, 0, 0)], RALLY, mavlink2.MAV_MISSION_UNSUPPORTED, "NAV_RALLY_POINT"),
    ]  # fmt: skip
    for items, mt, result, words in bad_cases:
        ack, texts = upload(rig, st, items, mt)
        assert ack.type == result and any(words in t for t in texts), (items, ack, texts)
        assert len(cmd.fence_areas) == 3 and len(cmd.rally_ned_m) == 2  # nothing changed
    ack = ask(rig, st, st.mav.mission_count_encode(1, 1, 10_000, FENCE), "MISSION_ACK")
    assert ack.type == mavlink2.MAV_MISSION_NO_SPACE

    stranger = Station(rig, system=77)
    stranger.send(stranger.mav.mission_item_int_encode(1, 1, 0, GLOBAL, EXC_C, 0, 1, 9.0, 0, 0, 0, 0, 0, 0, FENCE))
    rig.run(0.05)
    assert len(cmd.fence_areas) == 3

    ack = ask(rig, st, st.mav.mission_clear_all_encode(1, 1, FENCE), "MISSION_ACK")
    assert ack.type == mavlink2.MAV_MISSION_ACCEPTED and cmd.fence_areas == () and len(cmd.rally_ned_m) == 2
    ack = ask(rig, st, st.mav.mission_clear_all_encode(1, 1, mavlink2.MAV_MISSION_TYPE_ALL), "MISSION_ACK")
    assert cmd.rally_ned_m == ()
    assert ask(rig, st, st.mav.mission_request_list_encode(1, 1, RALLY), "MISSION_COUNT").count == 0
