"""Field fuzz of the messages the ground links take since issue 14: MANUAL_CONTROL, the mission
protocol (MISSION_COUNT, MISSION_ITEM_INT, MISSION_ITEM, MISSION_REQUEST_LIST,
MISSION_REQUEST_INT, MISSION_REQUEST, MISSION_CLEAR_ALL, MISSION_SET_CURRENT, MISSION_ACK),
BATTERY_STATUS and SET_MODE, every field drawn from its type's extremes, NaN, +-inf and random
values (targets mostly the vehicle, so that the handlers run), from a fixed seed.

- From a stranger, unsigned, to a signed vehicle's GCS and API links, with BATTERY_STATUS also
  to the autopilot's HIL port: nothing may change (hover within 0.1 m, HOLD, armed, no mission,
  the battery reading the simulator's) and the stranger gets nothing back.
- From the genuine ground station of an open vehicle (a peer, so the handlers see every
  message): the processes stay up, keep heartbeating and answer; no STATUSTEXT carries an
  exception's text. (The messages may change the mode: they come from the station.)
"""

from __future__ import annotations

import math
import random
import time

from integration.harness import AUTOPILOT_COMP, HOLD_MODE
from pymavlink.dialects.v20 import common as mavlink2

from .campaign import scaled
from .test_fuzz_commands import EXCEPTION_WORDS

N_MESSAGES = scaled(600, 10000)
MESSAGES = (
    mavlink2.MAVLink_manual_control_message,
    mavlink2.MAVLink_mission_count_message,
    mavlink2.MAVLink_mission_item_int_message,
    mavlink2.MAVLink_mission_item_message,
    mavlink2.MAVLink_mission_request_list_message,
    mavlink2.MAVLink_mission_request_int_message,
    mavlink2.MAVLink_mission_request_message,
    mavlink2.MAVLink_mission_clear_all_message,
    mavlink2.MAVLink_mission_set_current_message,
    mavlink2.MAVLink_mission_ack_message,
    mavlink2.MAVLink_battery_status_message,
    mavlink2.MAVLink_set_mode_message,
)
_INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
}
_FLOATS = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 0.0, -1.0, 1.0)


def _value(rng: random.Random, ftype: str):
    if ftype == "char":
        return bytes(rng.randrange(256) for _ in range(rng.randrange(8)))
    if ftype in ("float", "double"):
        return rng.choice(_FLOATS) if rng.random() < 0.5 else rng.uniform(-1e4, 1e4)
    lo, hi = _INT_RANGES[ftype]
    r = rng.random()
    if r < 0.4:
        return rng.choice((lo, hi, 0, 1))
    return rng.randint(0, min(hi, 2000)) if r < 0.8 else rng.randint(lo, hi)


def fuzzed(rng: random.Random, cls):
    """One message of ``cls`` with every field fuzzed (targets the vehicle 9 times in 10)."""
    values = []
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))  # in wire order, not fieldnames
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes):
        n = lengths[name]
        if name in ("target_system", "target_component") and rng.random() < 0.9:
            values.append(1)
        elif n and ftype != "char":
            values.append([_value(rng, ftype) for _ in range(n)])
        else:
            values.append(_value(rng, ftype))
    return cls(*values)


def messages(seed: int, n: int):
    rng = random.Random(seed)
    for _ in range(n):
        yield fuzzed(rng, rng.choice(MESSAGES))


def _mission_count(gcs) -> int:
    gcs.mav.mission_request_list_send(1, AUTOPILOT_COMP, mavlink2.MAV_MISSION_TYPE_MISSION)
    return gcs.wait_for("MISSION_COUNT", timeout=5.0).count


def test_strangers_fuzzed_messages_change_nothing_on_a_signed_vehicle(hover_factory, figures):
    h = hover_factory(signed=True)
    gcs = h.gcs
    stranger = h.stranger()
    mav = mavlink2.MAVLink(None, srcSystem=42, srcComponent=190)
    ports = (h.port("gcs"), h.port("api"))
    hil = h.autopilot_hil_port()
    battery0 = gcs.wait_for("BATTERY_STATUS", timeout=10.0, src_component=AUTOPILOT_COMP)
    t0 = time.time()
    for i, msg in enumerate(messages(1414, N_MESSAGES)):
        data = msg.pack(mav)
        for port in ports:
            stranger.send(data, port)
        if msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS:
            stranger.send(data, hil)
        if i % 20 == 19:
            h.tick()
            time.sleep(0.002)
    fig = h.figures(t0, time.time(), after_s=1.5)
    hb = gcs.wait_heartbeat()
    battery = gcs.wait_for("BATTERY_STATUS", timeout=10.0, src_component=AUTOPILOT_COMP)
    missions = _mission_count(gcs)
    figures.record(
        "fuzzed MANUAL_CONTROL / mission / BATTERY_STATUS / SET_MODE from a stranger, signing key",
        "nothing changes (HOLD, armed, within 0.1 m, no mission, the simulator's battery); nothing back",
        messages=N_MESSAGES,
        missions_after=missions,
        **fig,
    )
    h.rig.assert_alive()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, hb
    assert fig["hold_err_max_m"] < 0.1, fig
    assert fig["to_stranger"] == 0, fig
    assert missions == 0
    # the reading is still the simulator's pack draining, not a stranger's numbers
    assert 0 < battery.battery_remaining <= battery0.battery_remaining <= 100, (battery0, battery)
    assert battery.voltages[0] < 65535 and battery.current_battery >= 0, battery


def test_genuine_stations_fuzzed_messages_keep_both_processes_answering(hover, figures):
    h = hover
    gcs = h.gcs
    texts0 = len(gcs.texts)
    t0 = time.time()
    for i, msg in enumerate(messages(2718, N_MESSAGES)):
        gcs.mav.send(msg)
        if i % 20 == 19:
            h.tick()
            time.sleep(0.002)
    fig = h.figures(t0, time.time(), after_s=1.5)
    bad_texts = [t for _c, _s, t in gcs.texts[texts0:] if any(w in t for w in EXCEPTION_WORDS)]
    ack = gcs.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    missions = _mission_count(gcs)  # the mission protocol still answers
    figures.record(
        "fuzzed MANUAL_CONTROL / mission / BATTERY_STATUS / SET_MODE from the genuine station, no key",
        "alive, heartbeat gap < 2 s, answering, no exception text",
        messages=N_MESSAGES,
        exception_texts=len(bad_texts),
        **{k: v for k, v in fig.items() if k in ("hb_gap_max_s", "rss_growth_mb_autopilot", "rss_growth_mb_sim")},
    )
    h.rig.assert_alive()
    assert fig["hb_gap_max_s"] < 2.0, fig
    assert bad_texts == [], bad_texts[:5]
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    assert missions >= 0
