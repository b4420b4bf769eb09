"""Trust on the ground links through both real processes: MAVLink 2 signing (``--signing-key``)
against a stranger while a signed ground station flies, pymavlink's own signing, and, without a
key, a stranger's valid messages that no longer redirect the ground station's telemetry.

Criteria: the vehicle keeps hovering at 3 m, armed, in HOLD, and its parameters keep their
values while the stranger sends unsigned, badly signed, replayed and re-stamped commands (force
disarm, PARAM_SET); the genuine station's commands still work afterwards (a forged huge
timestamp did not block its stream); the stranger receives nothing; without a key, the ground
station's LOCAL_POSITION_NED rate (per simulated second) is unchanged by a stranger heartbeating
at 10 Hz and sending commands from another port.
"""

from __future__ import annotations

import math
import re
import socket
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common import signing as sg

from .harness import AUTOPILOT_COMP, HOLD_MODE, HOST
from .test_flight import take_off

ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED
DISARM = mavlink2.MAV_CMD_COMPONENT_ARM_DISARM
FORCE = 21196.0


def signed_rig(rig_factory, tmp_path, **kw):
    key = sg.write_new_key(tmp_path / "vehicle.key")
    rig = rig_factory(autopilot_args=("--signing-key", str(tmp_path / "vehicle.key")), **kw)
    rig.gcs.link.enable_signing(key)
    rig.gcs.drain(1.5)  # a signed heartbeat: the ground station is a peer
    return rig, key


def frame(mav, msg) -> bytes:
    buf = bytes(msg.pack(mav))
    mav.seq = (mav.seq + 1) & 0xFF
    return buf


def restamped(buf: bytes, ts: int) -> bytes:
    return buf[:-12] + (ts & sg.MAX_TIMESTAMP).to_bytes(6, "little") + buf[-6:]


def stranger_socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind((HOST, 0))
    s.setblocking(False)
    return s


def received(sock: socket.socket) -> int:
    n = 0
    while True:
        try:
            sock.recvfrom(65536)
            n += 1
        except BlockingIOError:
            return n


