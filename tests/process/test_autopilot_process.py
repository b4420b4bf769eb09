"""The ``sitl-autopilot`` process with the real ``sitl-sim`` over loopback UDP, driven by a
pymavlink ground station: flight, offboard, parameters, commands, routing, robustness, logs,
simulator loss and restart. Ports are ephemeral per module; every wait has a timeout; processes
are killed in finalizers. The simulator runs capped at a few times real time so that the
client keeps up with telemetry (rates are per simulated second)."""

import collections
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.param_table import all_param_specs  # noqa: E402
from gcs_tools.processes import free_udp_ports  # noqa: E402
from sitl_common import px4  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SPEED = "4"
NAN = float("nan")
POS_ONLY = 8 | 16 | 32 | 64 | 128 | 256 | 2048


class Gcs:
    """A ground station bound on 127.0.0.1:port; a thread drains and parses everything."""

    KEEP = {
        "COMMAND_ACK",
        "STATUSTEXT",
        "PARAM_VALUE",
        "HEARTBEAT",
        "MISSION_COUNT",
        "PING",
        "AUTOPILOT_VERSION",
        "FILE_TRANSFER_PROTOCOL",
        "SYS_STATUS",
    }

    def __init__(self, port: int, sysid: int = 255, compid: int = 190):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.peer = None
        self.lock = threading.Lock()
        self.send_lock = threading.Lock()
        self.last = {}
        self.log = collections.defaultdict(list)
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        next_hb = 0.0
        while self.running:
            if self.peer is not None and time.time() >= next_hb:  # 1 Hz, as ground stations do
                next_hb = time.time() + 1.0
                self.send(self.mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0))
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            self.peer = addr
            try:
                msgs = self.parser.parse_buffer(data) or []
            except Exception:
                msgs = []
            with self.lock:
                for m in msgs:
                    t = m.get_type()
                    self.last[(t, m.get_srcComponent())] = m
                    if t in self.KEEP:
                        self.log[t].append(m)

    def mark(self, t: str) -> int:
        with self.lock:
            return len(self.log[t])

    def send(self, msg) -> None:
        end = time.time() + 10
        while self.peer is None and time.time() < end:
            time.sleep(0.01)
        with self.send_lock:
            self.sock.sendto(msg.pack(self.mav), self.peer)
            self.mav.seq = (self.mav.seq + 1) & 0xFF

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.peer)

    def wait(self, t, cond=lambda m: True, timeout=10.0, start=0):
        end = time.time() + timeout
        while time.time() < end:
            with self.lock:
                for m in self.log[t][start:]:
                    if cond(m):
                        return m
            time.sleep(0.01)
        texts = [m.text for m in self.log["STATUSTEXT"]]
        raise AssertionError(f"no {t} matching within {timeout} s (after #{start}; STATUSTEXTs: {texts})")

    def latest(self, t, comp=1):
        with self.lock:
            return self.last.get((t, comp))

    def wait_until(self, fn, timeout=10.0, what="condition"):
        end = time.time() + timeout
        while time.time() < end:
            v = fn()
            if v:
                return v
            time.sleep(0.02)
        raise AssertionError(f"{what} not reached within {timeout} s")

    def command(self, command, *params, target=(1, 1), timeout=5.0):
        p = list(params) + [NAN] * (7 - len(params))
        n = self.mark("COMMAND_ACK")
        self.send(self.mav.command_long_encode(target[0], target[1], command, 0, *p))
        return self.wait("COMMAND_ACK", lambda m: m.command == command, timeout, n)

    def text_after(self, n, needle, timeout=5.0):
        return self.wait("STATUSTEXT", lambda m: needle in m.text, timeout, n)

    def close(self):
        self.running = False
        self.thread.join(1.0)
        self.sock.close()


def _start_sim(port: int, err_path: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "simulator", "--port", str(port), "--speed", SPEED],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=open(err_path, "w"),
    )


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGUSR1)  # the autopilot dumps its stacks to its stderr log
            time.sleep(0.5)
            proc.kill()
            proc.wait(5)


class Stack:
    pass


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ap")
    s = Stack()
    s.tmp = tmp
    s.sim_port, s.gcs_port, s.gcs_local, s.api_port, s.api_local = free_udp_ports(5)
    s.sim = _start_sim(s.sim_port, tmp / "sim.err")
    s.gcs = Gcs(s.gcs_port)
    s.ap = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "autopilot",
            "--sim-port",
            str(s.sim_port),
            "--gcs-port",
            str(s.gcs_port),
            "--gcs-local-port",
            str(s.gcs_local),
            "--api-port",
            str(s.api_port),
            "--api-local-port",
            str(s.api_local),
            "--log-dir",
            str(tmp / "logs"),
            "--save-params",
            str(tmp / "saved.yaml"),
        ],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=open(tmp / "ap.err", "w"),
    )
    try:
        s.gcs.wait(
            "HEARTBEAT",
            lambda m: m.get_srcComponent() == 1 and m.system_status == mavlink2.MAV_STATE_STANDBY,
            timeout=120,
        )
        yield s
    finally:
        _stop(s.ap)
        _stop(s.sim)
        s.gcs.close()


