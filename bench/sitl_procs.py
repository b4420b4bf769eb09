"""Launch ``sitl-sim`` + ``sitl-autopilot`` on free loopback ports and watch them as a GCS, with
the project's own launcher and client (``gcs_tools.processes``, ``gcs_tools.link``).

Shared by the process benchmarks (lockstep, real-time jitter, memory). Nothing here is timed
by itself; every wait is bounded and every process started here is stopped.

The ground station (:class:`GroundStation`) is a :class:`gcs_tools.link.GcsLink` on the UDP port
the autopilot streams telemetry to: it keeps ``(wall_s, time_boot_ms)`` of each ATTITUDE (the
autopilot clock: simulated time in lockstep), optionally with kernel receive timestamps
(``SO_TIMESTAMPNS``) so that its own scheduling does not show up as autopilot jitter; the
telemetry it does not need is logged nowhere and not decoded.
"""

from __future__ import annotations

import math
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools.link import AUTOPILOT, CommandFailed, GcsLink, LinkError  # noqa: E402
from gcs_tools.processes import Ports, SitlProcesses, free_udp_ports  # noqa: E402, F401 (re-exported)

START_TIMEOUT_S = 60.0  # imports + JIT cache load of a cold process on a busy 2-core machine
STOP_TIMEOUT_S = 10.0
# decoded by the ground station; the rest of the telemetry is skipped undecoded
_WANTED = frozenset(
    (
        mavlink2.MAVLINK_MSG_ID_ATTITUDE,
        mavlink2.MAVLINK_MSG_ID_HEARTBEAT,
        mavlink2.MAVLINK_MSG_ID_SYS_STATUS,
        mavlink2.MAVLINK_MSG_ID_COMMAND_ACK,
        mavlink2.MAVLINK_MSG_ID_STATUSTEXT,
        mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    )
)


def progress(text: str) -> None:
    """One progress line on stderr."""
    print(f"[bench] {text}", file=sys.stderr, flush=True)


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
    """The bench's view of the autopilot through one :class:`GcsLink` (module docstring)."""

    def __init__(self, kernel_timestamps: bool = False):
        self.link = GcsLink.open("udpin:127.0.0.1:0", kernel_timestamps=kernel_timestamps)
        self.link.skip_ids = set(mavlink2.mavlink_map) - _WANTED
        self.port = self.link.conn.port.getsockname()[1]
        self.attitude: list[tuple[float, int]] = []  # (receive wall [s], time_boot_ms)
        self.statustext: list[str] = []
        self.base_mode = 0
        self.sys_status_overruns: int | None = None  # SYS_STATUS.errors_count1 (the autopilot's overruns)
        self.sys_status_seen = 0
        self.record_attitude = True
        self.observers: list[Callable[[object, float], None]] = []  # (message, receive wall [s])
        self.link.handlers.append(self._handle)

    def close(self) -> None:
        self.link.close()

    def poll(self, timeout_s: float) -> int:
        """Handle whatever arrives within ``timeout_s``; returns the messages decoded."""
        return self.link.pump(timeout_s)

    def _handle(self, msg) -> None:
        wall = self.link.rx_wall_s
        mid = msg.get_msgId()
        if mid == mavlink2.MAVLINK_MSG_ID_ATTITUDE:
            if self.record_attitude:
                self.attitude.append((wall, msg.time_boot_ms))
        elif mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT and msg.get_srcComponent() == 1:
            self.base_mode = msg.base_mode
        elif mid == mavlink2.MAVLINK_MSG_ID_SYS_STATUS and msg.get_srcComponent() == 1:
            self.sys_status_overruns = msg.errors_count1
            self.sys_status_seen += 1
        elif mid == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
            self.statustext.append(msg.text)
        for obs in self.observers:
            obs(msg, wall)

    def command(self, command: int, *params: float, timeout_s: float = 10.0, retry_s: float = 0.5) -> int:
        """COMMAND_LONG to the autopilot, re-sent until acknowledged; returns the MAV_RESULT."""
        p = list(params) + [math.nan] * (7 - len(params))
        retries = max(0, int(timeout_s / retry_s) - 1)
        try:
            return self.link.command_long(command, p, target=AUTOPILOT, timeout_s=retry_s, retries=retries, check=False)
        except CommandFailed as exc:
            return exc.result
        except LinkError as exc:
            raise TimeoutError(f"{exc} (status texts: {self.statustext[-5:]})") from None

    def overruns_now(self, timeout_s: float = 5.0) -> int | None:
        """The autopilot's overrun count now (SYS_STATUS.errors_count1, asked for by REQUEST_MESSAGE)."""
        seen = self.sys_status_seen
        result = self.command(
            mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_SYS_STATUS), timeout_s=timeout_s
        )
        if result != mavlink2.MAV_RESULT_ACCEPTED:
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

    procs: SitlProcesses
    gcs: GroundStation
    workdir: Path
    owns_workdir: bool = False  # a temporary directory made by start_pair: removed by stop()
    summary: dict = field(default_factory=dict)

    @property
    def sim(self):
        return self.procs.sim

    @property
    def autopilot(self):
        return self.procs.autopilot

    def alive(self) -> bool:
        return self.sim.poll() is None and self.autopilot.poll() is None

    def stop(self) -> dict:
        """Stop both (autopilot first, so the simulator sees no stale peer) and parse their summaries."""
        self.procs.stop(STOP_TIMEOUT_S)
        self.gcs.close()
        self.summary = parse_summaries(self.sim.stderr_text(), self.autopilot.stderr_text())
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
    hil_key: bool = True,
) -> SitlPair:
    """Start both processes (lockstep unless ``realtime``) and wait until telemetry flows.

    ``hil_key``: the pair authenticated by a fresh HIL secret (the launcher's default), else not.

    ``wrap_sim`` / ``wrap_ap``: a command prefix (e.g. py-spy) for the process. The processes run
    with this interpreter; their output goes to ``sim.log`` / ``autopilot.log`` in ``workdir``.
    """
    owns = workdir is None
    workdir = Path(workdir or tempfile.mkdtemp(prefix="difftraj-bench-"))
    gcs = GroundStation(kernel_timestamps=kernel_timestamps)
    procs = SitlProcesses(
        workdir,
        rate_hz=rate_hz,
        physics_rate_hz=physics_rate_hz,
        realtime=realtime,
        speed="1" if realtime else speed,
        sim_duration_s=sim_duration_s,
        share_cpu=False,
        autopilot_log=log,
        extra_sim_args=tuple(extra_sim),
        extra_autopilot_args=(("--no-lockstep",) if realtime else ()) + tuple(extra_ap),
        wrap_sim=tuple(wrap_sim),
        wrap_autopilot=tuple(wrap_ap),
        ports=Ports.allocate(gcs=gcs.port),
        **({} if hil_key else {"hil_key": None}),
    )
    pair = SitlPair(procs, gcs, workdir, owns_workdir=owns)
    end = time.monotonic() + START_TIMEOUT_S
    try:
        procs.start_sim()
        procs.start_autopilot()
        while not gcs.attitude:
            if time.monotonic() > end or not pair.alive():
                raise RuntimeError(
                    "the SITL processes did not start streaming telemetry:\n--- sim:\n"
                    + procs.sim.stderr_text()[-2000:]
                    + "\n--- autopilot:\n"
                    + procs.autopilot.stderr_text()[-2000:]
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
