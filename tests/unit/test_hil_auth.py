"""Issue 25, pure parts: the HIL pair's signing (:mod:`sitl_common.hil_auth`), the stream check's
"no new stream older than the start", strip / CRC helpers, the initial-timestamp clamp, trust on
first use only while disarmed, within the window and from a peer, the simulator's peer switch
with and without a pair secret (:class:`simulator.mavlink.link.SimLink` on a real loopback
socket, driven by hand), and one signing link id per tool process."""

from __future__ import annotations

import socket
import types

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.signing import GroundSigning
from gcs_tools.link.transport import process_link_id
from simulator.mavlink.link import PEER_SILENCE_S, SimLink
from sitl_common import signing as sg
from sitl_common.hil_auth import ENV_VAR, HIL_LINK_ID, HilAuth, load_pair_key

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))
NOW_US = 1_800_000_000_000_000
NOW_TS = sg.timestamp_of_unix_us(NOW_US)


def _frame(mav=None, msg=None) -> bytes:
    mav = mav or mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    msg = msg or mav.heartbeat_encode(18, 8, 0, 0, 4)
    return bytes(msg.pack(mav))


def test_sign_then_open_gives_back_the_same_unsigned_frames_and_refuses_everything_else():
    clock = [NOW_US]
    a, b = HilAuth(KEY, lambda: clock[0]), HilAuth(KEY, lambda: clock[0])
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    plain = _frame(mav) + _frame(mav, mav.named_value_float_encode(5, b"TRUE_MASS", 4.0))
    signed = a.sign(plain)
    assert len(signed) == len(plain) + 2 * sg.SIGNATURE_BLOCK and signed[-13] == HIL_LINK_ID
    assert b.open(signed) == plain and b.stats["hil_signed_ok"] == 2
    assert b.open(signed) == b"" and b.stats["hil_replay"] == 2  # the same frames again: replays
    assert b.open(plain) == b"" and b.stats["hil_unsigned"] == 2
    wrong = HilAuth(OTHER, lambda: clock[0]).sign(plain)
    assert b.open(wrong) == b"" and b.stats["hil_bad_signature"] == 2
    assert b.open(b"\x00garbage") == b"" and b.rejected == 7


def test_no_new_stream_older_than_the_start_a_capture_from_before_a_restart_is_refused():
    clock = [NOW_US]
    sender = HilAuth(KEY, lambda: clock[0])
    captured = sender.sign(_frame())
    clock[0] += 4_400_000  # the receiver (re)starts 4.4 s later
    restarted = HilAuth(KEY, lambda: clock[0])
    assert restarted.open(captured) == b"" and restarted.stats["hil_old_stream"] == 1
    assert restarted.open(sender.sign(_frame())) != b""  # the sender's fresh frames are taken
    v = sg.StreamVerifier(KEY, not_before_ts=NOW_TS)
    assert v.verify(captured, NOW_TS + 440_000) == sg.OK  # without the start rule: within 60 s, accepted


def test_strip_and_crc_helpers():
    plain = _frame()
    signed = sg.sign_frame(plain, KEY, 3, NOW_TS)
    assert sg.strip_signature(signed) == plain
    assert sg.frame_crc_ok(plain) and sg.frame_crc_ok(signed)
    bad = plain[:-1] + bytes([plain[-1] ^ 1])
    assert not sg.frame_crc_ok(bad) and not sg.frame_crc_ok(plain[:-1]) and not sg.frame_crc_ok(b"")
    with pytest.raises(ValueError):
        sg.strip_signature(plain)


def test_load_pair_key_from_a_file_or_the_environment(tmp_path):
    assert load_pair_key(None, {}) == (None, "none")
    assert load_pair_key(None, {ENV_VAR: " "}) == (None, "none")
    assert load_pair_key(None, {ENV_VAR: KEY.hex()}) == (KEY, f"${ENV_VAR}")
    sg.save_key(tmp_path / "k", OTHER)
    assert load_pair_key(str(tmp_path / "k"), {ENV_VAR: KEY.hex()}) == (OTHER, str(tmp_path / "k"))
    with pytest.raises(sg.KeyFileError, match="no HIL key"):
        load_pair_key(str(tmp_path / "missing"), {})
    with pytest.raises(sg.KeyFileError, match=ENV_VAR):
        load_pair_key(None, {ENV_VAR: "12"})


def test_initial_timestamp_is_clamped_and_the_outgoing_one_never_saturates(tmp_path):
    s = GroundSigning(tmp_path / "k", lambda: NOW_US, key=KEY)
    msg = mavlink2.MAVLink_setup_signing_message(1, 1, list(KEY), sg.MAX_TIMESTAMP)
    ok, _ = s.setup(msg, signed=True, armed=False)
    assert ok
    ts = sg.frame_timestamp(s.sign(_frame(), 0))
    assert ts <= NOW_TS + int(sg.INITIAL_TIMESTAMP_AHEAD_S * sg.TICKS_PER_S) + 1 < sg.MAX_TIMESTAMP
    assert sg.clamp_initial_timestamp(NOW_TS - 5, NOW_TS) == NOW_TS - 5  # behind: followed (never below ours)


