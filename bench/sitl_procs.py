"""Launch ``sitl-sim`` + ``sitl-autopilot`` on free loopback ports and watch them as a GCS.

Shared by the process benchmarks (lockstep, real-time jitter, memory). Nothing here is timed
by itself; every wait is bounded and every process started here is stopped by its own PID.

The ground station (:class:`GroundStation`) binds the UDP port the autopilot streams telemetry
to, parses every datagram with pymavlink's ``parse_buffer`` (what a real GCS pays), keeps
``(wall_s, time_boot_ms)`` of each ATTITUDE (the autopilot clock: simulated time in lockstep),
and can take kernel receive timestamps (``SO_TIMESTAMPNS``) so that its own scheduling does not
show up as autopilot jitter.
"""

from __future__ import annotations

import math
import os
import re
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

START_TIMEOUT_S = 60.0  # imports + JIT cache load of a cold process on a busy 2-core machine
STOP_TIMEOUT_S = 10.0
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)
_TIMESPEC = struct.Struct("qq")


def progress(text: str) -> None:
    """One progress line on stderr."""
    print(f"[bench] {text}", file=sys.stderr, flush=True)


def free_udp_ports(n: int) -> list[int]:
    """``n`` distinct UDP ports free on 127.0.0.1 right now (bound then released)."""
    socks, ports = [], []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
            ports.append(s.getsockname()[1])
    finally:
        for s in socks:
            s.close()
    return ports


def rss_mb(pid: int) -> float:
    """Resident set size [MB] of ``pid`` from /proc/PID/status (VmRSS); NaN if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return math.nan


class GroundStation:
    """A pymavlink listener on the autopilot's GCS port; sends commands back to it."""

    def __init__(self, kernel_timestamps: bool = False):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.kernel_timestamps = kernel_timestamps
        if kernel_timestamps:
            self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True
        self.peer: tuple | None = None  # the autopilot's GCS link (learned from its packets)
        self.attitude: list[tuple[float, int]] = []  # (receive wall [s], time_boot_ms)
        self.acks: dict[int, int] = {}  # command -> MAV_RESULT
        self.statustext: list[str] = []
        self.base_mode = 0
        self.sys_status_overruns: int | None = None  # SYS_STATUS.errors_count1 (the autopilot's overruns)
        self.sys_status_seen = 0
        self.record_attitude = True
        self.datagrams = 0
        self._next_hb = 0.0

    def close(self) -> None:
        self.sock.close()

    def _recv_one(self) -> tuple[bytes, float]:
        if not self.kernel_timestamps:
            data, addr = self.sock.recvfrom(65536)
            self.peer = addr
            return data, time.time()
        data, anc, _flags, addr = self.sock.recvmsg(65536, 64)
        self.peer = addr
        for level, kind, payload in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(payload) >= 16:
                sec, nsec = _TIMESPEC.unpack(payload[:16])
                return data, sec + nsec * 1e-9
        return data, time.time()

    def poll(self, timeout_s: float) -> int:
        """Receive and parse whatever arrives within ``timeout_s``; returns datagrams read."""
        n = 0
        end = time.monotonic() + timeout_s
        while True:
            left = end - time.monotonic()
            r, _, _ = select.select([self.sock], [], [], max(left, 0.0))
            if not r:
                break
            while True:
                try:
                    data, wall = self._recv_one()
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # ICMP unreachable from an earlier send
                    continue
                n += 1
                for msg in self.mav.parse_buffer(data) or ():
                    self._handle(msg, wall)
            if time.monotonic() >= end:
                break
        self.datagrams += n
        now = time.monotonic()
        if self.peer is not None and now >= self._next_hb:
            self._next_hb = now + 1.0
            self.send(self.mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        return n

    def _handle(self, msg, wall: float) -> None:
        mid = msg.get_msgId()
        if mid == mavlink2.MAVLINK_MSG_ID_ATTITUDE:
            if self.record_attitude:
                self.attitude.append((wall, msg.time_boot_ms))
        elif mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT and msg.get_srcComponent() == 1:
            self.base_mode = msg.base_mode
        elif mid == mavlink2.MAVLINK_MSG_ID_SYS_STATUS and msg.get_srcComponent() == 1:
            self.sys_status_overruns = msg.errors_count1
            self.sys_status_seen += 1
        elif mid == mavlink2.MAVLINK_MSG_ID_COMMAND_ACK:
            self.acks[msg.command] = msg.result
        elif mid == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
            self.statustext.append(msg.text)

    def send(self, msg) -> None:
        if self.peer is not None:
            try:
                self.sock.sendto(msg.pack(self.mav), self.peer)
            except OSError:
                pass

    def command(self, command: int, *params: float, timeout_s: float = 10.0, retry_s: float = 0.5) -> int:
        """COMMAND_LONG to the autopilot (1, 1), re-sent until acknowledged; returns MAV_RESULT."""
        p = list(params) + [math.nan] * (7 - len(params))
        end = time.monotonic() + timeout_s
        self.acks.pop(command, None)
        while time.monotonic() < end:
            self.send(self.mav.command_long_encode(1, 1, command, 0, *p))
            t_retry = time.monotonic() + retry_s
            while time.monotonic() < min(t_retry, end):
                self.poll(0.02)
                if command in self.acks:
                    return self.acks[command]
        raise TimeoutError(
            f"no COMMAND_ACK for command {command} within {timeout_s:g} s (status texts: {self.statustext[-5:]})"
        )

    def overruns_now(self, timeout_s: float = 5.0) -> int | None:
        """The autopilot's overrun count now (SYS_STATUS.errors_count1, asked for by REQUEST_MESSAGE)."""
        seen = self.sys_status_seen
        if (
            self.command(
                mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_SYS_STATUS), timeout_s=timeout_s
            )
            != mavlink2.MAV_RESULT_ACCEPTED
        ):
            return None
        end = time.monotonic() + timeout_s
        while self.sys_status_seen == seen and time.monotonic() < end:
            self.poll(0.01)
        return self.sys_status_overruns if self.sys_status_seen > seen else None

    def sim_time_s(self) -> float:
        """Latest autopilot clock seen in ATTITUDE [s] (NaN before the first)."""
        return self.attitude[-1][1] * 1e-3 if self.attitude else math.nan


