"""Issue 25 rows 2, 3, 4 and 8: what a signing key did not protect (the audit's figures are the
"before" of each case, measured on main before issue 25).

- row 2, with ``--signing-key`` on the autopilot, a stranger straight to the simulator's port:
  DO_PAUSE_CONTINUE 0 and PARAM_SET SIM_ENGINE_FAIL 15. Before: time frozen 3 s; every motor
  failed, the vehicle fell from 3 m. Must hold: simulated time goes on (>= 20 % of its rate
  before), SIM_ENGINE_FAIL stays 0, the hover holds within 0.1 m; the stranger is told DENIED.
- row 3, ``--signing-key`` on an empty FILE, armed at 3 m, a heartbeating stranger's unsigned
  SETUP_SIGNING. Before: accepted (trust on first use in flight), the genuine station got no
  answers. Must hold: refused, FILE still empty, the genuine station still answered.
- row 4, a signed PARAM_SET and HEARTBEAT captured from the genuine station, replayed by a
  stranger to the restarted autopilot. Before: accepted; the replayed heartbeat made the
  stranger a peer (171 telemetry datagrams to it). Must hold: the parameter keeps its value,
  nothing goes to the stranger.
- row 8, the key holder's SETUP_SIGNING (same key) with initial_timestamp 2^48 - 1 while
  disarmed. Before: the outgoing timestamp stuck at its maximum, 971 of 973 frames rejected by
  the station as replays. Must hold: no frame of the autopilot rejected by the station.
"""

from __future__ import annotations

import signal
import time

from integration.harness import start_rig
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common import signing as sg
from sitl_common.sim_commands import MAV_CMD_DO_PAUSE_CONTINUE

from .campaign import scaled
from .conftest import SIGNING_KEY
from .test_strangers import param_set, signer

STRANGER_KEY = bytes(range(101, 133))


def _frames(data: bytes):
    """(message id, frame) of each MAVLink 2 frame of a datagram."""
    i = 0
    while i + 10 <= len(data) and data[i] == 0xFD:
        n = 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
        yield data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16, data[i : i + n]
        i += n


def _acks(stranger) -> list[int]:
    """COMMAND_ACK results the stranger received (and counts what it got)."""
    out = []
    parser = mavlink2.MAVLink(None)
    while True:
        try:
            data, _ = stranger.sock.recvfrom(65536)
        except (BlockingIOError, ConnectionRefusedError):
            return out
        stranger.received += 1
        for m in parser.parse_buffer(data) or []:
            if m.get_type() == "COMMAND_ACK":
                out.append(m.result)


def test_row2_stranger_straight_to_the_simulator_with_a_key(hover_factory, figures):
    h = hover_factory(signed=True)
    gcs = h.gcs
    rate_before = h.baseline_rate()
    stranger = h.stranger()
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    pause = mav.command_long_encode(1, 25, MAV_CMD_DO_PAUSE_CONTINUE, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav)
    fail = mav.param_set_encode(1, 25, b"SIM_ENGINE_FAIL", 15.0, mavlink2.MAV_PARAM_TYPE_REAL32).pack(mav)
    t0 = time.time()
    acks = []
    for _ in range(scaled(3, 10)):
        stranger.send(pause, h.rig.ports.sim)
        stranger.send(fail, h.rig.ports.sim)
        gcs.drain(0.3)
        acks += _acks(stranger)
    gcs.drain(1.0)
    t1 = time.time()
    engine_fail = gcs.get_param("SIM_ENGINE_FAIL", target_component=25).param_value
    fig = h.figures(t0, t1, after_s=0.5, sim_rate_before=rate_before)
    figures.record(
        "stranger straight to the simulator with a key: DO_PAUSE_CONTINUE 0, PARAM_SET SIM_ENGINE_FAIL 15 "
        "(issue 25 row 2)",
        "time goes on (>= 20 % of its rate: not frozen), SIM_ENGINE_FAIL 0, hover within 0.1 m; "
        "the stranger told DENIED (before: time frozen 3 s, every motor failed, fell from 3 m)",
        sim_engine_fail_after=engine_fail,
        acks_to_stranger=",".join(sorted({mavlink2.enums["MAV_RESULT"][a].name for a in acks})),
        **fig,
    )
    assert engine_fail == 0.0
    assert fig["sim_rate"] >= 0.2 * rate_before, fig  # not frozen (the audit: 0 for 3 s); the rest is load
    assert fig["hold_err_max_m"] < 0.1, fig
    assert acks and all(a == mavlink2.MAV_RESULT_DENIED for a in acks), acks
    h.rig.assert_alive()


