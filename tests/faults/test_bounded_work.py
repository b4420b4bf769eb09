"""Bounded work and one handler per target, while the vehicle hovers at 3 m in HOLD (issue 25,
rows 5, 6 and 7 of the audit), no signing key.

- PARAM_REQUEST_LIST from 48 rotating source ports at ~2000 per second (``make faults``: 12,000
  in 6 s, as the audit): lockstep keeps >= 40 % of its rate before (25 % reduced), the autopilot's memory does
  not grow, no PARAM_VALUE still leaves for the strangers 2 s after the flood (the lists are
  cursors, at most 2 per link, one start per sender per second), and the genuine station's own
  list then arrives whole.
- COMMAND_LONG to every (system, component) of {0, 1, 7} x {0, 1, 25, 190}, three commands that
  change nothing while hovering (ARM when armed, INJECT_FAILURE "gyro ok", REQUEST_MESSAGE): one
  final COMMAND_ACK (an IN_PROGRESS before it, as the relayed injection sends, is not one)
  exactly where a handler exists (the autopilot for (0|1, 0|1), the simulator for (0|1, 25))
  from that component, none elsewhere, and a failure injected at most once. Each command is
  followed by a sentinel to each component, so "none" is judged on the sentinels' answers, not
  on a wall-time wait.
- 7 strangers heartbeating as ground stations fill the GCS link's peer table with the genuine
  station (8); a new tool (``gcs_tools.link.open_autopilot``, as ``sitl-gcs param get``) still
  connects and reads a parameter: without a key the table makes room by age (never the default
  destination's slot).
"""

from __future__ import annotations

import threading
import time

from integration.harness import HOLD_MODE
from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.link import open_autopilot
from sitl_common import failures as F

from .campaign import scaled

FLOOD_S = scaled(2, 6)
LIST_RATE_HZ = 2000.0
N_PORTS = 48
RATE_SHARE = scaled(25, 40) / 100  # issue 25's target (40 %) at full size; reduced: noisier, 25 %


def _encoder(system: int = 255, component: int = 190) -> mavlink2.MAVLink:
    return mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)


def _still_holding(h) -> None:
    h.rig.assert_alive()
    hb = h.gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, hb


def _whole_list(gcs, timeout_s: float = 15.0) -> tuple[int, int]:
    """(indices received, param_count) of the autopilot's list asked for by the genuine station."""
    gcs.mav.param_request_list_send(1, 1)
    seen: set[int] = set()
    count = -1
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and len(seen) != count:
        m = gcs.recv(0.2)
        if m is not None and m.get_type() == "PARAM_VALUE" and m.get_srcComponent() == 1:
            seen.add(m.param_index)
            count = m.param_count
    return len(seen), count


def test_param_list_flood_from_rotating_ports(hover, figures):
    h = hover
    mav = _encoder()
    request = bytes(mav.param_request_list_encode(1, 1).pack(mav))
    strangers = [h.stranger() for _ in range(N_PORTS)]
    port = h.port("gcs")
    rate0 = h.baseline_rate()
    t0 = time.time()
    sent = 0
    while (now := time.time()) - t0 < FLOOD_S:
        if sent >= (now - t0) * LIST_RATE_HZ:  # paced as the audit's (12,000 in 6 s)
            time.sleep(0.0005)
            continue
        strangers[sent % N_PORTS].send(request, port)
        sent += 1
        if sent % 200 == 0:
            h.tick()
    t1 = time.time()
    fig = h.figures(t0, t1, after_s=2.0, sim_rate_before=rate0)  # drains the strangers too
    h.gcs.drain(1.0)
    late = sum(s.drain() for s in strangers)  # PARAM_VALUEs 2-3 s after the flood ended
    got, count = _whole_list(h.gcs)
    figures.record(
        "PARAM_REQUEST_LIST from 48 rotating ports",
        f"lockstep >= {RATE_SHARE:.0%} of its rate, nothing still sent 2 s after, the genuine list whole, in HOLD",
        requests=sent,
        rate_share=fig["sim_rate"] / rate0 if rate0 else 0.0,
        late_datagrams=late,
        genuine_list=f"{got}/{count}",
        **fig,
    )
    _still_holding(h)
    assert fig["sim_rate"] >= RATE_SHARE * rate0, fig
    assert late == 0
    assert got == count > 0
    assert fig["rss_growth_mb_autopilot"] < 5.0, fig


TARGET_SYSTEMS = (0, 1, 7)
TARGET_COMPONENTS = (0, 1, 25, 190)
COMMANDS = {  # name -> (command, param1..7): nothing changes while hovering armed in HOLD
    "ARM (armed already)": (mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0, 0, 0, 0, 0, 0)),
    "INJECT_FAILURE gyro ok": (F.MAV_CMD_INJECT_FAILURE, (0, F.TYPE_OK, 0, 0, 0, 0, 0)),
    "REQUEST_MESSAGE AUTOPILOT_VERSION": (mavlink2.MAV_CMD_REQUEST_MESSAGE, (148, 0, 0, 0, 0, 0, 0)),
}
SENTINEL_AP = mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES  # to (1, 1): ACK from component 1
SENTINEL_SIM = 31999  # to (1, 25): UNSUPPORTED from component 25