def _setup(key=KEY, ts=NOW_TS):
    return mavlink2.MAVLink_setup_signing_message(1, 1, list(key), ts)


def test_trust_on_first_use_only_disarmed_from_a_peer_within_the_window(tmp_path):
    s = GroundSigning(tmp_path / "k", lambda: NOW_US, tofu_until_s=100.0)
    ok, text = s.setup(_setup(), signed=False, armed=True, from_peer=True, wall_s=10.0)
    assert not ok and "armed" in text and not s.active
    ok, text = s.setup(_setup(), signed=False, armed=False, from_peer=False, wall_s=10.0)
    assert not ok and "heartbeat" in text and not s.active
    ok, text = s.setup(_setup(), signed=False, armed=False, from_peer=True, wall_s=100.5)
    assert not ok and "window" in text and not s.active
    assert sg.load_key(tmp_path / "k") is None
    ok, text = s.setup(_setup(), signed=False, armed=False, from_peer=True, wall_s=99.0)
    assert ok and "trust on first use" in text and sg.load_key(tmp_path / "k") == KEY
    assert all(len(t) <= 50 for t in (text,))  # one STATUSTEXT


def test_each_tool_process_signs_as_its_own_stream():
    assert 1 <= process_link_id() <= 255


# ---------------------------------------------------------------------- the simulator's peer switch
class _Session:
    params = {}
    t_s = 0.0
    paused = False
    messages: list = []


@pytest.fixture
def sim_pair():
    """A SimLink on a loopback port and two would-be autopilots' sockets."""
    made = []

    def make(auth: HilAuth | None):
        link = SimLink.bind("127.0.0.1", 0, types.SimpleNamespace(**vars(_Session)), auth=auth)
        socks = []
        for _ in range(2):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        made.append((link, socks))
        return link, socks

    yield make
    for link, socks in made:
        link.close()
        for s in socks:
            s.close()


def _hb(auth: HilAuth | None) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = bytes(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav))
    return frame if auth is None else auth.sign(frame)


def _poll(link, now_s: float) -> None:
    for _ in range(5):
        link.receive(0.05, now_s)


def test_with_a_pair_secret_only_a_signed_heartbeat_adopts_and_replays_do_not(sim_pair, capsys):
    clock = [NOW_US]
    link, (genuine, stranger) = sim_pair(HilAuth(KEY, lambda: clock[0]))
    ap = HilAuth(KEY, lambda: clock[0])
    stranger.sendto(_hb(None), link.address)
    _poll(link, 0.0)
    assert link.hil_peer is None and link.stats["peer_refused"] == 1
    assert "HIL peer refused" in capsys.readouterr().err  # a key mismatch is said, not only counted
    signed = _hb(ap)
    genuine.sendto(signed, link.address)
    _poll(link, 0.1)
    assert link.hil_peer == genuine.getsockname()
    stranger.sendto(signed, link.address)  # the genuine heartbeat replayed, after a long silence
    stranger.sendto(_hb(HilAuth(OTHER, lambda: clock[0])), link.address)  # signed with another key
    _poll(link, 0.1 + 10 * PEER_SILENCE_S)
    assert link.hil_peer == genuine.getsockname() and link.stats["peer_switches"] == 0


def test_without_a_secret_the_displaced_autopilot_reclaims_at_its_first_heartbeat(sim_pair):
    link, (genuine, stranger) = sim_pair(None)
    genuine.sendto(_hb(None), link.address)
    _poll(link, 0.0)
    assert link.hil_peer == genuine.getsockname()
    stranger.sendto(_hb(None), link.address)  # the autopilot silent: the stranger takes over
    _poll(link, 2 * PEER_SILENCE_S)
    assert link.hil_peer == stranger.getsockname()
    stranger.setblocking(False)
    texts = []
    while True:
        try:
            data = stranger.recv(65536)
        except BlockingIOError:
            break
        texts += [m.text for m in mavlink2.MAVLink(None).parse_buffer(data) or [] if m.get_type() == "STATUSTEXT"]
    assert any("HIL peer now" in t for t in texts), texts  # the switch is said
    genuine.sendto(_hb(None), link.address)  # it speaks again while the stranger is still talking
    _poll(link, 2 * PEER_SILENCE_S + 0.1)
    assert link.hil_peer == genuine.getsockname() and link.stats["peer_switches"] == 2
    stranger.sendto(_hb(None), link.address)  # the stranger may not reclaim in turn
    _poll(link, 2 * PEER_SILENCE_S + 0.2)
    assert link.hil_peer == genuine.getsockname()
