"""MAVLink 2 signing, pure parts: the signature and framing against pymavlink, the stream check
(signature first, then the timestamp), key files, the autopilot's signing state (SETUP_SIGNING,
rejection reports, outgoing timestamps), the ground-station peer table, the routing table cap
and the SET_MESSAGE_INTERVAL floor."""

from __future__ import annotations

import os
import stat
import types

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink import peers as peers_mod
from autopilot.mavlink.router import MAX_SEEN, Router
from autopilot.mavlink.signing import REPORT_EVERY_S, REPORTS_PER_WINDOW, UNSIGNED_ACCEPTED, GroundSigning
from autopilot.mavlink.telemetry import FLOOR_PERIODS, Streams
from gcs_tools.cli import main as gcs_main
from sitl_common import signing as sg

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
NOW_US = 1_800_000_000_000_000  # a wall clock [us since the epoch] (2027)
NOW_TS = sg.timestamp_of_unix_us(NOW_US)


def signer(key=KEY, system=255, component=190, link_id=0, timestamp=NOW_TS):
    mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = timestamp
    return mav


def disarm_frame(mav) -> bytes:
    msg = mav.command_long_encode(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0)
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return bytes(buf)


def with_timestamp(frame: bytes, ts: int) -> bytes:
    """A frame with its signing timestamp replaced (the signature no longer matches)."""
    return frame[:-12] + ts.to_bytes(6, "little") + frame[-6:]


# ---------------------------------------------------------------------- wire format
def test_sign_frame_is_byte_identical_to_pymavlink_and_pymavlink_accepts_it():
    mav = signer(link_id=3, timestamp=123456)
    msg = mav.param_set_encode(1, 1, b"PAP_KV", 1.6, mavlink2.MAV_PARAM_TYPE_REAL32)
    theirs = bytes(msg.pack(mav))
    plain = bytes(msg.pack(mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)))
    assert sg.sign_frame(plain, KEY, 3, 123456) == theirs
    rx = mavlink2.MAVLink(None)
    rx.signing.secret_key = KEY
    (decoded,) = rx.parse_buffer(theirs)
    assert decoded.param_id == "PAP_KV" and rx.signing.goodsig_count == 1


def test_sign_datagram_signs_each_unsigned_frame_and_leaves_signed_and_mavlink1_frames():
    plain = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    a = bytes(plain.heartbeat_encode(2, 12, 0, 0, 4).pack(plain))
    already = disarm_frame(signer(key=OTHER_KEY))
    v1 = bytes(plain.heartbeat_encode(2, 12, 0, 0, 4).pack(plain, force_mavlink1=True))
    stamps = iter([10, 11])
    out = sg.sign_datagram(a + already + v1 + a, KEY, 1, stamps.__next__)
    expected = sg.sign_frame(a, KEY, 1, 10) + already + v1 + sg.sign_frame(a, KEY, 1, 11)
    assert out == expected
    rx = mavlink2.MAVLink(None)
    rx.signing.secret_key = KEY
    rx.signing.allow_unsigned_callback = lambda mav, mid: mid == 0  # the MAVLink 1 heartbeat
    rx.robust_parsing = True
    kinds = [m.get_type() for m in rx.parse_buffer(out)]
    assert kinds == ["HEARTBEAT", "BAD_DATA", "HEARTBEAT", "HEARTBEAT"]  # the foreign-key frame fails here


