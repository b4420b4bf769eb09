"""The ``sitl-sim`` process over UDP, driven by a fake autopilot and a fake ground tool.

Each test starts its own ``python -m simulator`` on a free port and kills it at the end. Every
wait has a timeout; no assertion depends on how fast the machine is.
"""

from __future__ import annotations

import math
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from integration.harness import EXIT_BOUND_S
from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.processes import free_udp_ports
from simulator.sim_params import SIM_PARAM_NAMES
from sitl_common.vehicle_config import load_vehicle

REPO = Path(__file__).resolve().parents[2]
VEHICLE = load_vehicle()
HOVER_U = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2) / VEHICLE.motor.max_speed_rad_s
G = VEHICLE.gravity_m_s2
STARTUP_S = 60.0  # first start may compile the kernels
WAIT_S = 5.0
STATE_IDS = (mavlink2.MAVLINK_MSG_ID_ODOMETRY, mavlink2.MAVLINK_MSG_ID_HIL_SENSOR)  # the HIL peer's, per exchange

AIRBORNE = """
duration_s: 5
initial: {{position_ned: [0, 0, -1.0]}}
trajectory: {{type: hold, position_ned: [0, 0, -1.0]}}
environment: {{ground: false}}
events: {events}
"""


class Peer:
    """A raw pymavlink endpoint on its own UDP socket (component 1 = autopilot, 190 = tool)."""

    def __init__(self, port: int, component: int):
        self.dst = ("127.0.0.1", port)
        self.mav = mavlink2.MAVLink(None, srcSystem=1 if component == 1 else 255, srcComponent=component)
        self.mav.robust_parsing = True
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.pending: list = []

    def close(self):
        self.sock.close()

    def send(self, msg):
        self.sock.sendto(msg.pack(self.mav), self.dst)
        self.mav.seq = (self.mav.seq + 1) % 256

    def heartbeat(self):
        self.send(
            mavlink2.MAVLink_heartbeat_message(
                mavlink2.MAV_TYPE_QUADROTOR if self.mav.srcComponent == 1 else mavlink2.MAV_TYPE_GCS,
                mavlink2.MAV_AUTOPILOT_GENERIC,
                0,
                0,
                mavlink2.MAV_STATE_ACTIVE,
                3,
            )
        )

    def wait_up(self, timeout_s=STARTUP_S):
        """Ask for SIM_MASS every 50 ms until the simulator answers (it may still be starting)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.send(mavlink2.MAVLink_param_request_read_message(1, 25, b"SIM_MASS", -1))
            m = self.next(0.05)
            if m is not None and m.get_msgId() == mavlink2.MAVLINK_MSG_ID_PARAM_VALUE:
                return m
        raise AssertionError("the simulator did not answer")

    def next(self, timeout_s=WAIT_S, keepalive=False):
        """Next message from the simulator, or None after timeout_s."""
        deadline = time.monotonic() + timeout_s
        while not self.pending:
            if time.monotonic() > deadline:
                return None
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                if keepalive:
                    self.heartbeat()
                continue
            self.pending.extend(m for m in (self.mav.parse_buffer(data) or []) if m.get_msgId() >= 0)
        return self.pending.pop(0)

    def wait_for(self, pred, timeout_s=WAIT_S, keepalive=False):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.next(deadline - time.monotonic(), keepalive)
            if m is not None and pred(m):
                return m
        raise AssertionError("timed out waiting for a message")

    def collect(self, duration_s):
        """All messages that arrive within duration_s."""
        out, deadline = [], time.monotonic() + duration_s
        while time.monotonic() < deadline:
            m = self.next(deadline - time.monotonic())
            if m is not None:
                out.append(m)
        return out


class FakeAutopilot(Peer):
    def __init__(self, port):
        super().__init__(port, component=1)

    def exchange(self, timeout_s=WAIT_S, keepalive=False):
        """The next ODOMETRY and HIL_SENSOR, checked to come in order with one time_usec."""
        odom = self.wait_for(lambda m: m.get_msgId() == STATE_IDS[0], timeout_s, keepalive)
        sensor = self.wait_for(lambda m: m.get_msgId() in STATE_IDS, WAIT_S)
        assert [odom.get_msgId(), sensor.get_msgId()] == list(STATE_IDS)
        assert odom.time_usec == sensor.time_usec
        return odom, sensor

    def connect(self):
        return self.exchange(STARTUP_S, keepalive=True)

    def reply(self, time_usec, u=HOVER_U, flags=1, controls=None):
        c = controls if controls is not None else [u] * 4 + [0.0] * 12
        self.send(mavlink2.MAVLink_hil_actuator_controls_message(time_usec, c, 128, flags))

    def step_to(self, odom, t_end_usec, u=HOVER_U, on_message=None):
        """Answer every state with u until the state at t_end_usec; return its ODOMETRY."""
        while odom.time_usec < t_end_usec:
            self.reply(odom.time_usec, u)
            while True:
                m = self.next()
                assert m is not None, "simulator stopped sending"
                if on_message is not None:
                    on_message(m)
                if m.get_msgId() == STATE_IDS[0] and m.time_usec != odom.time_usec:
                    assert m.time_usec == odom.time_usec + 4000  # exactly 1/rate per reply
                    odom = m
                    break
        return odom


@pytest.fixture
def sim(tmp_path):
    """start(*args, scenario_text=None) -> port; every process is killed at the end."""
    procs = []

    def start(*args, scenario_text=None):
        port = free_udp_ports(1)[0]
        cmd = [sys.executable, "-m", "simulator", "--port", str(port), *args]
        if scenario_text is not None:
            path = tmp_path / f"scenario_{len(procs)}.yaml"
            path.write_text(scenario_text)
            cmd += ["--scenario", str(path)]
        p = subprocess.Popen(
            cmd,
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env={**os.environ, "PYTHONPATH": str(REPO)},
        )
        procs.append(p)
        return port, p

    yield start
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)
        p.stderr.close()


@pytest.fixture
def peers():
    made = []

    def make(cls, port, *a):
        peer = cls(port, *a)
        made.append(peer)
        return peer

    yield make
    for peer in made:
        peer.close()


def test_lockstep_exchange_hover_then_free_fall(sim, peers):
    port, _ = sim("--truth-rate", "250", scenario_text=AIRBORNE.format(events="[]"))
    ap = peers(FakeAutopilot, port)
    odom, sensor = ap.connect()
    assert odom.time_usec == 0 and odom.child_frame_id == mavlink2.MAV_FRAME_LOCAL_NED  # velocity in NED
    assert (odom.x, odom.y, odom.z) == (0.0, 0.0, -1.0)
    assert sensor.zacc == pytest.approx(0.0, abs=1e-6)  # at rest in the air, motors stopped: free fall
    # Hover speed balances the weight: 1 s of hover keeps altitude (RK4 on a force balance).
    odom = ap.step_to(odom, 1_000_000)
    assert odom.z == pytest.approx(-1.0, abs=1e-4) and abs(odom.vz) < 1e-4
    _, sensor = ap.exchange()
    assert sensor.zacc == pytest.approx(-G, rel=1e-4)  # specific force of hover: -g along z body
    # Motors stopped: free fall, z = z0 + g t^2 / 2 (RK4 is exact for constant acceleration).
    odom = ap.step_to(odom, 1_200_000, u=0.0)
    assert odom.z - (-1.0) == pytest.approx(0.5 * G * 0.2**2, rel=1e-3)
    assert odom.vz == pytest.approx(G * 0.2, rel=1e-3)


def test_no_reply_freezes_time_and_resends_stale_replies_ignored(sim, peers):
    port, _ = sim()
    ap = peers(FakeAutopilot, port)
    odom, _ = ap.connect()
    odom = ap.step_to(odom, 20_000)
    t0 = odom.time_usec
    seen = ap.collect(0.3)
    resent = [m for m in seen if m.get_msgId() == STATE_IDS[1]]
    assert len(resent) >= 2 and all(m.time_usec == t0 for m in resent)
    assert not [m for m in seen if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_HIL_STATE_QUATERNION]  # tools only
    ap.reply(t0)
    odom, _ = ap.exchange()
    t1 = odom.time_usec
    assert t1 == t0 + 4000
    ap.reply(t0)  # stale duplicate of the previous answer
    ap.reply(t1 - 8000)  # older still
    ap.reply(t1 + 4000)  # not the current state's either
    later = [m for m in ap.collect(0.2) if m.get_msgId() in STATE_IDS]
    assert later and all(m.time_usec == t1 for m in later)
    ap.reply(t1)
    odom = ap.wait_for(lambda m: m.get_msgId() == STATE_IDS[0] and m.time_usec != t1)
    assert odom.time_usec == t1 + 4000
    # A restarted autopilot on a new port is followed (its heartbeat, once the old one was silent
    # for 1 s) and gets the same state.
    ap2 = peers(FakeAutopilot, port)
    odom2, _ = ap2.connect()
    assert odom2.time_usec == t1 + 4000


def test_scenario_mass_event_at_exact_simulated_time(sim, peers):
    # t = 0.202 s lies between exchanges (4 ms grid) but on the 1 kHz physics grid.
    port, _ = sim("--truth-rate", "250", scenario_text=AIRBORNE.format(events="[{t_s: 0.202, mass_kg: 6.0}]"))
    ap = peers(FakeAutopilot, port)
    odom, _ = ap.connect()
    masses = {}

    def record(m):
        if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT and m.name == "TRUE_MASS":
            masses[m.time_boot_ms] = m.value

    odom = ap.step_to(odom, 300_000, on_message=record)
    assert masses[196] == masses[200] == 4.0 and masses[204] == masses[240] == 6.0
    # Thrust for 4 kg on 6 kg: a = g (1 - 4/6) down from t = 0.202 s, v_z = a (t - 0.202).
    assert odom.vz == pytest.approx(G * (1 - 4.0 / 6.0) * (0.300 - 0.202), rel=2e-3)


def test_param_protocol(sim, peers):
    port, _ = sim()
    gcs = peers(Peer, port, 190)
    is_value = lambda m: m.get_msgId() == mavlink2.MAVLINK_MSG_ID_PARAM_VALUE  # noqa: E731
    gcs.wait_up()
    gcs.collect(0.1)  # late answers of wait_up
    gcs.pending.clear()
    gcs.send(mavlink2.MAVLink_param_request_list_message(1, 25))
    values = [gcs.wait_for(is_value) for _ in range(len(SIM_PARAM_NAMES))]
    assert {m.param_count for m in values} == {len(SIM_PARAM_NAMES)}
    assert sorted(m.param_index for m in values) == list(range(len(SIM_PARAM_NAMES)))
    assert {m.param_index: m.param_id for m in values} == dict(enumerate(SIM_PARAM_NAMES))
    assert {m.param_type for m in values} == {mavlink2.MAV_PARAM_TYPE_REAL32}
    by_name = {m.param_id: m.param_value for m in values}
    assert by_name["SIM_MASS"] == VEHICLE.mass_kg and by_name["SIM_GROUND"] == 1.0

    texts = []

    def set_and_echo(name, value):
        gcs.send(mavlink2.MAVLink_param_set_message(1, 25, name.encode(), value, mavlink2.MAV_PARAM_TYPE_REAL32))
        echo = gcs.wait_for(
            lambda m: (
                (m.get_msgId() == mavlink2.MAVLINK_MSG_ID_STATUSTEXT and texts.append(m.text))
                or (is_value(m) and m.param_id == name)
            )
        )
        texts.extend(m.text for m in gcs.collect(0.1) if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_STATUSTEXT)
        return echo

    echo = set_and_echo("SIM_WIND_N", 2.5)
    assert echo.param_value == 2.5 and echo.param_index == SIM_PARAM_NAMES.index("SIM_WIND_N")
    assert not texts
    for bad in (math.nan, 1e6, -1e6):
        texts.clear()
        echo = set_and_echo("SIM_WIND_N", bad)
        assert echo.param_value == 2.5
        assert texts and "SIM_WIND_N" in texts[0]
    assert set_and_echo("SIM_TETHER", 1.5).param_value == 0.0  # an enumeration: 0, 1 or 2
    gcs.send(mavlink2.MAVLink_param_set_message(1, 25, b"SIM_NOPE", 1.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    assert "SIM_NOPE" in gcs.wait_for(lambda m: m.get_msgId() == mavlink2.MAVLINK_MSG_ID_STATUSTEXT).text
    gcs.send(mavlink2.MAVLink_param_request_read_message(1, 25, b"", 3))
    assert gcs.wait_for(is_value).param_id == SIM_PARAM_NAMES[3]
    gcs.send(mavlink2.MAVLink_param_request_read_message(0, 0, b"SIM_WIND_N", -1))  # broadcast
    assert gcs.wait_for(is_value).param_value == 2.5
    # Addressed to the autopilot (component 1): not ours, no answer.
    gcs.send(mavlink2.MAVLink_param_request_read_message(1, 1, b"SIM_MASS", -1))
    gcs.send(mavlink2.MAVLink_param_set_message(1, 1, b"SIM_MASS", 5.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    assert not [m for m in gcs.collect(0.3) if is_value(m)]
    gcs.send(mavlink2.MAVLink_param_request_read_message(1, 25, b"SIM_MASS", -1))
    assert gcs.wait_for(is_value).param_value == VEHICLE.mass_kg


def _command(gcs, command, *params):
    p = list(params) + [math.nan] * (7 - len(params))
    gcs.send(mavlink2.MAVLink_command_long_message(1, 25, command, 0, *p))
    return gcs.wait_for(lambda m: m.get_msgId() == mavlink2.MAVLINK_MSG_ID_COMMAND_ACK and m.command == command)


def test_pause_schedule_and_unknown_commands(sim, peers):
    port, _ = sim("--truth-rate", "250", scenario_text=AIRBORNE.format(events="[]"))
    ap = peers(FakeAutopilot, port)
    gcs = peers(Peer, port, 190)
    odom, _ = ap.connect()
    odom = ap.step_to(odom, 40_000)
    gcs.heartbeat()
    ack = _command(gcs, mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 0)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    # Paused: answering every state does not advance time.
    seen = set()
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        m = ap.next(0.05)
        if m is not None and m.get_msgId() == STATE_IDS[1]:
            seen.add(m.time_usec)
            ap.reply(m.time_usec)
    assert len(seen) == 1
    t_paused = seen.pop()
    assert _command(gcs, mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 1).result == mavlink2.MAV_RESULT_ACCEPTED
    assert _command(gcs, mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 7).result == mavlink2.MAV_RESULT_DENIED
    # Schedule SIM_MASS (index 0) = 5 kg at t = 0.1 s of simulated time.
    assert _command(gcs, 31010, 0, 5.0, 0.1).result == mavlink2.MAV_RESULT_ACCEPTED
    assert _command(gcs, 31010, 99, 5.0, 0.2).result == mavlink2.MAV_RESULT_DENIED  # no such index
    assert _command(gcs, 31010, 0, -1.0, 0.2).result == mavlink2.MAV_RESULT_DENIED  # out of range
    assert _command(gcs, 31010, 0, 5.0, 0.01).result == mavlink2.MAV_RESULT_DENIED  # in the past
    assert _command(gcs, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink2.MAV_RESULT_UNSUPPORTED
    masses = {}

    def record(m):
        if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT and m.name == "TRUE_MASS":
            masses[m.time_boot_ms] = m.value

    odom = ap.wait_for(lambda m: m.get_msgId() == STATE_IDS[0])
    assert odom.time_usec == t_paused
    ap.step_to(odom, 140_000, on_message=record)
    assert masses[96] == 4.0 and masses[100] == masses[136] == 5.0


def test_actuator_layout_mismatch_applies_zero_thrust(sim, peers):
    port, _ = sim(scenario_text=AIRBORNE.format(events="[]"))
    ap = peers(FakeAutopilot, port)
    odom, _ = ap.connect()
    texts = []
    wrench = [VEHICLE.mass_kg * G, 0.0, 0.0, 0.0] + [0.0] * 12
    while odom.time_usec < 200_000:
        ap.reply(odom.time_usec, flags=1 | 2, controls=wrench)  # ideal-wrench layout to a motors sim
        m = ap.wait_for(
            lambda m, t=odom.time_usec: (
                m.get_msgId() in (STATE_IDS[0], mavlink2.MAVLINK_MSG_ID_STATUSTEXT) and getattr(m, "time_usec", -1) != t
            )
        )
        if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
            texts.append(m.text)
        else:
            odom = m
    assert len(texts) == 1 and "ideal-wrench" in texts[0]
    assert odom.z + 1.0 == pytest.approx(0.5 * G * 0.2**2, rel=1e-3)  # zero thrust: free fall


def test_junk_input_leaves_it_running(sim, peers):
    port, proc = sim()
    ap = peers(FakeAutopilot, port)
    odom, _ = ap.connect()
    rnd = random.Random(1)
    tool = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)  # not the autopilot's component
    good = mavlink2.MAVLink_param_request_read_message(1, 25, b"SIM_MASS", -1).pack(tool)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    junk = [bytes(rnd.getrandbits(8) for _ in range(rnd.randint(1, 300))) for _ in range(50)]
    junk += [good[:-5], bytes(bad_crc), b"\xfd", b"\xfd\xff" + bytes(20), b""]
    junk += [b"\xfd" + bytes(rnd.getrandbits(8) for _ in range(40)) for _ in range(50)]
    flood = junk * 200  # 10^4 datagrams
    junker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for d in flood[:10_000]:
            junker.sendto(d, ("127.0.0.1", port))
        # The kernel drops what the flood overflowed; ask until answered. Each request follows
        # a truncated frame in its own datagram, which must not swallow it.
        junker.settimeout(0.05)
        deadline = time.monotonic() + WAIT_S
        answered = False
        mav = mavlink2.MAVLink(None)
        while not answered and time.monotonic() < deadline:
            junker.sendto(good[:-5], ("127.0.0.1", port))
            junker.sendto(good, ("127.0.0.1", port))
            try:
                data = junker.recv(65536)
            except TimeoutError:
                continue
            for m in mav.parse_buffer(data) or []:
                answered |= m.get_msgId() == mavlink2.MAVLINK_MSG_ID_PARAM_VALUE
    finally:
        junker.close()
    assert answered
    assert proc.poll() is None
    odom = ap.wait_for(lambda m: m.get_msgId() == STATE_IDS[0])
    ap.step_to(odom, odom.time_usec + 40_000)  # still stepping


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_exits_cleanly(sim, peers, sig):
    port, proc = sim()
    ap = peers(FakeAutopilot, port)
    ap.connect()
    proc.send_signal(sig)
    assert proc.wait(timeout=EXIT_BOUND_S) == 0
    assert b"stopped at" in proc.stderr.read()


def test_bad_configuration_names_the_problem(sim):
    _, proc = sim("--rate", "300")  # 1000 / 300 is not an integer
    assert proc.wait(timeout=EXIT_BOUND_S) == 2
    assert b"integer multiple" in proc.stderr.read()


def test_realtime_steps_without_replies_and_imu_noise(sim, peers):
    port, _ = sim("--realtime", "--imu-noise")
    ap = peers(FakeAutopilot, port)
    ap.connect()
    sensors = [m for m in ap.collect(0.4) if m.get_msgId() == STATE_IDS[1]]
    times = [m.time_usec for m in sensors]
    assert len(times) >= 10 and times == sorted(times) and len(set(times)) == len(times)
    assert all((b - a) % 4000 == 0 for a, b in zip(times, times[1:]))
    # Landed: the truth is exact, the accelerometer noisy around -g (sigma 0.05 m/s^2).
    zacc = [m.zacc for m in sensors]
    assert 0.01 < float(np.std(zacc)) < 0.2 and abs(float(np.mean(zacc)) + G) < 0.1
    odom = ap.wait_for(lambda m: m.get_msgId() == STATE_IDS[0])
    assert (odom.z, odom.vz) == (0.0, 0.0)


def test_a_pause_ends_by_itself_when_its_heartbeating_owner_falls_silent(sim, peers):
    """A ground station that paused and then vanished (SIGKILL) must not freeze the simulation
    forever: 3 s of wall time after its last heartbeat the simulator resumes and says so; its
    heartbeat shows the pause (STANDBY) meanwhile."""
    port, _ = sim()
    tool = peers(Peer, port, 190)
    watcher = peers(Peer, port, 200)  # another station, heartbeating: not the owner
    tool.wait_up()
    tool.heartbeat()
    watcher.heartbeat()
    assert _command(tool, mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 0).result == mavlink2.MAV_RESULT_ACCEPTED
    paused_at = time.monotonic()

    def sim_heartbeat(m):
        return m.get_msgId() == mavlink2.MAVLINK_MSG_ID_HEARTBEAT and m.get_srcComponent() == 25

    assert watcher.wait_for(sim_heartbeat, 3.0, keepalive=True).system_status == mavlink2.MAV_STATE_STANDBY
    text = watcher.wait_for(
        lambda m: m.get_msgId() == mavlink2.MAVLINK_MSG_ID_STATUSTEXT and "sim resumed" in m.text, 8.0, keepalive=True
    )
    assert time.monotonic() - paused_at >= 2.5, "resumed before the owner was silent for the lease"
    assert "255/190" in text.text
    assert watcher.wait_for(sim_heartbeat, 3.0, keepalive=True).system_status == mavlink2.MAV_STATE_ACTIVE


def test_a_busy_port_is_named_with_the_instance_to_use_instead():
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    try:
        port = busy.getsockname()[1]
        p = subprocess.run(
            [sys.executable, "-m", "simulator", "--port", str(port - 2), "-i", "2"],
            cwd=REPO, capture_output=True, text=True, timeout=STARTUP_S,
        )  # fmt: skip
    finally:
        busy.close()
    assert p.returncode == 2
    assert f"127.0.0.1:{port}" in p.stderr and "-i 3" in p.stderr, p.stderr
