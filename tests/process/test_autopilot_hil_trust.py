"""The autopilot's HIL side trusts only its simulator, and only sane input from it: an in-process
node over loopback sockets, and the real ``sitl-autopilot`` process with a scripted simulator
(docs/architecture.md, "HIL trust").

Criteria:
- datagrams to the simulator-side socket from any address but the simulator's, and frames from
  the simulator's address with another (system, component) than (1, 25), are counted and
  dropped: no state, nothing forwarded, nothing sent back to the sender;
- a 64 KB datagram of thousands of frames is looked at only up to the per-poll budget (the rest
  dropped, counted), and a queue of strangers' datagrams in front of the simulator's state is
  skipped within a bounded number of polls;
- with the pair's HIL secret (issue 25): only frames signed with it and fresh are taken from the
  simulator's address (unsigned, wrongly signed and replayed ones are dropped, counted), what
  is forwarded to the ground link is the unsigned frame, and the heartbeat to the simulator is
  signed; without it a broadcast frame with a bad CRC is not forwarded;
- from the simulator itself: a time 10 s ahead, 2^64 - 1 and a time 0.5 s back (not near zero)
  get no reply, change nothing (no clock reset, the clock does not jump) and are counted;
- NaN poses and HIL_SENSOR without ODOMETRY while flying: every exchange is still answered with
  motor speeds (flying on the last good state), the heartbeat says MAV_STATE_CRITICAL, the
  vehicle stays armed and SYS_STATUS marks the sensors unhealthy; good states bring
  MAV_STATE_ACTIVE back.
"""

from __future__ import annotations

import math
import re
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2
from test_autopilot_hil_fastpath import _Rig
from test_autopilot_process import Gcs, _stop

from autopilot.mavlink.node import MAX_SIM_MESSAGES_PER_POLL, MAX_SIM_STRANGERS_PER_POLL
from gcs_tools.processes import free_udp_ports
from sitl_common import signing as sg
from sitl_common.hil_auth import HilAuth
from sitl_common.hil_codec import codecs

REPO = Path(__file__).resolve().parents[2]
HOST = "127.0.0.1"
COV = [math.nan] + [0.0] * 20
UINT64_MAX = (1 << 64) - 1
SIM = codecs(1, 25)
ACT = codecs(1, 1)["HIL_ACTUATOR_CONTROLS"]


def state_datagram(t_us: int, z: float = 0.0, pose: bool = True, codec=SIM) -> bytes:
    """One exchange as the simulator sends it: ODOMETRY + HIL_SENSOR (or the sensor alone)."""
    sensor = codec["HIL_SENSOR"].pack(1, t_us, 0.0, 0.0, -9.80665, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4,
                                      1013.0, 0.0, -z, 15.0, 0x1FFF, 0)  # fmt: skip
    if not pose:
        return sensor
    odom = codec["ODOMETRY"].pack(0, t_us, 0.0, 0.0, z, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                  *COV, *COV, 1, 1, 0, 0, 100)  # fmt: skip
    return odom + sensor


# ---------------------------------------------------------------- in-process node over loopback


@pytest.fixture
def node_rig():
    r = _Rig()
    r.stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    r.stranger.bind((HOST, 0))
    r.stranger.settimeout(0.2)
    yield r
    r.stranger.close()
    r.close()


def _read(rig, calls: int = 1) -> list:
    out = []
    for _ in range(calls):
        select.select([rig.link.sock], [], [], 1.0)
        out += rig.node.read_sim(1)
    return out


