"""Command-parameter fuzz over every command, and setpoint / upload fuzz, from a fixed seed.

Commands: every command the autopilot and the simulator implement, plus unknown ones, as
COMMAND_LONG and COMMAND_INT with parameters drawn from NaN, +-inf, +-1e30, 2^31, 2^63, -1, 0,
1, 21196 (the force magic), small integers and random values; one at a time from the genuine
ground station, 300 in ``make test``, 3000 under ``make faults``. What must hold: every command
gets exactly one final COMMAND_ACK from the component it was addressed to (MAV_CMD_INJECT_FAILURE
through the autopilot: IN_PROGRESS first, as it is relayed to the simulator); no STATUSTEXT carries an
exception's text; both processes keep running and answer afterwards. (The commands may fly,
land or disarm the vehicle: they come from the genuine station.)

Setpoints: in OFFBOARD, hovering at 3 m on a genuine 20 Hz stream, the genuine station sends
live setpoints that are invalid by construction (a used field NaN or infinite, beyond 10^7 m,
an unsupported frame), then an upload of the hover point in which every valid sample is
followed by an invalid one (5 km in 1 ms, NaN, a time not later than the last, beyond the
upload horizon). What must hold: the vehicle stays within 0.1 m of its hover point in
OFFBOARD; rejections come with a reason (STATUSTEXT).
"""

from __future__ import annotations

import math
import random
import time

from integration.harness import AUTOPILOT_COMP, MASK_POS_YAW, OFFBOARD_MODE, SIM_COMP, WaitTimeout
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.failures import MAV_CMD_INJECT_FAILURE
from sitl_common.sim_commands import SIM_COMMANDS

from .campaign import scaled

N_COMMANDS = scaled(300, 3000)
N_SETPOINTS = scaled(2000, 20000)
_SPECIAL = [math.nan, math.inf, -math.inf, 1e30, -1e30, 2.0**31, 2.0**63, -1.0, 0.0, 1.0, 21196.0]
EXCEPTION_WORDS = ("Traceback", "Error:", "Exception", "object has no attribute", "invalid literal", "NoneType")


def fuzz_param(rng: random.Random) -> float:
    r = rng.random()
    if r < 0.4:
        return rng.choice(_SPECIAL)
    if r < 0.7:
        return float(rng.randint(0, 300))
    return rng.uniform(-1e6, 1e6)


def autopilot_commands() -> list[int]:
    from autopilot.mavlink.commands import Commands

    class _Node:  # Commands only reads its table here
        pass

    return sorted(Commands(None, _Node()).table)


def test_command_parameter_fuzz(hover, figures):
    h = hover
    gcs = h.gcs
    rng = random.Random(420)
    commands = [(c, AUTOPILOT_COMP) for c in autopilot_commands()]
    commands += [(c, SIM_COMP) for c in sorted(SIM_COMMANDS | {MAV_CMD_INJECT_FAILURE})]  # also direct
    commands += [(c, AUTOPILOT_COMP) for c in (0, 1, 400 + 7, 31999, 65535)]  # unknown here
    texts0 = len(gcs.texts)
    acks0 = gcs.counts.get("COMMAND_ACK", 0)
    in_progress = []  # INJECT_FAILURE relayed to the simulator: IN_PROGRESS, then the final ACK
    gcs.observers.append(
        lambda m: (
            in_progress.append(m)
            if m.get_type() == "COMMAND_ACK" and m.result == mavlink2.MAV_RESULT_IN_PROGRESS
            else None
        )
    )
    missing = []
    t0 = time.time()
    for i in range(N_COMMANDS):
        cmd, comp = rng.choice(commands)
        p = [fuzz_param(rng) for _ in range(7)]
        if i % 2:
            x, y = (int(v) if math.isfinite(v) and abs(v) < 2**31 else 0 for v in p[4:6])
            gcs.mav.command_int_send(1, comp, 0, cmd, 0, 0, *p[:4], x, y, p[6])
        else:
            gcs.mav.command_long_send(1, comp, cmd, 0, *p)
        try:
            gcs.wait_for(
                "COMMAND_ACK",
                lambda m, c=cmd: m.command == c and m.result != mavlink2.MAV_RESULT_IN_PROGRESS,
                3.0,
                comp,
            )
        except WaitTimeout:
            missing.append((cmd, comp, p))
    gcs.drain(1.0)  # a second ACK for any of them would arrive now
    acks = gcs.counts.get("COMMAND_ACK", 0) - acks0 - len(in_progress)
    assert all(m.command == MAV_CMD_INJECT_FAILURE for m in in_progress), in_progress[:3]
    bad_texts = [t for _c, _s, t in gcs.texts[texts0:] if any(w in t for w in EXCEPTION_WORDS)]
    gcs.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 1.0, target_component=SIM_COMP)  # resume, if paused
    ack = gcs.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    fig = h.figures(t0, time.time(), after_s=0.0)
    figures.record(
        "command-parameter fuzz over every command",
        "exactly one final COMMAND_ACK each, no exception text, processes up and answering",
        commands=N_COMMANDS,
        without_ack=len(missing),
        acks=acks,
        exception_texts=len(bad_texts),
        **{k: v for k, v in fig.items() if k in ("hb_gap_max_s", "rss_growth_mb_autopilot", "rss_growth_mb_sim")},
    )
    h.rig.assert_alive()
    assert not missing, missing[:5]
    assert acks == N_COMMANDS
    assert not bad_texts, bad_texts[:5]
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED


def invalid_setpoint(rng: random.Random, hover: tuple) -> tuple:
    """(frame, x, y, z) of a live setpoint that is invalid by construction: a used position
    field not finite, absurdly far, or an unsupported frame."""
    x, y, z = hover
    kind = rng.randrange(3)
    frame = mavlink2.MAV_FRAME_LOCAL_NED
    if kind == 0:
        bad = rng.choice([math.nan, math.inf, -math.inf])
        x, y, z = [bad if rng.random() < 0.5 else v for v in (x, y, z)]
        if all(math.isfinite(v) for v in (x, y, z)):
            x = bad
    elif kind == 1:
        x = rng.choice([1e7, -1e9, 3.4e38])
    else:
        frame = rng.choice([0, 2, 5, 6, 10, 11, 200])
    return frame, x, y, z


def invalid_upload_sample(rng: random.Random, last_t_ms: int, hover: tuple) -> tuple:
    """(time_boot_ms, x, y, z) that an upload whose last sample is the hover point at
    ``last_t_ms`` must refuse: 5 km in 1 ms, not finite, not later than the last one, or beyond
    the upload horizon."""
    x, y, z = hover
    kind = rng.randrange(4)
    if kind == 0:
        return last_t_ms + 1, x + rng.choice((-5e3, 5e3)), y, z
    if kind == 1:
        return last_t_ms + 20, math.nan, y, z
    if kind == 2:
        return last_t_ms - rng.randint(0, 500), x + 1.0, y, z
    return last_t_ms + rng.randint(10**7, 2**31), x + 1.0, y, z


def test_setpoint_and_upload_fuzz(hover, figures):
    h = hover
    gcs = h.gcs
    hover_pt = h.monitor.hover_ned_m
    stream = gcs.every(0.05, lambda: gcs.setpoint_local(*hover_pt))
    gcs.drain(0.3)
    assert gcs.set_mode(6).result == mavlink2.MAV_RESULT_ACCEPTED
    gcs.wait_mode(OFFBOARD_MODE, timeout=10.0)
    gcs.drain(1.0)
    rng = random.Random(86)
    texts0 = len(gcs.texts)
    t0 = time.time()
    send = gcs.mav.set_position_target_local_ned_send
    # live setpoints, invalid by construction
    for i in range(N_SETPOINTS // 2):
        frame, x, y, z = invalid_setpoint(rng, hover_pt)
        send(0, 1, 1, frame, MASK_POS_YAW, x, y, z, 0, 0, 0, 0, 0, 0, 0.0, 0)
        if i % 50 == 49:
            gcs.recv(0.0)
    # an upload of the hover point (a sample every 20 ms), each valid sample followed by a fuzzed
    # invalid one
    t_ms = int(gcs.sim_time_s() * 1e3) + 200
    for i in range(N_SETPOINTS // 2):
        send(t_ms, 1, 1, mavlink2.MAV_FRAME_LOCAL_NED, MASK_POS_YAW, *hover_pt, 0, 0, 0, 0, 0, 0, 0.0, 0)
        t_bad, x, y, z = invalid_upload_sample(rng, t_ms, hover_pt)
        send(t_bad, 1, 1, mavlink2.MAV_FRAME_LOCAL_NED, MASK_POS_YAW, x, y, z, 0, 0, 0, 0, 0, 0, 0.0, 0)
        t_ms += 20
        if i % 50 == 49:
            gcs.recv(0.0)
    fig = h.figures(t0, time.time(), after_s=2.0)
    hb = gcs.wait_heartbeat()
    gcs.cancel(stream)
    reasons = len(gcs.texts) - texts0
    figures.record(
        "setpoint and upload fuzz (invalid by construction) in OFFBOARD",
        "hover within 0.1 m in OFFBOARD, rejections with a reason",
        setpoints=N_SETPOINTS,
        reason_texts=reasons,
        **fig,
    )
    h.rig.assert_alive()
    assert hb.custom_mode == OFFBOARD_MODE, hb
    assert fig["hold_err_max_m"] < 0.1, fig
    assert reasons > 0
