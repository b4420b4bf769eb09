"""The HIL link between the real processes is pinned, sane and bounded, and survives a SIGKILL of
either side (docs/architecture.md, "HIL trust"). The vehicle hovers at 3 m in HOLD first.

Criteria:
- a stranger sending HEARTBEATs as (system 1, component 1) to the simulator's port and answering
  every HIL_SENSOR with zero controls gets no HIL_SENSOR; the autopilot's simulator link never
  drops ("simulator link lost"), and the vehicle stays within 0.1 m of its hold point, armed;
- a stranger's HIL_SENSOR stamped 10 s ahead, sent to the autopilot's simulator-side socket,
  changes nothing: no clock reset, simulated time goes on from where it was, the vehicle holds;
- 64 KB datagrams of ~3000 frames, up to 100 per wall second to the simulator's port and 100 to
  the autopilot's simulator-side socket, do not stall lockstep: simulated time keeps advancing
  (>= 0.2 s per wall second in every second), the autopilot's heartbeat keeps coming at >= 1 Hz
  of wall time (longest gap < 1.5 s), every exchange still gets one control step and the vehicle
  holds;
- SIGKILL of the simulator mid-flight and a new one on the same port: the autopilot reports the
  link lost, then resets its clock (simulated time back near 0), disarms, and the vehicle is back
  on the ground at the origin (the new simulator's start), STANDBY, ready to arm again;
- SIGKILL of the autopilot mid-flight and a new one: the simulator follows the new autopilot
  (simulated time goes on from where it stood, no reset); the new autopilot starts disarmed, so
  the vehicle falls from 3 m to the ground;
- both killed, restarted in either order: lockstep from t = 0, on the ground at the origin,
  disarmed, STANDBY.
"""

from __future__ import annotations

import math
import re
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil_codec import codecs

from .harness import AUTOPILOT_COMP, HOLD_MODE, HOST
from .test_flight import take_off

COV = [math.nan] + [0.0] * 20
HOLD_TOL_M = 0.1


def hover(rig):
    """Take off to 3 m, hold, settle; returns the hold point (x, y, z) NED [m]."""
    settled = take_off(rig.gcs, 3.0, settle_s=6.0)
    assert abs(settled.z + 3.0) < 0.1
    return (settled.x, settled.y, settled.z)


def assert_holds(gcs, point, sim_s: float) -> list:
    positions = gcs.collect_positions(sim_s, timeout=60.0)
    for m in positions:
        assert math.dist((m.x, m.y, m.z), point) < HOLD_TOL_M, m
    hb = gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    return positions


def texts(gcs) -> list[str]:
    return [t for _, _, t in gcs.texts]


def future_state(t_us: int) -> bytes:
    c = codecs(1, 25)
    odom = c["ODOMETRY"].pack(0, t_us, 0.0, 0.0, -50.0, 1.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, *COV, *COV, 1, 1, 0, 0, 100)
    sensor = c["HIL_SENSOR"].pack(1, t_us, 0, 0, 0, 0, 0, 0, 0.2, 0, 0.4, 900.0, 0, 50.0, 15.0, 0x1FFF, 0)
    return odom + sensor


def kill(rig, proc) -> None:
    """SIGKILL, as a crash would; the rig forgets the dead process."""
    proc.kill()
    proc.wait(10)
    proc.stop()  # closes its log files
    rig.procs.remove(proc)


def autopilot_sim_port(rig) -> int:
    """The autopilot's simulator-side (ephemeral) port, from its start-up line."""
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        m = re.search(r"sim 127\.0\.0\.1:\d+ from (\d+)", rig.autopilot.stderr_text())
        if m:
            return int(m.group(1))
        time.sleep(0.05)
    raise AssertionError(f"no sim link port in the start-up line\n{rig.tails()}")