def expected_handler(tsys: int, tcomp: int) -> int | None:
    """The component that must answer a command to (tsys, tcomp) in system 1, or None."""
    if tsys not in (0, 1):
        return None
    return {0: 1, 1: 1, 25: 25}.get(tcomp)


def _round(gcs, command: int, params, tsys: int, tcomp: int) -> tuple[list, int]:
    """Send one command, then a sentinel to each component; returns (the command's ACKs as source
    components, "failure injected" texts of the simulator) seen before both sentinels' ACKs."""
    texts0 = len(gcs.texts)
    gcs.mav.command_long_send(tsys, tcomp, command, 0, *params)
    gcs.mav.command_long_send(1, 1, SENTINEL_AP, 0, 1, 0, 0, 0, 0, 0, 0)
    gcs.mav.command_long_send(1, 25, SENTINEL_SIM, 0, 0, 0, 0, 0, 0, 0, 0)
    acks: list[int] = []
    pending = {SENTINEL_AP, SENTINEL_SIM}
    deadline = time.monotonic() + 10.0
    while pending and time.monotonic() < deadline:
        m = gcs.recv(0.2)
        if m is None or m.get_type() != "COMMAND_ACK" or m.target_system != 255:
            continue
        if m.command in pending:
            pending.discard(m.command)
        elif m.command == command and m.result != mavlink2.MAV_RESULT_IN_PROGRESS:  # final ACKs only
            acks.append(m.get_srcComponent())
    assert not pending, f"sentinels unanswered: {pending}"
    injected = sum(1 for c, _s, t in gcs.texts[texts0:] if c == 25 and "failure injected" in t)
    return acks, injected


def test_every_target_has_at_most_one_handler(hover, figures):
    h = hover
    wrong = []
    rounds = 0
    max_injected = 0
    for name, (command, params) in COMMANDS.items():
        for tsys in TARGET_SYSTEMS:
            for tcomp in TARGET_COMPONENTS:
                acks, injected = _round(h.gcs, command, params, tsys, tcomp)
                rounds += 1
                max_injected = max(max_injected, injected)
                want = expected_handler(tsys, tcomp)
                if acks != ([] if want is None else [want]):
                    wrong.append(f"{name} to ({tsys}, {tcomp}): ACKs from {acks}, expected {want}")
    figures.record(
        "COMMAND_LONG to every (system, component)",
        "one COMMAND_ACK from the one handler (none where there is none), a failure applied at most once",
        commands=rounds,
        wrong=len(wrong),
        failure_applied_max=max_injected,
    )
    _still_holding(h)
    assert not wrong, wrong
    assert max_injected <= 1


N_STRANGERS = 7


def test_a_full_peer_table_without_a_key_admits_a_new_tool(hover, figures):
    h = hover
    port = h.port("gcs")
    strangers = [h.stranger() for _ in range(N_STRANGERS)]
    beats = []
    for i, _s in enumerate(strangers):
        mav = _encoder(200 + i, 190)
        beats.append(
            bytes(mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4).pack(mav))
        )
    stop = threading.Event()

    def heartbeat_strangers() -> None:  # 1 Hz each, as ground stations do, until the case ends
        while not stop.is_set():
            for s, beat in zip(strangers, beats):
                s.send(beat, port)
                s.drain()
            stop.wait(1.0)

    beater = threading.Thread(target=heartbeat_strangers, daemon=True)
    beater.start()
    try:
        h.gcs.drain(2.5)  # every stranger a peer: 8 with the genuine station
        t0 = time.monotonic()
        tool = open_autopilot(f"udpout:127.0.0.1:{port}", timeout_s=12.0)
        try:
            tool_port = tool.conn.port.getsockname()[1]
            value = tool.param_get("PAP_KV")
        finally:
            tool.close()
        connect_s = time.monotonic() - t0
        to_strangers = sum(s.received for s in strangers)
    finally:
        stop.set()
        beater.join(5.0)
    _still_holding(h)
    h.gcs.drain(0.5)
    texts = [t for c, _s, t in h.gcs.texts if c == 1]
    displaced = sum(1 for t in texts if "displaced" in t)
    admitted = any("new peer" in t and t.endswith(f":{tool_port}") for t in texts)
    refused = sum(1 for t in texts if "refused" in t and t.endswith(f":{tool_port}"))
    figures.record(
        "7 heartbeating strangers fill the peer table (no key); a new tool connects",
        "the new tool is admitted as a peer (room made by age) and reads a parameter; HOLD kept",
        connect_and_read_s=connect_s,
        tool_admitted=admitted,
        tool_refused_texts=refused,
        peers_displaced=displaced,
        datagrams_to_strangers=to_strangers,
    )
    assert value == h.gcs.get_param("PAP_KV").param_value
    assert to_strangers > 0  # they were peers (the table was full)
    assert admitted and refused == 0 and displaced >= 1, texts[-12:]