def test_with_a_key_a_strangers_commands_change_nothing_while_a_signed_station_flies(rig_factory, tmp_path):
    rig, key = signed_rig(rig_factory, tmp_path, sim_args=("--speed", "2"))  # attacks over >= 1.5 s of wall time
    gcs = rig.gcs
    ap_gcs = (HOST, rig.ports.gcs_local)
    # On the ground: a genuine signed force-disarm and a genuine PARAM_SET, recorded for replay.
    assert gcs.arm().result == ACCEPTED
    gcs.wait_armed(True)
    gcs.link._sign_clock()
    disarm = frame(gcs.mav, gcs.mav.command_long_encode(1, 1, DISARM, 0, 0, FORCE, 0, 0, 0, 0, 0))
    gcs.link.send_raw(disarm)
    gcs.wait_armed(False)
    kv = gcs.get_param("PAP_KV").param_value
    mass = gcs.get_param("SIM_MASS", 25).param_value
    gcs.link._sign_clock()
    set_kv = frame(gcs.mav, gcs.mav.param_set_encode(1, 1, b"PAP_KV", 0.5, mavlink2.MAV_PARAM_TYPE_REAL32))
    gcs.link.send_raw(set_kv)
    gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "PAP_KV" and abs(m.param_value - 0.5) < 1e-6, 10.0)
    assert gcs.set_param("PAP_KV", kv).param_value == pytest.approx(kv)

    settled = take_off(gcs, 3.0, settle_s=4.0)
    hold = (settled.x, settled.y, settled.z)
    assert abs(settled.z + 3.0) < 0.15

    stranger = stranger_socket()
    try:
        plain = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)  # claims the station's identity
        wrong = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        wrong.signing.secret_key, wrong.signing.sign_outgoing = bytes(32), True
        wrong.signing.timestamp = sg.timestamp_of_unix_us(time.time_ns() // 1000)
        attacks = [
            frame(plain, plain.command_long_encode(1, 1, DISARM, 0, 0, FORCE, 0, 0, 0, 0, 0)),  # unsigned
            frame(wrong, wrong.command_long_encode(1, 1, DISARM, 0, 0, FORCE, 0, 0, 0, 0, 0)),  # wrong key
            disarm,  # replayed
            restamped(disarm, sg.timestamp_of_unix_us(time.time_ns() // 1000) + 1000),  # re-stamped
            restamped(disarm, sg.MAX_TIMESTAMP),  # forged huge timestamp on the station's stream
            frame(plain, plain.param_set_encode(1, 1, b"PAP_KV", 0.5, mavlink2.MAV_PARAM_TYPE_REAL32)),
            set_kv,  # replayed PARAM_SET
            restamped(set_kv, sg.MAX_TIMESTAMP),
            frame(plain, plain.param_set_encode(1, 25, b"SIM_MASS", 9.0, mavlink2.MAV_PARAM_TYPE_REAL32)),
        ]
        t0 = gcs.sim_time_s()
        sent = {"n": 0}

        def attack():
            for data in attacks:
                stranger.sendto(data, ap_gcs)
            sent["n"] += 1

        task = gcs.every(0.1, attack)
        positions = gcs.collect_positions(3.0)
        gcs.cancel(task)
        assert sent["n"] >= 5
        for m in positions:  # hovering at 3 m all along
            assert math.dist((m.x, m.y, m.z), hold) < 0.1, m
        hb = gcs.wait_heartbeat()
        assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        assert gcs.get_param("PAP_KV").param_value == pytest.approx(kv)
        assert gcs.get_param("SIM_MASS", 25).param_value == pytest.approx(mass)
        assert gcs.sim_time_s() > t0 + 3.0
        # the genuine station's stream was not blocked by the forged timestamps
        assert gcs.set_param("PAP_KV", 1.55).param_value == pytest.approx(1.55)
        assert any(t.startswith("signing: rejected") for _, _, t in gcs.texts), gcs.texts[-10:]
        assert received(stranger) == 0, "the autopilot answered a stranger"
    finally:
        stranger.close()
    rig.stop()
    err = rig.autopilot.stderr_text()
    counts = {k: int(v) for k, v in re.findall(r"(rejected_\w+) (\d+)", err)}
    assert counts["rejected_unsigned"] >= 3 * sent["n"] and counts["rejected_bad_signature"] >= 3 * sent["n"]
    assert counts["rejected_replay"] >= 2 * sent["n"], counts
    assert "Traceback" not in err


def test_pymavlink_setup_signing_works_and_a_wrong_key_gets_nothing(rig_factory, tmp_path):
    rig, key = signed_rig(rig_factory, tmp_path)
    url = f"udpin:{HOST}:{rig.ports.api}"  # the API link's default destination
    wrong = mavutil.mavlink_connection(url, source_system=254, source_component=190)
    try:
        wrong.setup_signing(bytes(range(32)), sign_outgoing=True)
        assert wrong.recv_match(type="HEARTBEAT", blocking=True, timeout=3.0) is None  # our frames fail its check
        assert wrong.mav.signing.badsig_count > 0
        for _ in range(3):  # it learned our address from those frames: it can send
            wrong.mav.command_long_send(1, 1, DISARM, 0, 1, 0, 0, 0, 0, 0, 0)  # arm
            time.sleep(0.1)
        rig.gcs.drain(1.0)
        assert not rig.gcs.heartbeat().base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    finally:
        wrong.close()
    conn = mavutil.mavlink_connection(url, source_system=254, source_component=190)
    try:
        conn.setup_signing(key, sign_outgoing=True)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=10.0)
        assert hb is not None and conn.mav.signing.goodsig_count > 0 and conn.mav.signing.badsig_count == 0
        conn.mav.param_request_read_send(1, 1, b"PAP_KV", -1)
        pv = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=5.0)
        assert pv is not None and pv.param_id == "PAP_KV"
        for _ in range(5):
            conn.mav.command_long_send(1, 1, DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0)
            if ack is not None:
                break
        assert ack is not None and ack.command == DISARM and ack.result == ACCEPTED
        rig.gcs.wait_armed(True)
    finally:
        conn.close()


def test_without_a_key_a_strangers_heartbeats_and_commands_do_not_redirect_telemetry(rig):
    gcs = rig.gcs
    before = gcs.collect_positions(2.0)
    stranger = stranger_socket()
    try:
        mav = mavlink2.MAVLink(None, srcSystem=42, srcComponent=1)
        hb = frame(mav, mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4))
        req = frame(mav, mav.command_long_encode(1, 1, mavlink2.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0))
        ap_gcs = (HOST, rig.ports.gcs_local)

        def noise():
            stranger.sendto(hb, ap_gcs)
            stranger.sendto(req, ap_gcs)

        task = gcs.every(0.1, noise)  # 10 Hz against the station's 1 Hz
        gcs.drain(1.0)
        during = gcs.collect_positions(2.0)
        gcs.cancel(task)
        assert received(stranger) > 0  # it is a peer of its own (no key): it gets telemetry too
    finally:
        stranger.close()

    def rate(msgs):
        return (len(msgs) - 1) / ((msgs[-1].time_boot_ms - msgs[0].time_boot_ms) * 1e-3)

    assert rate(before) == pytest.approx(50.0, rel=0.05)
    assert rate(during) == pytest.approx(rate(before), rel=0.05)
    assert gcs.wait_for("HEARTBEAT", None, 5.0, AUTOPILOT_COMP) is not None


def test_a_tool_that_heartbeats_to_the_listening_port_is_a_peer_beside_the_ground_station(rig):
    """The way for several tools to share a link: send HEARTBEATs to the autopilot's local port
    from any port (``udpout:``); the station on the default destination keeps its telemetry."""
    from gcs_tools.link import open_autopilot

    gcs = rig.gcs
    with open_autopilot(f"udpout:{HOST}:{rig.ports.gcs_local}", timeout_s=10.0) as tool:
        assert tool.param_get("PAP_KV") == pytest.approx(gcs.get_param("PAP_KV").param_value)
        tool.pump(0.5)
        assert tool.get("LOCAL_POSITION_NED") is not None  # telemetry, not only answers
        assert len(gcs.collect_positions(1.0)) >= 49
        port = tool.conn.port.getsockname()[1]
    assert any("new peer" in t and t.endswith(f":{port}") for _, _, t in gcs.texts), gcs.texts