def test_a_stranger_claiming_component_1_cannot_take_over_the_physics(rig_factory):
    # paced (as sitl-sim runs by default, in real time): between exchanges the simulator waits and
    # reads, which is when a stranger's heartbeat used to take the HIL stream
    rig = rig_factory(sim_args=("--speed", "2"))
    gcs = rig.gcs
    point = hover(rig)
    n_texts = len(gcs.texts)
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind((HOST, 0))
    stranger.setblocking(False)
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    got: dict[str, int] = {}

    def act_as_the_autopilot():
        stranger.sendto(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav), (HOST, rig.ports.sim))
        while True:
            try:
                data = stranger.recv(65536)
            except BlockingIOError:
                return
            for m in mav.parse_buffer(data) or []:
                got[m.get_type()] = got.get(m.get_type(), 0) + 1
                if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_HIL_SENSOR:
                    reply = mav.hil_actuator_controls_encode(m.time_usec, [0.0] * 16, 128, 5).pack(mav)
                    stranger.sendto(reply, (HOST, rig.ports.sim))

    task = gcs.every(0.1, act_as_the_autopilot)  # 10 Hz, from inside the GCS receive loop
    try:
        t0 = time.monotonic()
        assert_holds(gcs, point, 3.0)
        gcs.drain(max(0.0, 5.0 - (time.monotonic() - t0)))  # at least 5 s of wall time
    finally:
        gcs.cancel(task)
        stranger.close()
    assert got.get("HIL_SENSOR", 0) == 0, got
    assert not any("link lost" in t for t in texts(gcs)[n_texts:]), texts(gcs)
    assert_holds(gcs, point, 1.0)
    rig.assert_alive()


def test_a_strangers_future_hil_sensor_to_the_autopilot_changes_nothing(rig):
    gcs = rig.gcs
    point = hover(rig)
    local = autopilot_sim_port(rig)
    t_before = gcs.sim_time_s()
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for _ in range(3):
            stranger.sendto(future_state(int((t_before + 10.0) * 1e6)), (HOST, local))
    finally:
        stranger.close()
    positions = assert_holds(gcs, point, 3.0)
    times = [m.time_boot_ms for m in positions]
    assert all(0 < b - a <= 100 for a, b in zip(times, times[1:])), times  # no jump, no reset
    assert times[0] >= t_before * 1000 - 100
    assert not any("clock reset" in t or "restarted" in t for t in texts(gcs)), texts(gcs)
    status = gcs.wait_for("SYS_STATUS", None, 10.0, AUTOPILOT_COMP)
    # the autopilot's simulator socket is connected to the simulator: the kernel drops the
    # stranger's datagrams, not one reaches the autopilot's parser (nothing to count)
    assert status.errors_comm == 0
    rig.assert_alive()


