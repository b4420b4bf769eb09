"""Real traffic to mutate, recorded from the real processes.

- ground side: the autopilot's .tlog of a routine session (arm, takeoff, parameters, message
  requests and intervals, PING, OFFBOARD setpoints, mode changes, land): what a ground station
  sends (``gcs``) and what the autopilot sends (``autopilot``);
- HIL side: a real ``sitl-sim`` driven by this test as its autopilot (HEARTBEAT as component 1,
  one HIL_ACTUATOR_CONTROLS per exchange packed with the project's codec): what the simulator
  sends (``sim``: ODOMETRY + HIL_SENSOR datagrams, heartbeats, truth) and what an autopilot
  answers (``actuators``).
"""

from __future__ import annotations

import math
import socket
import time
from pathlib import Path

from integration.harness import HOLD_MODE, MASK_POS_YAW, Proc, sim_argv, start_rig
from integration.test_flight import take_off
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil import FLAG_LOCKSTEP, FLAG_ROTOR_SPEEDS, MSGID_HIL_SENSOR, codecs
from sitl_common.hil_codec import split_frames

from .campaign import HOST

HIL_EXCHANGES = 300


def _tlog_frames(path: Path) -> list[bytes]:
    data = path.read_bytes()
    out, i = [], 0
    while i + 8 < len(data) and data[i + 8] == 0xFD:
        n = 12 + data[i + 9] + (13 if data[i + 10] & 1 else 0)
        out.append(data[i + 8 : i + 8 + n])
        i += 8 + n
    return out


def ground_corpus(log_dir: Path) -> dict[str, list[bytes]]:
    rig = start_rig(log_dir)
    try:
        gcs = rig.gcs
        take_off(gcs, 2.0, settle_s=1.0)
        gcs.get_param("PAP_KV")
        gcs.set_param("PAP_KV", gcs.get_param("PAP_KV").param_value)
        gcs.get_param("SIM_MASS", 25)
        gcs.mav.param_request_list_send(1, 1)
        gcs.drain(0.5)
        gcs.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
        gcs.command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 32.0, 100_000.0)
        gcs.mav.ping_send(int(time.time() * 1e6), 0, 0, 0)
        gcs.mav.timesync_send(0, int(time.monotonic_ns()))
        stream = gcs.every(0.05, lambda: gcs.setpoint_local(0.5, 0.0, -2.0, type_mask=MASK_POS_YAW))
        gcs.drain(0.3)
        gcs.set_mode(6)
        gcs.drain(1.0)
        gcs.mav.set_position_target_local_ned_send(
            int(gcs.sim_time_s() * 1e3) + 5000, 1, 1, 1, MASK_POS_YAW, 0.5, 0.5, -2.0, 0, 0, 0, 0, 0, 0, math.nan, 0
        )  # an upload sample (future time_boot_ms)
        gcs.cancel(stream)
        gcs.set_mode(4, 3)  # AUTO.LOITER
        gcs.wait_mode(HOLD_MODE, timeout=10.0)
        gcs.land()
        gcs.drain(0.5)
    finally:
        rig.stop()
    frames = [f for p in rig.tlogs() for f in _tlog_frames(p)]
    return {
        "gcs": [f for f in frames if (f[5], f[6]) == (255, 190)],
        "autopilot": [f for f in frames if (f[5], f[6]) == (1, 1)],
    }


def hil_corpus(log_dir: Path, sim_port: int) -> dict[str, list[bytes]]:
    """Drive a real simulator as its autopilot for HIL_EXCHANGES exchanges and keep both sides."""
    proc = Proc("corpus-sim", sim_argv(sim_port, "--speed", "max"), log_dir)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sim_out: list[bytes] = []
    replies: list[bytes] = []
    try:
        proc.wait_stderr("sitl-sim: UDP", 60.0)
        sock.bind((HOST, 0))
        sock.settimeout(0.5)
        mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        act = codecs(1, 1)["HIL_ACTUATOR_CONTROLS"]
        hb = bytes(mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, 0, 0, 3).pack(mav))
        sock.sendto(hb, (HOST, sim_port))
        deadline = time.monotonic() + 30.0
        seq = 0
        while len(replies) < HIL_EXCHANGES and time.monotonic() < deadline:
            try:
                data, _ = sock.recvfrom(65536)
            except TimeoutError:
                sock.sendto(hb, (HOST, sim_port))
                continue
            sim_out.append(data)
            for mid, a, _b in split_frames(data) or ():
                if mid == MSGID_HIL_SENSOR:
                    time_usec = int.from_bytes(data[a + 10 : a + 18], "little")
                    seq = (seq + 1) & 0xFF
                    reply = act.pack(seq, time_usec, FLAG_LOCKSTEP | FLAG_ROTOR_SPEEDS, *([0.0] * 16), 0)
                    replies.append(reply)
                    sock.sendto(reply, (HOST, sim_port))
    finally:
        sock.close()
        proc.stop()
    if len(replies) < HIL_EXCHANGES:
        raise AssertionError(f"the simulator gave only {len(replies)} exchanges in 30 s\n{proc.tail()}")
    return {"sim": sim_out, "actuators": replies + [hb]}