@dataclass
class SitlPair:
    """A running ``sitl-sim`` + ``sitl-autopilot`` pair and its ground station."""

    sim: subprocess.Popen
    autopilot: subprocess.Popen
    gcs: GroundStation
    sim_log: Path
    autopilot_log: Path
    workdir: Path
    owns_workdir: bool = False  # a temporary directory made by start_pair: removed by stop()
    summary: dict = field(default_factory=dict)

    def alive(self) -> bool:
        return self.sim.poll() is None and self.autopilot.poll() is None

    def stop(self) -> dict:
        """SIGTERM both (autopilot first, so the simulator sees no stale peer), wait, parse summaries."""
        for proc in (self.autopilot, self.sim):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in (self.autopilot, self.sim):
            try:
                proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=STOP_TIMEOUT_S)
        self.gcs.close()
        self.summary = parse_summaries(
            self.sim_log.read_text(errors="replace"), self.autopilot_log.read_text(errors="replace")
        )
        if self.owns_workdir:
            shutil.rmtree(self.workdir, ignore_errors=True)
        return self.summary


_SIM_RE = re.compile(
    r"stopped at t = ([\d.]+) s: (\d+) exchanges, real-time factor ([\d.]+), (\d+) re-sends, "
    r"(\d+) stale replies, (\d+) dropped"
)
_AP_RE = re.compile(r"(\d+) control steps, (\d+) overruns, (\d+) control errors")


def parse_summaries(sim_text: str, ap_text: str) -> dict:
    """The exit lines of both processes as numbers (missing keys when a line is absent)."""
    out: dict = {}
    m = _SIM_RE.search(sim_text)
    if m:
        out.update(
            sim_t_s=float(m[1]),
            sim_exchanges=int(m[2]),
            sim_rtf_incl_startup=float(m[3]),
            sim_resends=int(m[4]),
            sim_stale=int(m[5]),
            sim_dropped=int(m[6]),
        )
    m = _AP_RE.search(ap_text)
    if m:
        out.update(ap_steps=int(m[1]), ap_overruns=int(m[2]), ap_control_errors=int(m[3]))
    return out


