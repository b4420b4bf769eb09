"""Bad input and floods leave both processes up, answering, in lockstep, and the vehicle holding.

Input: random bytes, truncated frames, corrupted payloads (CRC mismatch), wrong CRC bytes, a
wrong length byte, an unknown message id, a signed-flag frame without signature, a 60 kB
datagram, NaN / out-of-range setpoints and parameters; 10^4 of them to the autopilot's GCS port
and 10^4 to the simulator's port while the vehicle hovers in HOLD.

Criteria: both processes keep running; the autopilot still answers PARAM_REQUEST_READ and
COMMAND_LONG; simulated time keeps advancing; lockstep holds exactly (every exchange of the
simulator gets one control step, no control period skipped: SYS_STATUS errors_count2 = 0); the
malformed input was seen and counted (SYS_STATUS errors_comm > 0) and changed nothing: the
vehicle stays within 0.1 m of its hold point, still in HOLD.
"""

from __future__ import annotations

import math
import random
import re
import socket
import struct

from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, HOLD_MODE, HOST, MASK_POS_YAW, SIM_COMP
from .test_flight import take_off

FLOOD_N = 10_000


def bad_datagrams(rng: random.Random, src_component: int = 190) -> list[bytes]:
    """One of each kind of bad input (all MAVLink 2 unless said otherwise)."""
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=src_component)
    good = bytes(mav.param_request_read_encode(1, AUTOPILOT_COMP, b"PAP_KV", -1).pack(mav))
    hb = bytes(mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4).pack(mav))
    corrupted = bytearray(good)
    corrupted[12] ^= 0x5A  # payload byte: CRC no longer matches
    wrong_crc = bytearray(good)
    wrong_crc[-1] ^= 0xFF
    wrong_len = bytearray(hb)
    wrong_len[1] = 200  # claims 200 payload bytes
    unknown = bytes([0xFD, 4, 0, 0, 7, 255, src_component]) + struct.pack("<I", 0x3ABCD)[:3] + b"\1\2\3\4\0\0"
    signed_flag = bytearray(hb)
    signed_flag[2] = 0x01  # incompat flag 'signed' but no signature follows
    nan_setpoint = bytes(
        mav.set_position_target_local_ned_encode(
            0,
            1,
            AUTOPILOT_COMP,
            mavlink2.MAV_FRAME_LOCAL_NED,
            MASK_POS_YAW,
            math.nan,
            0.0,
            -2.0,
            0,
            0,
            0,
            0,
            0,
            0,
            0.0,
            0.0,
        ).pack(mav)
    )
    far_setpoint = bytes(
        mav.set_position_target_local_ned_encode(
            0, 1, AUTOPILOT_COMP, 99, MASK_POS_YAW, 1e9, 0.0, -2.0, 0, 0, 0, 0, 0, 0, 0.0, 0.0
        ).pack(mav)
    )
    nan_param = bytes(
        mav.param_set_encode(1, AUTOPILOT_COMP, b"PAP_KV", math.nan, mavlink2.MAV_PARAM_TYPE_REAL32).pack(mav)
    )
    nan_sim_param = bytes(
        mav.param_set_encode(1, SIM_COMP, b"SIM_MASS", math.nan, mavlink2.MAV_PARAM_TYPE_REAL32).pack(mav)
    )
    return [
        rng.randbytes(rng.randint(1, 300)),
        b"\xfd" + rng.randbytes(40),  # a plausible start byte, then noise
        b"\xfe" + rng.randbytes(20),  # MAVLink 1 start byte, then noise
        good[: rng.randint(1, len(good) - 1)],  # truncated
        bytes(corrupted),
        bytes(wrong_crc),
        bytes(wrong_len),
        unknown,
        bytes(signed_flag),
        good + good[:7],  # a whole frame followed by a truncated one
        nan_setpoint,
        far_setpoint,
        nan_param,
        nan_sim_param,
        rng.randbytes(60_000),
    ]


def flood(sock: socket.socket, addr, rng: random.Random, kinds: list[bytes], n: int, gcs=None) -> int:
    sent = 0
    for i in range(n):
        data = kinds[i % len(kinds)] if i % 3 else rng.randbytes(rng.randint(1, 280))
        try:
            sock.sendto(data, addr)
            sent += 1
        except OSError:  # a full send buffer: the flood is best effort
            pass
        if gcs is not None and i % 500 == 499:
            gcs.recv(0.0)  # keep our own side drained
    return sent


def hover_check(gcs, hold_point, sim_s: float) -> None:
    for m in gcs.collect_positions(sim_s, timeout=60.0):
        assert math.dist((m.x, m.y, m.z), hold_point) < 0.1, m