def test_strangers_datagrams_are_dropped_unread_and_never_answered(node_rig):
    rig = node_rig
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    truth = mav.named_value_float_encode(5, b"TRUE_MASS", 9.0).pack(mav)
    for data in (state_datagram(10_000_000), truth):
        rig.stranger.sendto(data, rig.link.address)
    assert _read(rig, 2) == [] and rig.node.stats["sim_strangers"] == 2 and rig.node.hil.sensors == 0
    rig.gcs.settimeout(0.2)
    with pytest.raises(TimeoutError):
        rig.gcs.recv(65536)  # the stranger's truth was not forwarded to the ground station
    rig.node.send_heartbeat()
    rig.node.send_actuators(0, [0.0] * 16, 5)
    with pytest.raises(TimeoutError):
        rig.stranger.recv(65536)  # nothing went back to the stranger
    assert len(rig.simsock.recv(65536)) > 0  # it went to the simulator
    # From the simulator's address but another identity (system 2, or component 1): dropped too.
    for codec in (codecs(2, 25), codecs(1, 1)):
        rig.send(state_datagram(20_000, codec=codec))
    assert _read(rig, 2) == [] and rig.node.stats["sim_strangers"] == 2 + 4
    rig.send(state_datagram(24_000))
    ((t, st, _),) = _read(rig)
    assert t == 24_000 and st is not None
    assert rig.node.dropped >= 6  # reported in SYS_STATUS.errors_comm


def test_a_64kb_datagram_is_handled_only_up_to_the_budget(node_rig):
    rig = node_rig
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    hb = mav.heartbeat_encode(18, 8, 0, 0, 4).pack(mav)  # broadcast: would be forwarded to the GCS
    flood = state_datagram(4000) + hb * 3000
    assert len(flood) > 60_000
    rig.records.clear()
    rig.send(flood)
    ((t, st, _),) = _read(rig)  # the state in front is still used
    assert t == 4000 and st is not None
    assert len(rig.records) == MAX_SIM_MESSAGES_PER_POLL - 2  # forwarded: a budget's worth, not 3000
    assert rig.node.stats["sim_over_budget"] == 1
    # The same through pymavlink's parser (a MAVLink 1 frame in front): bounded as well.
    v1 = mav.heartbeat_encode(18, 8, 0, 0, 4).pack(mav, force_mavlink1=True)
    before = rig.node.router.forwarded
    rig.send(v1 + hb * 3000)
    assert _read(rig) == [] and rig.node.stats["sim_over_budget"] == 2
    assert rig.node.router.forwarded - before <= MAX_SIM_MESSAGES_PER_POLL


def test_with_the_pair_secret_only_signed_fresh_frames_of_the_simulator_are_taken(node_rig):
    rig = node_rig
    key, clock = bytes(range(32)), [1_800_000_000_000_000]
    rig.node.hil_auth = HilAuth(key, lambda: clock[0])
    sim = HilAuth(key, lambda: clock[0])
    clock[0] += 1000
    signed = sim.sign(state_datagram(4000))
    for data in (state_datagram(4000), HilAuth(bytes(32), lambda: clock[0]).sign(state_datagram(4000))):
        rig.send(data)  # unsigned, then signed with another key
    assert _read(rig, 2) == [] and rig.node.hil.sensors == 0
    rig.send(signed)
    ((t, st, _),) = _read(rig)
    assert t == 4000 and st is not None
    rig.send(signed)  # the same frames again: replays
    assert _read(rig) == []
    st_ = rig.node.hil_auth.stats
    assert st_["hil_unsigned"] == 2 and st_["hil_bad_signature"] == 2 and st_["hil_replay"] == 2
    assert rig.node.dropped >= 6
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    rig.records.clear()
    rig.send(sim.sign(bytes(mav.named_value_float_encode(5, b"TRUE_MASS", 4.0).pack(mav))))
    _read(rig)
    (fwd,) = rig.records
    assert not fwd[2] & 1 and sg.frame_crc_ok(fwd)  # forwarded unsigned (signed again with a ground key)
    rig.node.send_heartbeat()
    hb = rig.simsock.recv(65536)
    assert hb[2] & 1 and HilAuth(key, lambda: clock[0]).open(hb) != b""  # signed with the pair secret


def test_a_broadcast_frame_with_a_bad_crc_is_not_forwarded(node_rig):
    rig = node_rig
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    good = bytes(mav.named_value_float_encode(5, b"TRUE_MASS", 4.0).pack(mav))
    bad = good[:-1] + bytes([good[-1] ^ 0xFF])
    rig.records.clear()
    rig.send(bad + good)
    _read(rig)
    assert rig.records == [good] and rig.node.stats["dropped"] == 1