def start_pair(
    rate_hz: float,
    *,
    physics_rate_hz: float = 1000.0,
    realtime: bool = False,
    speed: str = "max",
    log: bool = False,
    sim_duration_s: float | None = None,
    kernel_timestamps: bool = False,
    extra_sim: tuple = (),
    extra_ap: tuple = (),
    workdir: Path | None = None,
    wrap_sim: tuple = (),
    wrap_ap: tuple = (),
) -> SitlPair:
    """Start both processes (lockstep unless ``realtime``) and wait until telemetry flows.

    ``wrap_sim`` / ``wrap_ap``: a command prefix (e.g. py-spy) for the process. The processes run
    from the repository with this interpreter; their stderr goes to files in ``workdir``.
    """
    owns = workdir is None
    workdir = Path(workdir or tempfile.mkdtemp(prefix="difftraj-bench-"))
    sim_port, gcs_local, api_local, api_port = free_udp_ports(4)
    gcs = GroundStation(kernel_timestamps=kernel_timestamps)
    sim_cmd = [
        *wrap_sim,
        sys.executable,
        "-m",
        "simulator",
        "--port",
        str(sim_port),
        "--rate",
        f"{rate_hz:g}",
        "--physics-rate",
        f"{physics_rate_hz:g}",
    ]
    if realtime:
        sim_cmd += ["--realtime", "--speed", "1"]
    else:
        sim_cmd += ["--speed", speed]
    if sim_duration_s is not None:
        sim_cmd += ["--duration", f"{sim_duration_s:g}"]
    sim_cmd += list(extra_sim)
    ap_cmd = [
        *wrap_ap,
        sys.executable,
        "-m",
        "autopilot",
        "--rate",
        f"{rate_hz:g}",
        "--sim-port",
        str(sim_port),
        "--gcs-port",
        str(gcs.port),
        "--gcs-local-port",
        str(gcs_local),
        "--api-port",
        str(api_port),
        "--api-local-port",
        str(api_local),
    ]
    ap_cmd += ["--log-dir", str(workdir / "logs")] if log else ["--no-log"]
    if realtime:
        ap_cmd += ["--no-lockstep"]
    ap_cmd += list(extra_ap)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    sim_log, ap_log = workdir / "sim.stderr", workdir / "autopilot.stderr"
    sim = subprocess.Popen(
        sim_cmd, cwd=REPO, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=open(sim_log, "w")
    )
    ap = subprocess.Popen(
        ap_cmd, cwd=REPO, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=open(ap_log, "w")
    )
    pair = SitlPair(sim, ap, gcs, sim_log, ap_log, workdir, owns_workdir=owns)
    end = time.monotonic() + START_TIMEOUT_S
    try:
        while not gcs.attitude:
            if time.monotonic() > end or not pair.alive():
                raise RuntimeError(
                    "the SITL processes did not start streaming telemetry:\n--- sim:\n"
                    + sim_log.read_text(errors="replace")[-2000:]
                    + "\n--- autopilot:\n"
                    + ap_log.read_text(errors="replace")[-2000:]
                )
            gcs.poll(0.05)
    except BaseException:
        pair.stop()
        raise
    return pair


def take_off(pair: SitlPair, timeout_s: float = 20.0) -> None:
    """Arm and take off (default MIS_TAKEOFF_ALT); the controller then runs every control step."""
    gcs = pair.gcs
    end = time.monotonic() + timeout_s
    while True:  # arming is refused until the autopilot has a vehicle state
        result = gcs.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, timeout_s=timeout_s)
        if result == mavlink2.MAV_RESULT_ACCEPTED:
            break
        if time.monotonic() > end:
            raise RuntimeError(f"arming refused (MAV_RESULT {result}): {gcs.statustext[-3:]}")
        gcs.poll(0.2)
    result = gcs.command(mavlink2.MAV_CMD_NAV_TAKEOFF, timeout_s=timeout_s)
    if result != mavlink2.MAV_RESULT_ACCEPTED:
        raise RuntimeError(f"takeoff refused (MAV_RESULT {result}): {gcs.statustext[-3:]}")