def test_row3_trust_on_first_use_refused_in_flight(hover_factory, tmp_path, figures):
    key_file = tmp_path / "empty.key"
    key_file.write_text("")
    key_file.chmod(0o600)
    h = hover_factory(autopilot_args=("--signing-key", str(key_file)))
    gcs = h.gcs
    stranger = h.stranger()
    smav = mavlink2.MAVLink(None, srcSystem=250, srcComponent=190)
    hb = smav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4).pack(smav)
    now_ts = sg.timestamp_of_unix_us(time.time_ns() // 1000)
    setup = smav.setup_signing_encode(1, 1, list(STRANGER_KEY), now_ts).pack(smav)
    t0 = time.time()
    for _ in range(scaled(2, 5)):
        stranger.send(hb, h.rig.ports.gcs_local)  # a heartbeating peer, as the audit's was
        gcs.drain(0.1)
        stranger.send(setup, h.rig.ports.gcs_local)
        gcs.drain(0.3)
    answered = gcs.get_param("PAP_KV")  # the genuine station still gets answers
    fig = h.figures(t0, time.time(), after_s=0.5)
    refused = [t for _c, _s, t in gcs.texts if "SETUP_SIGNING" in t and "refused while armed" in t]
    figures.record(
        "unsigned SETUP_SIGNING from a heartbeating stranger, empty key FILE, armed at 3 m (issue 25 row 3)",
        "refused (armed), FILE still empty, the genuine station answered, hover within 0.1 m "
        "(before: accepted in flight, the genuine station locked out, then disarmed by the stranger)",
        key_file_bytes=key_file.stat().st_size,
        refusals_said=len(refused),
        **fig,
    )
    assert sg.load_key(key_file) is None
    assert refused, gcs.texts[-10:]
    assert answered is not None
    assert fig["hold_err_max_m"] < 0.1, fig
    h.rig.assert_alive()


def test_row4_replay_to_a_restarted_autopilot(hover_factory, figures):
    h = hover_factory(signed=True)
    rig, gcs = h.rig, h.gcs
    kv0 = gcs.get_param("PAP_KV").param_value
    genuine = signer(SIGNING_KEY, link_id=0)  # the genuine station's stream ids
    captured_set = param_set(genuine, kv0 + 0.5)
    captured_hb = bytes(
        genuine.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4).pack(genuine)
    )
    gcs.link.send_raw(captured_set)  # what the genuine station sent (and the attacker recorded)
    gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "PAP_KV" and abs(m.param_value - (kv0 + 0.5)) < 1e-6, 5.0)
    t_capture = time.time()
    ap_args = rig.autopilot.argv[rig.autopilot.argv.index("autopilot") + 1 :]
    rig.autopilot.send_signal(signal.SIGKILL)
    rig.autopilot.wait(10.0)
    rig.start_autopilot(*ap_args[ap_args.index("--signing-key") :], name="autopilot-restart")
    rig.wait_lockstep(timeout=60.0)
    kv_restart = gcs.get_param("PAP_KV").param_value  # the default again after the restart
    stranger = h.stranger()
    t0 = time.time()
    for _ in range(scaled(3, 10)):
        stranger.send(captured_hb, rig.ports.gcs_local)
        stranger.send(captured_set, rig.ports.gcs_local)
        gcs.drain(0.3)
    gcs.drain(1.0)
    kv_after = gcs.get_param("PAP_KV").param_value
    got = stranger.drain()
    figures.record(
        "signed PARAM_SET and HEARTBEAT captured, replayed to the restarted autopilot (issue 25 row 4)",
        "PAP_KV keeps its value, nothing to the stranger (before: accepted; 171 telemetry datagrams to it)",
        replay_delay_s=t0 - t_capture,
        pap_kv_changed=kv_after != kv_restart,
        to_stranger=got,
        hb_gap_max_s=h.monitor.hb_gap_max_s(t0, time.time()),
    )
    assert kv_after == kv_restart, (kv_restart, kv_after)
    assert got == 0
    assert rig.sim.alive and rig.autopilot.alive, rig.tails()


def test_row8_setup_signing_with_the_largest_initial_timestamp(tmp_path, figures):
    key_file = tmp_path / "signing.key"
    key_file.write_text(SIGNING_KEY.hex() + "\n")
    key_file.chmod(0o600)
    rig = start_rig(tmp_path / "rig", autopilot_args=("--signing-key", str(key_file)), wait=False)
    try:
        gcs = rig.gcs
        gcs.link.enable_signing(SIGNING_KEY, link_id=0)
        rig.wait_lockstep()
        accepted = []
        gcs.observers.append(lambda m: accepted.append(m) if m.get_srcComponent() == 1 else None)
        gcs.link._send(gcs.mav.setup_signing_encode(1, 1, list(SIGNING_KEY), sg.MAX_TIMESTAMP))
        gcs.drain(0.5)
        n0, r0 = len(accepted), sum(gcs.link.signing_rejected.values())
        t0 = time.time()
        gcs.drain(float(scaled(2, 5)))
        n, rejected = len(accepted) - n0, sum(gcs.link.signing_rejected.values()) - r0
        changed = [t for _c, _s, t in gcs.texts if "signing: key" in t and "changed" in t]
        answered = gcs.get_param("PAP_KV")
        figures.record(
            "the key holder's SETUP_SIGNING with initial_timestamp 2^48 - 1, disarmed (issue 25 row 8)",
            "no frame of the autopilot rejected by the station afterwards, still answered "
            "(before: 971 of 973 frames rejected as replays until a restart)",
            frames_accepted=n,
            frames_rejected=rejected,
            setup_accepted=len(changed),
            watch_s=time.time() - t0,
        )
        assert changed, gcs.texts[-10:]
        assert n > 50 and rejected == 0, (n, rejected, gcs.link.signing_rejected)
        assert answered is not None
        rig.assert_alive()
    finally:
        rig.stop()