def _z(gcs):
    m = gcs.latest("LOCAL_POSITION_NED")
    return None if m is None else m.z


def _hb(gcs):
    return gcs.latest("HEARTBEAT", 1)


def test_heartbeat_identity(stack):
    hb = _hb(stack.gcs)
    assert hb.type == mavlink2.MAV_TYPE_QUADROTOR and hb.autopilot == mavlink2.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and not hb.base_mode & 128
    assert hb.custom_mode == px4.HOLD_MODE
    # the simulator's (1 Hz wall), routed through us
    stack.gcs.wait_until(lambda: stack.gcs.latest("HEARTBEAT", 25), timeout=5, what="simulator heartbeat")


def test_arm_takeoff_hold_land_disarm(stack):
    g = stack.gcs
    ack = g.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED and (ack.target_system, ack.target_component) == (255, 190)
    g.wait_until(lambda: _hb(g).base_mode & 128, what="armed heartbeat")
    assert g.command(mavlink2.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 3.0).result == 0
    g.wait_until(
        lambda: _hb(g).custom_mode == px4.TAKEOFF_MODE or _hb(g).custom_mode == px4.HOLD_MODE, what="takeoff mode"
    )
    g.wait_until(lambda: _hb(g).custom_mode == px4.HOLD_MODE and _z(g) < -2.7, timeout=20, what="hold at 3 m")
    ext = g.latest("EXTENDED_SYS_STATE")
    assert ext.landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR
    d = g.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert d.result == mavlink2.MAV_RESULT_DENIED  # in flight
    # MAVProxy's `param set CTRL_TYPE 2` in flight: INT32, the int's bytes as the float; the reason
    # given is the real one, not that of the float the bytes make (2.8e-45 "is not an integer")
    n, nv = g.mark("STATUSTEXT"), g.mark("PARAM_VALUE")
    raw = struct.unpack("<f", struct.pack("<i", 2))[0]
    g.send(g.mav.param_set_encode(1, 1, b"CTRL_TYPE", raw, mavlink2.MAV_PARAM_TYPE_INT32))
    g.text_after(n, "flying")  # the reason's second 50-character chunk
    why = "".join(m.text for m in g.log["STATUSTEXT"][n:])
    assert "CTRL_TYPE changes only when not flying" in why and "integer" not in why, why
    echo = g.wait("PARAM_VALUE", lambda x: x.param_id == "CTRL_TYPE", start=nv)
    assert struct.unpack("<i", struct.pack("<f", echo.param_value))[0] == 0  # unchanged
    time.sleep(1.0)
    assert abs(_z(g) + 3.0) < 0.3  # holding
    assert g.command(mavlink2.MAV_CMD_NAV_LAND).result == 0
    g.wait_until(lambda: _hb(g).custom_mode == px4.LAND_MODE or not _hb(g).base_mode & 128, what="land mode")
    g.wait_until(lambda: not _hb(g).base_mode & 128, timeout=30, what="disarmed after landing")
    assert _z(g) > -0.1
    assert g.latest("EXTENDED_SYS_STATE").landed_state == mavlink2.MAV_LANDED_STATE_ON_GROUND