# ---------------------------------------------------------------------- stream check
def test_verifier_accepts_fresh_frames_and_rejects_unsigned_bad_replayed_and_old_streams():
    v = sg.StreamVerifier(KEY)
    mav = signer()
    first = disarm_frame(mav)
    assert v.verify(first, NOW_TS) == sg.OK
    assert v.verify(first, NOW_TS) == sg.REPLAY
    assert v.verify(disarm_frame(mav), NOW_TS) == sg.OK  # the next one of the same stream
    plain = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    assert v.verify(disarm_frame(plain), NOW_TS) == sg.UNSIGNED
    assert v.verify(disarm_frame(signer(key=OTHER_KEY, component=191)), NOW_TS) == sg.BAD_SIGNATURE
    # a stream seen for the first time: at most 60 s behind local time
    old = signer(component=192, timestamp=NOW_TS - 61 * sg.TICKS_PER_S)
    assert v.verify(disarm_frame(old), NOW_TS) == sg.OLD_STREAM
    recent = signer(component=193, timestamp=NOW_TS - 59 * sg.TICKS_PER_S)
    assert v.verify(disarm_frame(recent), NOW_TS) == sg.OK
    # streams are per (system, component, link id)
    assert v.verify(disarm_frame(signer(link_id=7, timestamp=NOW_TS - 5)), NOW_TS) == sg.OK


def test_a_forged_frame_with_a_huge_timestamp_does_not_block_the_genuine_stream():
    v = sg.StreamVerifier(KEY)
    mav = signer()
    assert v.verify(disarm_frame(mav), NOW_TS) == sg.OK
    genuine_next = disarm_frame(mav)
    forged = with_timestamp(genuine_next, sg.MAX_TIMESTAMP)  # same stream, signature now wrong
    assert v.verify(forged, NOW_TS) == sg.BAD_SIGNATURE
    assert v.verify(genuine_next, NOW_TS) == sg.OK
    # pymavlink's own check commits the forged timestamp first and then rejects the genuine frame
    rx = mavlink2.MAVLink(None)
    rx.signing.secret_key = KEY
    rx.robust_parsing = True
    mav2 = signer(component=199)
    assert rx.parse_buffer(disarm_frame(mav2))[0].get_type() == "COMMAND_LONG"
    nxt = disarm_frame(mav2)
    rx.parse_buffer(with_timestamp(nxt, sg.MAX_TIMESTAMP))
    assert rx.parse_buffer(nxt)[0].get_type() == "BAD_DATA"


def test_verifier_forgets_the_least_recently_seen_stream_beyond_its_cap():
    v = sg.StreamVerifier(KEY, max_streams=4)
    for comp in range(6):
        assert v.verify(disarm_frame(signer(component=comp)), NOW_TS) == sg.OK
    assert len(v.streams) == 4 and (255, 0, 0) not in v.streams and (255, 5, 0) in v.streams


# ---------------------------------------------------------------------- key files
def test_key_file_round_trip_mode_0600_and_refusal_to_overwrite(tmp_path):
    path = tmp_path / "key"
    key = sg.write_new_key(path)
    assert len(key) == 32 and sg.load_key(path) == key
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert path.read_text() == key.hex() + "\n"
    with pytest.raises(FileExistsError):
        sg.write_new_key(path)
    assert sg.load_key(path) == key
    assert sg.write_new_key(path, force=True) != key
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left


def test_empty_or_missing_key_file_means_no_key_and_bad_content_is_an_error(tmp_path):
    assert sg.load_key(tmp_path / "missing") is None
    (tmp_path / "empty").write_text("\n")
    assert sg.load_key(tmp_path / "empty") is None
    for text in ("abc", "zz" * 32, "00" * 33):
        (tmp_path / "bad").write_text(text)
        with pytest.raises(sg.KeyFileError, match="bad"):
            sg.load_key(tmp_path / "bad")


def test_passphrase_key_is_mavproxys():
    import hashlib

    assert sg.passphrase_key("secret") == hashlib.sha256(b"secret").digest()


def test_sitl_gcs_keygen_writes_0600_and_refuses_to_overwrite(tmp_path, capsys):
    path = tmp_path / "gcs.key"
    assert gcs_main(["keygen", str(path)]) == 0
    key = sg.load_key(path)
    assert key is not None and stat.S_IMODE(os.stat(path).st_mode) == 0o600
    out = capsys.readouterr().out
    assert sg.fingerprint(key) in out and key.hex() not in out  # the key itself is never printed
    assert gcs_main(["keygen", str(path)]) == 1
    assert "exists" in capsys.readouterr().err and sg.load_key(path) == key
    assert gcs_main(["keygen", "--force", str(path)]) == 0 and sg.load_key(path) != key


