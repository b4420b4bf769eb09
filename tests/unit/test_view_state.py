"""The live view's state from hand-made MAVLink messages (no sockets), and the buttons' request
checks: a row per LOCAL_POSITION_NED with the latest attitude, asked point, ATT_ERR and rotor
speeds; the errors against x_d / v_1; a stale target is no asked point; events for a mode
change, arming, a simulator text, a failsafe text and a mass change (not for a link notice); a
text of several chunks whole;
PAUSED from the simulator's heartbeat, LOST after 3 s without one of the autopilot; a client's
cursor gets each row once, a late client the whole history; hostile request bodies are refused
with the reason."""

from __future__ import annotations

import json
import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools.view.actions import BadRequest, parse_request  # noqa: E402
from gcs_tools.view.state import ROW_FIELDS, Cursor, ViewState  # noqa: E402
from sitl_common import px4  # noqa: E402

F = {name: i for i, name in enumerate(ROW_FIELDS)}


def _msg(build, system=1, component=1):
    """A message as the link decodes it: packed by (system, component), parsed back."""
    mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
    buf = build(mav).pack(mav)
    return mavlink2.MAVLink(None).decode(bytearray(buf))


def lpn(t_s, x, y, z, vx=0.0, vy=0.0, vz=0.0, system=1):
    return _msg(lambda m: m.local_position_ned_encode(int(round(t_s * 1000)), x, y, z, vx, vy, vz), system)


def target(t_s, x, y, z, vx=0.0, vy=0.0, vz=0.0):
    return _msg(
        lambda m: m.position_target_local_ned_encode(
            int(round(t_s * 1000)), 1, 2552, x, y, z, vx, vy, vz, 0, 0, 0, 0, 0
        )
    )


def heartbeat(custom_mode, armed, component=1, status=mavlink2.MAV_STATE_ACTIVE):
    base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    kind = mavlink2.MAV_TYPE_QUADROTOR
    return _msg(lambda m: m.heartbeat_encode(kind, mavlink2.MAV_AUTOPILOT_PX4, base, custom_mode, status), 1, component)


def text(s, severity=mavlink2.MAV_SEVERITY_INFO, component=1, sid=0, seq=0):
    return _msg(lambda m: m.statustext_encode(severity, s.encode(), sid, seq), 1, component)


def named(name, value, component=1):
    return _msg(lambda m: m.named_value_float_encode(0, name.encode(), value), 1, component)


def test_rows_errors_and_motors():
    st = ViewState()
    st.note(_msg(lambda m: m.attitude_encode(0, 0.1, -0.2, 1.5, 0, 0, 0)), 100.0)
    st.note(target(1.0, 1.0, 2.0, -3.0, 0.5, 0.0, 0.0), 100.0)
    st.note(named("ATT_ERR", 0.25), 100.0)
    w = [400.0, 410.0, 420.0, 430.0] + [0.0] * 28
    st.note(_msg(lambda m: m.actuator_output_status_encode(0, 0b1111, w)), 100.0)
    st.note(lpn(1.0, 1.0, 2.0, -1.0, 1.5, 0.0, 0.0), 100.5)
    v = st.vehicles[1]
    (row,) = v.rows
    assert row[F["t_s"]] == 1.0 and row[F["rx_wall_s"]] == 100.5
    assert [row[F[k]] for k in ("x_m", "y_m", "z_m")] == [1.0, 2.0, -1.0]
    assert row[F["pos_err_m"]] == pytest.approx(2.0) and row[F["vel_err_m_s"]] == pytest.approx(1.0)
    assert row[F["roll_rad"]] == pytest.approx(0.1) and row[F["yaw_rad"]] == pytest.approx(1.5)
    assert row[F["att_err_rad"]] == pytest.approx(0.25)
    assert [row[F[f"m{k}_rad_s"]] for k in (1, 2, 3, 4)] == [400.0, 410.0, 420.0, 430.0]
    # a target 0.6 s older than the position is not what is asked now; the ideal wrench: no motors
    st.note(_msg(lambda m: m.actuator_output_status_encode(0, 0, [math.nan] * 32)), 101.0)
    st.note(lpn(1.6, 0.0, 0.0, 0.0), 101.0)
    row = v.rows[-1]
    assert row[F["xd_m"]] is None and row[F["pos_err_m"]] is None and row[F["m1_rad_s"]] is None
    json.dumps(st.update(Cursor(), 101.0), allow_nan=False)  # no NaN reaches the page