def test_offboard_live_stream_then_loss_falls_back_to_hold(stack):
    g = stack.gcs
    g.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.command(mavlink2.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 2.0)
    g.wait_until(lambda: _hb(g).custom_mode == px4.HOLD_MODE and _z(g) < -1.7, timeout=20, what="hold")
    d = g.command(mavlink2.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert d.result == mavlink2.MAV_RESULT_DENIED  # no stream yet
    stop = threading.Event()

    def stream():
        while not stop.is_set():
            g.send(
                g.mav.set_position_target_local_ned_encode(
                    0, 1, 1, 1, POS_ONLY, 1.0, 0.0, -2.0, NAN, NAN, NAN, NAN, NAN, NAN, 0.0, NAN
                )
            )
            time.sleep(0.05)

    th = threading.Thread(target=stream, daemon=True)
    th.start()
    try:
        time.sleep(0.3)
        assert g.command(mavlink2.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == 0
        g.wait_until(lambda: _hb(g).custom_mode == px4.OFFBOARD_MODE, what="offboard heartbeat")
        g.wait_until(lambda: g.latest("LOCAL_POSITION_NED").x > 0.85, timeout=20, what="moved to x = 1 m")
        tgt = g.latest("POSITION_TARGET_LOCAL_NED")
        assert abs(tgt.x - 1.0) < 0.3 and abs(tgt.z + 2.0) < 0.3  # the reference the law tracks
        n = g.mark("STATUSTEXT")
        # a NaN setpoint is rejected with a reason and changes nothing
        g.send(
            g.mav.set_position_target_local_ned_encode(
                0, 1, 1, 1, POS_ONLY, NAN, 0.0, -2.0, NAN, NAN, NAN, NAN, NAN, NAN, 0.0, NAN
            )
        )
        g.text_after(n, "not finite")
    finally:
        stop.set()
        th.join(2)
    n = g.mark("STATUSTEXT")
    g.text_after(n, "setpoints lost", timeout=10)
    g.wait_until(lambda: _hb(g).custom_mode == px4.HOLD_MODE, what="hold after stream loss")
    assert g.command(mavlink2.MAV_CMD_NAV_LAND).result == 0
    g.wait_until(lambda: not _hb(g).base_mode & 128, timeout=30, what="disarmed after landing")


def test_param_list_is_consistent(stack):
    g = stack.gcs
    n0 = g.mark("PARAM_VALUE")
    g.send(g.mav.param_request_list_encode(1, 1))
    count = len(all_param_specs())
    mine = g.wait_until(
        lambda: (lambda ms: ms if len({m.param_index for m in ms}) == count else None)(
            [m for m in g.log["PARAM_VALUE"][n0:] if m.get_srcComponent() == 1]
        ),
        what="all parameters",
    )
    assert {m.param_count for m in mine} == {count}
    assert {m.param_index for m in mine} == set(range(count))
    by_name = {m.param_id: m for m in mine}
    ct = by_name["CTRL_TYPE"]
    assert ct.param_type == mavlink2.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", ct.param_value))[0] == 0  # PX4 bytewise int
    assert by_name["PAP_KV"].param_type == mavlink2.MAV_PARAM_TYPE_REAL32
    assert "COM_OF_LOSS_T" in by_name and "MIS_TAKEOFF_ALT" in by_name


def test_param_read_and_set(stack):
    g = stack.gcs
    n = g.mark("PARAM_VALUE")
    g.send(g.mav.param_request_read_encode(1, 1, b"PAP_KV", -1))
    m = g.wait("PARAM_VALUE", lambda m: m.param_id == "PAP_KV", start=n)
    n = g.mark("PARAM_VALUE")
    g.send(g.mav.param_request_read_encode(1, 1, b"", m.param_index))
    assert g.wait("PARAM_VALUE", lambda x: x.get_srcComponent() == 1, start=n).param_id == "PAP_KV"
    n = g.mark("PARAM_VALUE")
    g.send(g.mav.param_set_encode(1, 1, b"PAP_KV", 2.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    assert g.wait("PARAM_VALUE", lambda x: x.param_id == "PAP_KV", start=n).param_value == pytest.approx(2.0)
    n, nt = g.mark("PARAM_VALUE"), g.mark("STATUSTEXT")
    g.send(g.mav.param_set_encode(1, 1, b"PAP_KV", 1e6, mavlink2.MAV_PARAM_TYPE_REAL32))
    assert g.wait("PARAM_VALUE", lambda x: x.param_id == "PAP_KV", start=n).param_value == pytest.approx(2.0)
    g.text_after(nt, "PAP_KV")
    n = g.mark("PARAM_VALUE")
    raw = struct.unpack("<f", struct.pack("<i", 2))[0]
    g.send(g.mav.param_set_encode(1, 1, b"CTRL_TYPE", raw, mavlink2.MAV_PARAM_TYPE_INT32))
    echo = g.wait("PARAM_VALUE", lambda x: x.param_id == "CTRL_TYPE", start=n)
    assert struct.unpack("<i", struct.pack("<f", echo.param_value))[0] == 2
    n = g.mark("PARAM_VALUE")
    g.send(g.mav.param_set_encode(1, 1, b"CTRL_TYPE", 0.0, mavlink2.MAV_PARAM_TYPE_INT32))
    echo = g.wait("PARAM_VALUE", lambda x: x.param_id == "CTRL_TYPE", start=n)
    assert struct.unpack("<i", struct.pack("<f", echo.param_value))[0] == 0


def test_simulator_params_are_reached_through_the_autopilot(stack):
    g = stack.gcs
    n = g.mark("PARAM_VALUE")
    g.send(g.mav.param_request_read_encode(1, 25, b"SIM_MASS", -1))
    m = g.wait("PARAM_VALUE", lambda m: m.param_id == "SIM_MASS", start=n)
    assert m.get_srcComponent() == 25 and m.param_value > 0


def test_commands_and_requests(stack):
    g = stack.gcs
    ack = g.command(31000)  # MAV_CMD_WAYPOINT_USER_1: not ours
    assert ack.result == mavlink2.MAV_RESULT_UNSUPPORTED and ack.target_system == 255
    n = g.mark("AUTOPILOT_VERSION")
    assert g.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, 148).result == 0
    v = g.wait("AUTOPILOT_VERSION", start=n)
    for cap in (
        mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
        mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT,
    ):
        assert v.capabilities & cap
    assert (
        g.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, 397).result == mavlink2.MAV_RESULT_UNSUPPORTED
    )  # COMPONENT_INFORMATION
    assert g.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 32, 1e6).result == 0
    assert g.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 32, 0).result == 0  # back to default
    assert g.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1e6).result == mavlink2.MAV_RESULT_DENIED
    n = g.mark("MISSION_COUNT")
    g.send(g.mav.mission_request_list_encode(1, 1, mavlink2.MAV_MISSION_TYPE_FENCE))
    mc = g.wait("MISSION_COUNT", start=n)
    assert mc.count == 0 and mc.mission_type == mavlink2.MAV_MISSION_TYPE_FENCE
    n = g.mark("PING")
    g.send(g.mav.ping_encode(123456, 7, 0, 0))
    p = g.wait("PING", lambda m: m.get_srcComponent() == 1, start=n)
    assert (p.time_usec, p.seq, p.target_system) == (123456, 7, 255)
    n = g.mark("FILE_TRANSFER_PROTOCOL")
    g.send(g.mav.file_transfer_protocol_encode(0, 1, 1, [0] * 251))
    nak = bytes(g.wait("FILE_TRANSFER_PROTOCOL", start=n).payload)
    assert nak[3] == 129  # NAK