def _multi_frame(component: int) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=component)
    out = []
    for _ in range(3100):
        out.append(mav.heartbeat_encode(6, 8, 0, 0, 0).pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
    return b"".join(out)


def test_64kb_floods_on_both_hil_sockets_do_not_stall_lockstep(rig):
    gcs = rig.gcs
    point = hover(rig)
    local = autopilot_sim_port(rig)
    floods = [_multi_frame(1), _multi_frame(191), _multi_frame(25)]
    flooder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    flooder.bind((HOST, 0))
    flooder.setblocking(False)
    sent = [0]
    beats: list[float] = []
    gcs.observers.append(
        lambda m: (
            beats.append(time.monotonic())
            if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == AUTOPILOT_COMP
            else None
        )
    )

    def flood():  # every 10 ms: one to the simulator's port, one to the autopilot's sim socket
        for data, port in ((floods[sent[0] % 2], rig.ports.sim), (floods[2], local)):
            try:
                flooder.sendto(data, (HOST, port))
                sent[0] += 1
            except OSError:  # a full send buffer: best effort
                pass

    t_start = gcs.sim_time_s()
    task = gcs.every(0.01, flood)
    try:
        wall0 = time.monotonic()
        progress = []
        while time.monotonic() - wall0 < 6.0:
            gcs.drain(1.0)
            progress.append(gcs.sim_time_s())
    finally:
        gcs.cancel(task)
        flooder.close()
    assert sent[0] >= 300, sent
    # Not stalled: at least 0.2 s of simulated time per wall second in every window (undisturbed,
    # the pair runs at ~10x real time here; with a per-datagram budget it fell to 0.02x).
    steps = [b - a for a, b in zip([t_start] + progress, progress)]
    assert len(progress) >= 4 and min(steps) >= 0.2, progress
    gaps = [b - a for a, b in zip(beats, beats[1:])]
    assert len(beats) >= 5 and max(gaps) < 1.5, gaps
    assert_holds(gcs, point, 2.0)
    rig.assert_alive()
    rig.stop()
    exchanges = int(re.search(r"(\d+) exchanges", rig.sim.stderr_text()).group(1))
    steps = int(re.search(r"(\d+) control steps", rig.autopilot.stderr_text()).group(1))
    assert abs(exchanges - steps) <= 1, (exchanges, steps)  # lockstep held exactly


def test_simulator_killed_mid_flight_and_restarted(rig):
    gcs = rig.gcs
    hover(rig)
    kill(rig, rig.sim)
    gcs.wait_for("STATUSTEXT", lambda m: "simulator link lost" in m.text, 10.0, AUTOPILOT_COMP)
    hb = gcs.wait_for("HEARTBEAT", lambda m: m.system_status == mavlink2.MAV_STATE_CRITICAL, 10.0, AUTOPILOT_COMP)
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED  # still armed: nothing to fly, nothing known
    rig.start_sim("--speed", "max", name="sim2").wait_stderr("sitl-sim: UDP", 60.0)
    gcs.wait_for("STATUSTEXT", lambda m: "clock reset" in m.text, 30.0, AUTOPILOT_COMP)
    gcs.wait_armed(False, timeout=10.0)
    gcs.wait_for("HEARTBEAT", lambda m: m.system_status == mavlink2.MAV_STATE_STANDBY, 10.0, AUTOPILOT_COMP)
    pos = gcs.wait_for("LOCAL_POSITION_NED", lambda m: m.time_boot_ms < 5000, 30.0, AUTOPILOT_COMP)
    assert abs(pos.z) < 0.05 and math.hypot(pos.x, pos.y) < 1e-3, pos  # the new simulator's start
    rig.wait_lockstep(30.0)
    assert any("simulator restarted: disarmed" in t for t in texts(gcs)), texts(gcs)
    assert gcs.arm().result == mavlink2.MAV_RESULT_ACCEPTED  # flyable again
    rig.assert_alive()


def test_autopilot_killed_mid_flight_and_restarted(rig):
    gcs = rig.gcs
    hover(rig)
    t_kill = gcs.sim_time_s()
    kill(rig, rig.autopilot)
    rig.start_autopilot(name="autopilot2")
    hb = gcs.wait_for("HEARTBEAT", lambda m: not m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, 60.0,
                      AUTOPILOT_COMP)  # fmt: skip
    assert hb.system_status in (mavlink2.MAV_STATE_STANDBY, mavlink2.MAV_STATE_CRITICAL)
    # The simulator follows the new autopilot: time goes on from where it stood, no reset.
    first = gcs.wait_for("LOCAL_POSITION_NED", None, 60.0, AUTOPILOT_COMP)
    assert first.time_boot_ms >= t_kill * 1000 - 100, (first.time_boot_ms, t_kill)
    assert first.z < -2.5, first  # still up there when the new autopilot takes over
    # Disarmed: motors off, the vehicle falls to the ground (z = 0) and rests there.
    down = gcs.wait_for("LOCAL_POSITION_NED", lambda m: m.z > -0.05, 60.0, AUTOPILOT_COMP)
    assert down.time_boot_ms > first.time_boot_ms
    assert gcs.wait_heartbeat().system_status == mavlink2.MAV_STATE_STANDBY
    assert not any("clock reset" in t for t in texts(gcs)), texts(gcs)
    rig.wait_lockstep(30.0)
    rig.assert_alive()


@pytest.mark.parametrize("restart_first", ["sim", "autopilot"])
def test_both_killed_mid_flight_and_restarted_in_either_order(rig, restart_first):
    """Both crash; started again in either order they meet in lockstep from t = 0, the vehicle on
    the ground at the origin, disarmed (a fresh pair: nothing of the old flight survives)."""
    gcs = rig.gcs
    hover(rig)
    kill(rig, rig.autopilot)
    kill(rig, rig.sim)
    if restart_first == "sim":
        rig.start_sim("--speed", "max", name="sim2").wait_stderr("sitl-sim: UDP", 60.0)
        rig.start_autopilot(name="autopilot2")
    else:
        rig.start_autopilot(name="autopilot2")
        gcs.wait_for("HEARTBEAT", lambda m: m.system_status == mavlink2.MAV_STATE_CRITICAL, 60.0, AUTOPILOT_COMP)
        rig.start_sim("--speed", "max", name="sim2")
    pos = gcs.wait_for("LOCAL_POSITION_NED", lambda m: m.time_boot_ms < 5000, 60.0, AUTOPILOT_COMP)
    assert abs(pos.z) < 0.05 and math.hypot(pos.x, pos.y) < 1e-3, pos
    rig.wait_lockstep(30.0)
    hb = gcs.wait_heartbeat()
    assert hb.system_status == mavlink2.MAV_STATE_STANDBY and not hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    rig.assert_alive()