def test_sitl_gcs_signing_key_must_hold_a_key(tmp_path, capsys):
    (tmp_path / "empty").write_text("")
    status = gcs_main(["--signing-key", str(tmp_path / "empty"), "telemetry", "--timeout", "0.1"])
    assert status == 2 and "no key in it" in capsys.readouterr().err


# ---------------------------------------------------------------------- the autopilot's signing state
def setup_msg(key: bytes, ts: int = NOW_TS, target_system: int = 1):
    return mavlink2.MAVLink_setup_signing_message(target_system, 1, list(key), ts)


def test_setup_signing_trust_on_first_use_writes_the_file(tmp_path):
    path = tmp_path / "ap.key"
    s = GroundSigning.from_file(path, lambda: NOW_US)
    assert not s.active
    ok, text = s.setup(setup_msg(KEY), signed=False, armed=False)
    assert ok and "trust on first use" in text and s.active
    assert sg.load_key(path) == KEY and stat.S_IMODE(os.stat(path).st_mode) == 0o600
    # from now on: only signed changes, never while armed
    ok, text = s.setup(setup_msg(OTHER_KEY), signed=False, armed=False)
    assert not ok and "not signed" in text and sg.load_key(path) == KEY
    ok, text = s.setup(setup_msg(OTHER_KEY), signed=True, armed=True)
    assert not ok and "armed" in text and s.key == KEY
    ok, _ = s.setup(setup_msg(OTHER_KEY), signed=True, armed=False)
    assert ok and s.key == OTHER_KEY and sg.load_key(path) == OTHER_KEY
    ok, _ = s.setup(setup_msg(bytes(32), 0), signed=True, armed=False)  # all zero: remove
    assert ok and not s.active and path.read_text() == ""
    assert s.stats["setup_signing_accepted"] == 3 and s.stats["setup_signing_refused"] == 2


def test_setup_signing_without_the_option_is_refused_with_the_reason():
    s = GroundSigning(None, lambda: NOW_US)
    ok, text = s.setup(setup_msg(KEY), signed=False, armed=False)
    assert not ok and "no --signing-key" in text and not s.active


def test_check_accepts_unsigned_heartbeat_and_radio_status_only_and_counts_rejections():
    s = GroundSigning(None, lambda: NOW_US, key=KEY)
    plain = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    hb = bytes(plain.heartbeat_encode(6, 8, 0, 0, 4).pack(plain))
    assert s.check(hb, mavlink2.MAVLINK_MSG_ID_HEARTBEAT) == UNSIGNED_ACCEPTED
    radio = bytes(plain.radio_status_encode(1, 2, 3, 4, 5, 6, 7).pack(plain))
    assert s.check(radio, mavlink2.MAVLINK_MSG_ID_RADIO_STATUS) == UNSIGNED_ACCEPTED
    assert s.check(disarm_frame(plain), mavlink2.MAVLINK_MSG_ID_COMMAND_LONG) == sg.UNSIGNED
    assert s.check(disarm_frame(signer(key=OTHER_KEY)), 76) == sg.BAD_SIGNATURE
    assert s.check(disarm_frame(signer()), 76) == sg.OK
    assert s.stats["unsigned_accepted"] == 2 and s.rejected == 2


def test_outgoing_timestamps_follow_the_wall_clock_and_never_go_back():
    now = [NOW_US]
    s = GroundSigning(None, lambda: now[0], key=KEY)
    stamps = []
    for t in (NOW_US, NOW_US, NOW_US - 5_000_000, NOW_US + 1_000_000):  # the wall clock steps back
        now[0] = t
        frame = s.sign(
            bytes(mavlink2.MAVLink(None, 1, 1).heartbeat_encode(2, 12, 0, 0, 4).pack(mavlink2.MAVLink(None, 1, 1))), 0
        )
        stamps.append(sg.frame_timestamp(frame))
    assert stamps[0] == NOW_TS and stamps[1] == NOW_TS + 1 and stamps[2] == NOW_TS + 2
    assert stamps[3] == NOW_TS + 100_000  # simulated time never enters: 1 s of wall clock later