def test_events_and_status():
    st = ViewState()
    st.note(heartbeat(px4.HOLD_MODE, False), 10.0)
    st.note(named("TRUE_MASS", 4.0, component=25), 10.0)
    st.note(lpn(2.0, 0, 0, 0), 10.0)
    st.note(heartbeat(px4.HOLD_MODE, True), 10.1)
    st.note(heartbeat(px4.OFFBOARD_MODE, True), 10.2)
    st.note(named("TRUE_MASS", 6.0, component=25), 10.3)
    st.note(text("failure injected: motor 1 off", component=25), 10.4)
    st.note(text("failsafe: disarmed (flip)", mavlink2.MAV_SEVERITY_CRITICAL), 10.5)
    st.note(text("gcs link: peer 127.0.0.1:5 joined", mavlink2.MAV_SEVERITY_WARNING), 10.5)
    st.note(text("takeoff to 2 m"), 10.5)
    long = "offboard: upload of 1536 samples discarded: its end passed before its uploader started"
    st.note(text(long[:50], mavlink2.MAV_SEVERITY_WARNING, sid=7), 10.6)
    assert len(st.vehicles[1].texts) == 4  # held back until its last chunk
    st.note(text(long[50:], mavlink2.MAV_SEVERITY_WARNING, sid=7, seq=1), 10.6)
    v = st.vehicles[1]
    kinds = [(e[1], e[2]) for e in v.events]
    assert kinds == [
        ("armed", "armed"),
        ("mode", "mode OFFBOARD"),
        ("mass", "mass 4 -> 6 kg"),
        ("sim", "failure injected: motor 1 off"),
        ("autopilot", "failsafe: disarmed (flip)"),
        ("autopilot", long),
    ]
    assert all(e[0] == 2.0 for e in v.events)  # on the vehicle's clock
    assert len(v.texts) == 5 and v.texts[-1][3] == long
    s = v.status(11.0)
    assert (s["mode"], s["armed"], s["link"], s["sim"], s["mass_kg"]) == ("OFFBOARD", True, "OK", "?", 6.0)
    st.note(heartbeat(0, False, component=25), 11.0)
    assert v.status(11.0)["sim"] == "running"
    st.note(heartbeat(0, False, component=25, status=mavlink2.MAV_STATE_STANDBY), 11.0)
    assert v.status(11.0)["sim"] == "PAUSED"
    assert v.status(14.3)["link"] == "LOST" and v.status(14.3)["sim"] == "NO SIM"


def test_cursor_each_row_once_and_late_client_gets_history():
    st = ViewState()
    early = Cursor()
    for k in range(5):
        st.note(lpn(k * 0.02, k, 0, 0), 1.0)
    assert len(st.update(early, 1.0)["vehicles"]["1"]["rows"]) == 5
    st.note(lpn(0.1, 5, 0, 0), 1.0)
    st.note(lpn(0.1, 6, 0, 0, system=2), 1.0)
    got = st.update(early, 1.0)["vehicles"]
    assert [r[F["x_m"]] for r in got["1"]["rows"]] == [5.0] and len(got["2"]["rows"]) == 1
    assert st.update(early, 1.0)["vehicles"]["1"]["rows"] == []
    assert len(st.update(Cursor(), 1.0)["vehicles"]["1"]["rows"]) == 6
    shown = ViewState()
    shown.note(lpn(0.1, 1, 0, 0, system=3), 1.0, system_ids={1})
    assert shown.vehicles == {}


@pytest.mark.parametrize(
    "body, why",
    [
        (b"{not json", "not JSON"),
        (b"[1]", "JSON object"),
        (b'{"system": 1, "command": "rm -rf"}', "unknown command"),
        (b'{"system": 9, "command": "arm"}', "not one of"),
        (b'{"system": true, "command": "arm"}', "not one of"),
        (b'{"system": 1, "command": "takeoff", "altitude_m": 1e9}', "altitude_m"),
        (b'{"system": 1, "command": "takeoff", "altitude_m": "2"}', "altitude_m"),
        (b'{"system": 1, "command": "arm", "altitude_m": 2}', "takeoff only"),
        (b'{"system": 1, "command": "arm", "force": 1}', "unknown field"),
        (b"\xff\xfe", "not JSON"),
        (b"x" * 5000, "over"),
    ],
)
def test_hostile_requests_are_refused(body, why):
    with pytest.raises(BadRequest, match=why):
        parse_request(body, {1, 2})


def test_good_requests():
    assert parse_request(b'{"system": 2, "command": "takeoff", "altitude_m": 3}', {1, 2}).altitude_m == 3.0
    assert parse_request(b'{"system": 1, "command": "takeoff"}', {1}).altitude_m == 2.0
    assert parse_request(b'{"system": 1, "command": "pause"}', {1}).command == "pause"
