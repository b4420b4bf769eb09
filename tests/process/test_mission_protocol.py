"""The mission protocol over loopback UDP, in-process node (the loop driven by hand, as in
test_ground_links): upload with MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT,
download, bad items refused whole with the MISSION_ACK error and the reason, set current,
clear, fences and rally points empty, MISSION_START refused while disarmed. Criteria are what
the station receives and what the commander holds."""

from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
from test_ground_links import GCS, Rig, Station  # noqa: E402

from autopilot.vehicle.mission import ItemKind  # noqa: E402
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane  # noqa: E402

REL = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
LTP = LocalTangentPlane.at(DEFAULT_HOME)


def latlon(north, east):
    lat, lon, _ = LTP.to_geodetic(north, east, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def item(seq, command, x=0, y=0, z=0.0, p1=0.0, p2=0.0, p4=math.nan, frame=REL):
    return (seq, frame, command, 0, 1, p1, p2, 0.0, p4, x, y, z)


MISSION = [
    item(0, mavlink2.MAV_CMD_NAV_WAYPOINT, *latlon(10.0, 0.0), 5.0, p1=1.0),
    item(1, mavlink2.MAV_CMD_NAV_LOITER_TIME, *latlon(10.0, 10.0), 6.0, p1=3.0),
    item(2, mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=mavlink2.MAV_FRAME_MISSION),
]


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def upload(rig, st, items, mission_type=0):
    """Send MISSION_COUNT and answer every MISSION_REQUEST_INT; (the MISSION_ACK, the texts)."""
    st.take()
    st.send(st.mav.mission_count_encode(1, 1, len(items), mission_type))
    texts, ack = [], None
    for k in range(200):
        rig.run(0.004, heartbeats=[(st, GCS)] if k == 0 else ())
        for m in st.take():
            if m.get_type() == "MISSION_REQUEST_INT":
                seq, frame, cmd, cur, auto, p1, p2, p3, p4, x, y, z = items[m.seq]
                st.send(
                    st.mav.mission_item_int_encode(
                        1, 1, seq, frame, cmd, cur, auto, p1, p2, p3, p4, x, y, z, mission_type
                    )
                )
            elif m.get_type() == "MISSION_ACK":
                ack = m
            elif m.get_type() == "STATUSTEXT":
                texts.append(m.text)
        if ack is not None:
            rig.run(0.02)
            return ack, texts + st.texts()
    raise AssertionError("no MISSION_ACK")


def ask(rig, st, msg, kind):
    st.take()
    st.send(msg)
    for _ in range(50):
        rig.run(0.004)
        got = st.take(kind)
        if got:
            return got[0]
    raise AssertionError(f"no {kind}")


def test_upload_download_current_clear_and_refusals(rig):
    st = Station(rig, sock=rig.gcs_sock)
    ack, _ = upload(rig, st, MISSION)
    assert ack.type == mavlink2.MAV_MISSION_ACCEPTED and ack.target_system == 255
    items = rig.ap.commander.modes.mission.items
    assert [i.kind for i in items] == [ItemKind.WAYPOINT, ItemKind.LOITER_TIME, ItemKind.RTL]
    assert items[0].position_ned_m == pytest.approx((10.0, 0.0, -5.0), abs=0.01) and items[0].hold_s == 1.0
    assert items[1].position_ned_m == pytest.approx((10.0, 10.0, -6.0), abs=0.01) and items[1].hold_s == 3.0

    # download: the items as uploaded
    count = ask(rig, st, st.mav.mission_request_list_encode(1, 1, 0), "MISSION_COUNT")
    assert count.count == 3
    for seq, sent in enumerate(MISSION):
        got = ask(rig, st, st.mav.mission_request_int_encode(1, 1, seq, 0), "MISSION_ITEM_INT")
        assert (got.seq, got.frame, got.command, got.x, got.y, got.z, got.param1) == (
            sent[0], sent[1], sent[2], sent[9], sent[10], sent[11], sent[5],
        )  # fmt: skip
    ack = ask(rig, st, st.mav.mission_request_int_encode(1, 1, 3, 0), "MISSION_ACK")
    assert ack.type == mavlink2.MAV_MISSION_INVALID_SEQUENCE

    # refused whole, the stored mission unchanged: a command we do not fly, a point into the ground
    for bad, result, why in [
        (MISSION[:1] + [item(1, mavlink2.MAV_CMD_NAV_SPLINE_WAYPOINT, *latlon(1, 1), 5.0)],
         mavlink2.MAV_MISSION_UNSUPPORTED, "command 82 unsupported"),
        ([item(0, mavlink2.MAV_CMD_NAV_WAYPOINT, *latlon(1, 1), 0.1)], mavlink2.MAV_MISSION_DENIED, "above home"),
        ([item(0, mavlink2.MAV_CMD_NAV_WAYPOINT, 0, 0, 5.0, frame=mavlink2.MAV_FRAME_LOCAL_ENU)],
         mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, "frame 4"),
    ]:  # fmt: skip
        ack, texts = upload(rig, st, bad)
        assert ack.type == result
        assert any(why in t for t in texts), texts
        assert len(rig.ap.commander.modes.mission.items) == 3

    # set current: MISSION_CURRENT says so; out of range: a reason
    cur = ask(rig, st, st.mav.mission_set_current_encode(1, 1, 1), "MISSION_CURRENT")
    assert (cur.seq, cur.total) == (1, 3)
    st.send(st.mav.mission_set_current_encode(1, 1, 7))
    rig.run(0.1)
    assert any("item 7 not in 0..2" in t for t in st.texts())
    # not while disarmed
    st.send(st.mav.command_long_encode(1, 1, mavlink2.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0))
    rig.run(0.1)
    acks = [m for m in st.take("COMMAND_ACK") if m.command == mavlink2.MAV_CMD_MISSION_START]
    assert acks and acks[0].result == mavlink2.MAV_RESULT_DENIED

    # a waypoint is no fence item (fences and rally points: tests/process/test_fence_protocol.py)
    ack, texts = upload(rig, st, MISSION[:1], mission_type=mavlink2.MAV_MISSION_TYPE_FENCE)
    assert ack.type == mavlink2.MAV_MISSION_UNSUPPORTED and any("not a fence item" in t for t in texts)
    count = ask(rig, st, st.mav.mission_request_list_encode(1, 1, mavlink2.MAV_MISSION_TYPE_RALLY), "MISSION_COUNT")
    assert count.count == 0

    ack = ask(rig, st, st.mav.mission_clear_all_encode(1, 1, 0), "MISSION_ACK")
    assert ack.type == mavlink2.MAV_MISSION_ACCEPTED and rig.ap.commander.modes.mission.items == []
    assert ask(rig, st, st.mav.mission_request_list_encode(1, 1, 0), "MISSION_COUNT").count == 0


def test_random_mission_traffic_never_raises_and_leaves_a_valid_state(rig):
    """Every mission message with random fields (a fixed seed): no handler error, no exception;
    whatever the commander holds passes its own validation."""
    import random

    from autopilot.vehicle.mission import item_problem

    rnd = random.Random(14)
    st = Station(rig, sock=rig.gcs_sock)
    st.heartbeat()

    def f():
        return rnd.choice([0.0, -1.0, 1.0, 5.0, 1e9, -1e9, math.nan, math.inf, rnd.uniform(-100, 100)])

    def i32():
        return rnd.choice([0, 1, -1, 2**31 - 1, -(2**31), rnd.randint(-(2**31), 2**31 - 1), *latlon(5, 5)])

    cmds = [16, 19, 20, 21, 22, 178, 82, 0, 65535]
    for _ in range(300):
        kind = rnd.randrange(7)
        seq = rnd.choice([0, 1, 2, 3, 65535])
        mtype = rnd.choice([0, 0, 0, 1, 2, 255])
        if kind == 0:
            msg = st.mav.mission_count_encode(1, 1, rnd.choice([0, 1, 3, 1000, 1001, 65535]), mtype)
        elif kind == 1:
            msg = st.mav.mission_item_int_encode(
                1, 1, seq, rnd.randrange(12), rnd.choice(cmds), 0, 1, f(), f(), f(), f(), i32(), i32(), f(), mtype
            )
        elif kind == 2:
            msg = st.mav.mission_item_encode(
                1, 1, seq, rnd.randrange(12), rnd.choice(cmds), 0, 1, f(), f(), f(), f(), f(), f(), f(), mtype
            )
        elif kind == 3:
            msg = st.mav.mission_request_int_encode(1, 1, seq, mtype)
        elif kind == 4:
            msg = st.mav.mission_set_current_encode(1, 1, seq)
        elif kind == 5:
            msg = st.mav.mission_clear_all_encode(1, 1, mtype)
        else:
            msg = st.mav.mission_request_list_encode(1, 1, mtype)
        st.send(msg)
        rig.run(0.004)
    assert rig.node.stats["handler_errors"] == 0
    cmd = rig.ap.commander
    assert all(item_problem(i, cmd.home_ned_m) is None for i in cmd.modes.mission.items)
    assert len(rig.node.mission.raw) == len(cmd.modes.mission.items)