def test_rejection_reports_at_most_once_per_10_s_per_sender_and_bounded_in_all():
    s = GroundSigning(None, lambda: NOW_US, key=KEY)
    a = ("127.0.0.1", 40000)
    reports = [s.report(a, t * 0.5) for t in range(40)]  # 20 s of rejections from one sender
    assert [n for n in reports if n is not None] == [1, 21]  # at 0 s and at 10 s, with the counts
    many = [s.report(("127.0.0.1", 50000 + k), 100.0) for k in range(50)]  # 50 senders at once
    assert sum(n is not None for n in many) == REPORTS_PER_WINDOW
    assert s.report(("127.0.0.1", 60000), 100.0 + REPORT_EVERY_S) == 1


# ---------------------------------------------------------------------- peers, routing, intervals
def test_peer_table_holds_eight_refuses_the_ninth_and_expires_the_silent():
    t = peers_mod.PeerTable()
    addrs = [("127.0.0.1", 50000 + k) for k in range(9)]
    assert [t.heartbeat(a, 255, 190, 6, 0.0) for a in addrs[:8]] == [peers_mod.NEW] * 8
    assert t.heartbeat(addrs[8], 255, 190, 6, 0.0) == peers_mod.FULL and addrs[8] not in t
    assert t.heartbeat(addrs[0], 255, 190, 6, 5.0) == peers_mod.KNOWN
    gone = t.expire(10.5)  # silent for more than 10 s: all but the one that heartbeat at 5 s
    assert {p.addr for p in gone} == set(addrs[1:8]) and t.addresses() == (addrs[0],)
    assert t.heartbeat(addrs[8], 255, 190, 6, 10.5) == peers_mod.NEW
    assert t.stats == {"peers_joined": 9, "peers_expired": 7, "peers_refused": 1, "peers_evicted": 0}


def _msg(system, component):
    return types.SimpleNamespace(
        get_srcSystem=lambda: system, get_srcComponent=lambda: component, get_msgId=lambda: 0, get_msgbuf=lambda: b""
    )


def test_routing_table_is_capped_and_keeps_the_simulator_pinned():
    sim, gcs = (
        types.SimpleNamespace(gcs_side=False, send=lambda b: None),
        types.SimpleNamespace(gcs_side=True, send=lambda b: None),
    )
    r = Router(1, [sim, gcs], sim, lambda b: None)
    r.route(_msg(1, 25), gcs)  # a ground station claiming to be the simulator
    assert r.seen[(1, 25)] is sim
    for k in range(MAX_SEEN + 10):
        r.route(_msg(100 + k % 150, k // 150), gcs)
    assert len(r.seen) == MAX_SEEN + 1 and r.evicted == 10 and r.seen[(1, 25)] is sim
    assert (100, 0) not in r.seen and (100 + MAX_SEEN + 9, 0) in r.seen  # the oldest went first


def test_set_message_interval_floor_is_the_control_period():
    period = 1 / 250
    s = Streams(FLOOR_PERIODS * period)
    mid = mavlink2.MAVLINK_MSG_ID_ATTITUDE
    assert not s.clamps(0.975 * period * 1e6)  # what sitl-gcs asks for "the control rate"
    assert s.set_interval(mid, 0.975 * period * 1e6, 0.0)
    assert s.streams[mid].interval_s == pytest.approx(0.975 * period)
    assert s.clamps(1.0) and s.set_interval(mid, 1.0, 0.0)  # 1 us: clamped to the floor
    assert s.streams[mid].interval_s == pytest.approx(FLOOR_PERIODS * period)
    sent = 0
    for k in range(250):  # one second of control steps: one message per step at most
        if mid in s.due(k * period):
            s.sent(mid, k * period)
            sent += 1
    assert sent == 250