def test_a_queue_of_strangers_datagrams_is_skipped_in_bounded_polls(node_rig):
    rig = node_rig
    rig.link.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    n = 3 * MAX_SIM_STRANGERS_PER_POLL
    for k in range(n):
        rig.stranger.sendto(state_datagram(4000 * k), rig.link.address)
    rig.send(state_datagram(8000))
    got, polls = [], 0
    while not got and polls < 10:
        got = _read(rig)
        polls += 1
    assert [g[0] for g in got] == [8000]
    assert polls == 4  # 64 strangers skipped per poll, then the simulator's state
    assert rig.node.stats["sim_strangers"] == n


# ---------------------------------------------------------------- the process with a scripted simulator


class FakeSim:
    """A lockstep simulator on the autopilot's sim port, in a thread: sends the state at
    ``t_us`` (``kind``: 'good', 'nan' pose, 'no_pose'), re-sends it after 20 ms without a reply,
    advances 4 ms on the reply that echoes it. ``inject(data)`` sends one datagram first."""

    def __init__(self, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((HOST, port))
        self.sock.settimeout(0.02)
        self.peer = None
        self.t_us = 0
        self.kind = "good"
        self.replies: list[tuple[int, tuple]] = []  # (time_usec, motor speeds)
        self.sent_kinds: dict[str, int] = {}
        self._inject: list[bytes] = []
        self.lock = threading.Lock()
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def inject(self, data: bytes) -> None:
        with self.lock:
            self._inject.append(data)

    def _recv_reply(self):
        try:
            data, addr = self.sock.recvfrom(65536)
        except TimeoutError:
            return None
        self.peer = addr
        values = ACT.unpack(data)
        if values is None:
            return None
        with self.lock:
            self.replies.append((values[0], tuple(values[2:6])))
        return values[0]

    def _run(self):
        while self.running:
            if self.peer is None:  # until the autopilot's first heartbeat
                self._recv_reply()
                continue
            with self.lock:
                injected, self._inject = self._inject, []
            for data in injected:
                self.sock.sendto(data, self.peer)
            kind = self.kind
            z = math.nan if kind == "nan" else 0.0
            self.sock.sendto(state_datagram(self.t_us, z, pose=kind != "no_pose"), self.peer)
            self.sent_kinds[kind] = self.sent_kinds.get(kind, 0) + 1
            deadline = time.monotonic() + 0.02
            while time.monotonic() < deadline:
                if self._recv_reply() == self.t_us:
                    self.t_us += 4000
                    break

    def wait_time(self, t_us: int, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while self.t_us < t_us:
            assert time.monotonic() < end, f"simulated time stuck at {self.t_us} us"
            time.sleep(0.005)

    def replies_since(self, k: int) -> list:
        with self.lock:
            return list(self.replies[k:])

    def close(self):
        self.running = False
        self.thread.join(2.0)
        self.sock.close()


@pytest.fixture
def scripted(tmp_path):
    sim_port, gcs_port, gcs_local, api_port, api_local = free_udp_ports(5)
    fake = FakeSim(sim_port)
    gcs = Gcs(gcs_port)
    err = open(tmp_path / "ap.err", "w")  # noqa: SIM115 (closed below)
    ap = subprocess.Popen(
        [sys.executable, "-m", "autopilot", "--sim-port", str(sim_port), "--gcs-port", str(gcs_port),
         "--gcs-local-port", str(gcs_local), "--api-port", str(api_port), "--api-local-port", str(api_local),
         "--no-log"],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=err,
    )  # fmt: skip
    ap.err_path = tmp_path / "ap.err"
    try:
        gcs.wait(
            "HEARTBEAT",
            lambda m: m.get_srcComponent() == 1 and m.system_status == mavlink2.MAV_STATE_STANDBY,
            timeout=120,
        )
        yield fake, gcs, ap
    finally:
        _stop(ap)
        err.close()
        fake.close()
        gcs.close()


def _texts(gcs) -> str:
    with gcs.lock:
        return " | ".join(m.text for m in gcs.log["STATUSTEXT"])


def test_the_simulators_out_of_range_times_are_dropped_counted_and_change_nothing(scripted):
    fake, gcs, ap = scripted
    fake.wait_time(1_500_000)
    t_inject = fake.t_us
    k = len(fake.replies_since(0))
    bad = (t_inject + 10_000_000, UINT64_MAX, t_inject - 500_000)
    for t in bad:
        fake.inject(state_datagram(t, z=-50.0))
    # and a stranger sends the 10 s future state straight to the autopilot's simulator-side socket
    # (connected to the simulator: the kernel drops them, the autopilot never sees them)
    local = int(re.search(r"sim 127\.0\.0\.1:\d+ from (\d+)", ap.err_path.read_text()).group(1))
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind((HOST, 0))
    stranger.settimeout(0.5)
    try:
        for _ in range(3):
            stranger.sendto(state_datagram(t_inject + 10_000_000, z=-50.0), (HOST, local))
        fake.wait_time(t_inject + 500_000)
        times = [t for t, _ in fake.replies_since(k)]  # now, long before the simulator reaches +10 s
        with pytest.raises(TimeoutError):
            stranger.recv(65536)  # nothing back to the stranger
    finally:
        stranger.close()
    assert not set(bad) & set(times), sorted(set(bad) & set(times))  # no reply to any of them
    genuine = sorted(set(times))
    assert genuine == list(range(t_inject, genuine[-1] + 1, 4000))  # every genuine state was answered

    def later_position():
        m = gcs.latest("LOCAL_POSITION_NED")
        return m if m is not None and m.time_boot_ms > t_inject // 1000 + 200 else None

    pos = gcs.wait_until(later_position, what="telemetry after the injection")
    assert pos.time_boot_ms < fake.t_us // 1000 + 100 and abs(pos.z) < 1e-6  # no jump, no reset, z untouched
    assert "clock reset" not in _texts(gcs) and "out of range" in _texts(gcs)
    assert gcs.latest("HEARTBEAT").system_status == mavlink2.MAV_STATE_STANDBY
    gcs.wait_until(lambda: gcs.latest("SYS_STATUS").errors_comm >= 3, what="drops counted in SYS_STATUS")
    _stop(ap)
    summary = ap.err_path.read_text()
    assert re.search(r"\b3 HIL times out of range", summary), summary
    assert re.search(r"\b0 strangers' datagrams", summary), summary  # the kernel dropped them


def test_bad_states_fly_on_the_last_good_one_degraded_until_good_again(scripted):
    fake, gcs, ap = scripted
    fake.wait_time(400_000)
    # the failsafe land after COM_SIM_BAD_T off: this case is about flying on the last good state
    gcs.send(gcs.mav.param_set_encode(1, 1, b"COM_SIM_BAD_T", 0.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    gcs.wait("PARAM_VALUE", lambda m: m.param_id == "COM_SIM_BAD_T" and m.param_value == 0.0)
    assert gcs.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0).result == mavlink2.MAV_RESULT_ACCEPTED
    assert gcs.command(mavlink2.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 6, 3.0).result == mavlink2.MAV_RESULT_ACCEPTED
    fake.wait_time(fake.t_us + 200_000)
    k = len(fake.replies_since(0))
    for kind in ("nan", "no_pose"):
        n = gcs.mark("STATUSTEXT")
        fake.kind = kind
        t0 = fake.t_us
        fake.wait_time(t0 + 2_000_000)  # every bad exchange is answered: time goes on
        hb = gcs.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1, start=gcs.mark("HEARTBEAT"))
        assert hb.system_status == mavlink2.MAV_STATE_CRITICAL and hb.base_mode & 128  # degraded, armed
        status = gcs.wait("SYS_STATUS", start=gcs.mark("SYS_STATUS"))
        assert not status.onboard_control_sensors_health & mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO
        if kind == "nan":
            gcs.text_after(n, "simulator state invalid")
    flying = fake.replies_since(k)
    assert len(flying) > 400 and all(min(speeds) > 100.0 for _, speeds in flying)  # motors running throughout
    assert fake.sent_kinds["nan"] > 400 and fake.sent_kinds["no_pose"] > 400
    n = gcs.mark("STATUSTEXT")
    fake.kind = "good"
    gcs.text_after(n, "simulator state valid again")
    gcs.wait_until(lambda: gcs.latest("HEARTBEAT", 1).system_status == mavlink2.MAV_STATE_ACTIVE, what="ACTIVE")
    assert gcs.latest("HEARTBEAT", 1).base_mode & 128 and ap.poll() is None