def test_flood_of_bad_input_changes_nothing(rig):
    gcs = rig.gcs
    settled = take_off(gcs, 2.0, settle_s=8.0)
    hold_point = (settled.x, settled.y, settled.z)
    kv_before = gcs.get_param("PAP_KV").param_value
    mass_before = gcs.get_param("SIM_MASS", SIM_COMP).param_value
    t_before = gcs.sim_time_s()
    rng = random.Random(1234)

    # 10^4 to the autopilot's GCS port, from the GCS's own address (a noisy link, not a new peer).
    sock = gcs.conn.port
    ap_addr = (HOST, rig.ports.gcs_local)
    flood(sock, ap_addr, rng, bad_datagrams(rng), FLOOD_N, gcs)
    # 10^4 to the simulator's port from a stranger (a client, never the HIL peer).
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        stranger.bind((HOST, 0))
        flood(stranger, (HOST, rig.ports.sim), rng, bad_datagrams(rng, src_component=191), FLOOD_N, gcs)
    finally:
        stranger.close()

    # Still answering, still in lockstep, nothing changed.
    rig.assert_alive()
    assert gcs.get_param("PAP_KV").param_value == kv_before
    assert gcs.get_param("SIM_MASS", SIM_COMP).param_value == mass_before
    ack = gcs.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    t_after = gcs.wait_sim_time(t_before + 2.0, timeout=60.0).time_boot_ms * 1e-3
    hover_check(gcs, hold_point, 3.0)
    hb = gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    status = gcs.wait_for("SYS_STATUS", None, 10.0, AUTOPILOT_COMP)
    assert status.errors_count2 == 0, "control periods skipped (overruns)"
    assert status.errors_comm > 0, "the malformed datagrams were not counted: did the flood arrive?"
    assert gcs.sim_time_s() > t_after
    rig.assert_alive()

    rig.stop()
    sim_err, ap_err = rig.sim.stderr_text(), rig.autopilot.stderr_text()
    exchanges = int(re.search(r"(\d+) exchanges", sim_err).group(1))
    steps = int(re.search(r"(\d+) control steps", ap_err).group(1))
    assert abs(exchanges - steps) <= 1, (exchanges, steps)
    assert int(re.search(r"(\d+) dropped datagrams", sim_err).group(1)) > 0
    assert "Traceback" not in sim_err + ap_err


def test_nan_setpoints_in_offboard_are_rejected_and_the_vehicle_keeps_its_target(rig):
    gcs = rig.gcs
    take_off(gcs, 2.0, settle_s=2.0)
    target = (1.0, 1.0, -2.0)
    stream = gcs.every(0.05, lambda: gcs.setpoint_local(*target))
    gcs.drain(0.3)
    assert gcs.set_mode(6).result == mavlink2.MAV_RESULT_ACCEPTED
    n_texts = len(gcs.texts)
    bad = gcs.every(0.05, lambda: gcs.setpoint_local(math.nan, math.inf, -2.0))
    near = gcs.wait_for("LOCAL_POSITION_NED", lambda m: math.dist((m.x, m.y, m.z), target) < 0.1, 60.0, AUTOPILOT_COMP)
    gcs.wait_sim_time(near.time_boot_ms * 1e-3 + 3.0)
    hover_check(gcs, target, 2.0)
    gcs.cancel(bad)
    gcs.cancel(stream)
    assert any("not finite" in t for _, _, t in gcs.texts[n_texts:]), gcs.texts[n_texts:]
    rig.assert_alive()


def test_garbage_from_a_stranger_does_not_steal_the_gcs_link(rig):
    """The GCS link answers whoever wrote last: a datagram that holds no valid MAVLink message
    must not make a stranger the peer (the real GCS would lose its telemetry and answers)."""
    gcs = rig.gcs
    gcs.heartbeats = False  # the GCS stays silent, so it cannot take the link back by writing
    gcs.drain(0.2)
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        stranger.bind((HOST, 0))
        stranger.setblocking(False)
        rng = random.Random(7)
        for _ in range(20):
            stranger.sendto(rng.randbytes(64), (HOST, rig.ports.gcs_local))
        # Our telemetry keeps coming for 1 s of wall time ...
        before = gcs.counts.get("LOCAL_POSITION_NED", 0)
        gcs.drain(1.0)
        got_gcs = gcs.counts.get("LOCAL_POSITION_NED", 0) - before
        # ... and the stranger gets nothing.
        got_stranger = 0
        while True:
            try:
                stranger.recvfrom(65536)
                got_stranger += 1
            except BlockingIOError:
                break
    finally:
        stranger.close()
        gcs.heartbeats = True
    assert got_stranger == 0, f"the autopilot sent {got_stranger} datagrams to a sender of garbage"
    assert got_gcs > 10