def test_malformed_input_neither_crashes_nor_stalls(stack):
    g = stack.gcs
    good = g.mav.ping_encode(1, 1, 0, 0).pack(g.mav)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    for junk in (
        b"",
        b"\xfd",
        b"\x00" * 300,
        good[:7],
        bytes(bad_crc),
        os.urandom(64),
        good + good[:5],
        b"\xfe\x05" + os.urandom(20),
    ):
        g.send_raw(junk)
    n = g.mark("PING")
    g.send(g.mav.ping_encode(42, 9, 0, 0))
    assert g.wait("PING", lambda m: m.seq == 9 and m.get_srcComponent() == 1, start=n).time_usec == 42
    g.wait_until(lambda: g.latest("SYS_STATUS").errors_comm > 0, what="drops counted in SYS_STATUS")
    assert stack.ap.poll() is None


def test_simulator_loss_and_restart(stack):
    g = stack.gcs
    n = g.mark("STATUSTEXT")
    _stop(stack.sim)
    g.text_after(n, "simulator link lost", timeout=10)
    g.wait_until(lambda: _hb(g).system_status == mavlink2.MAV_STATE_CRITICAL, timeout=5, what="CRITICAL heartbeat")
    n = g.mark("STATUSTEXT")
    stack.sim = _start_sim(stack.sim_port, stack.tmp / "sim2.err")
    g.text_after(n, "simulator link up", timeout=30)
    g.wait_until(lambda: _hb(g).system_status == mavlink2.MAV_STATE_STANDBY, timeout=5, what="STANDBY heartbeat")
    assert stack.ap.poll() is None


def test_sigterm_exits_cleanly_and_the_tlog_is_complete(stack):
    stack.ap.send_signal(signal.SIGTERM)
    assert stack.ap.wait(10) == 0
    logs = list((stack.tmp / "logs").glob("*_i0.tlog"))
    assert len(logs) == 1
    log = mavutil.mavlink_connection(str(logs[0]))
    seen = collections.Counter()
    acks = []
    while (m := log.recv_match()) is not None:
        seen[m.get_type()] += 1
        if m.get_type() == "COMMAND_ACK":
            acks.append(m.command)
    # both directions: what the GCS sent and what it got
    assert seen["COMMAND_LONG"] >= 5 and mavlink2.MAV_CMD_NAV_TAKEOFF in acks
    assert seen["PARAM_SET"] >= 3 and seen["HEARTBEAT"] > 0 and seen["LOCAL_POSITION_NED"] > 0
    assert "HIL_SENSOR" not in seen and "HIL_ACTUATOR_CONTROLS" not in seen
    assert (stack.tmp / "saved.yaml").read_text().count(":") == len(all_param_specs())


def test_bad_gcs_host_is_a_clear_error(capsys):
    from autopilot.__main__ import main

    assert main(["--gcs-host", "not-an-address", "--no-log", "--duration", "0"]) == 2
    err = capsys.readouterr().err
    assert "--gcs-host 'not-an-address' is not an IPv4 address" in err and "Traceback" not in err
