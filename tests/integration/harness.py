"""Test harness for the integration and real-client tests, on the project's own launcher and
ground-station client (``gcs_tools.processes``, ``gcs_tools.link``): per-test ports, the two
processes, and a ground station with the waits the tests need.

Everything here talks to 127.0.0.1 only, on ephemeral ports chosen per test. Every wait has a
timeout; :class:`Proc` terminates (then kills) its process group; :class:`Gcs` sends its own 1 Hz
HEARTBEAT (the link's) and any periodic traffic (a setpoint stream) from inside its receive loop,
so a test never needs a thread.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import struct
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools.link import GcsLink  # noqa: E402
from gcs_tools.processes import REPO_ROOT, ChildProcess, Ports, ProcessError, SitlProcesses, hil_env  # noqa: E402
from sitl_common import px4  # noqa: E402
from sitl_common.signing import generate_key  # noqa: E402

REPO = REPO_ROOT
HOST = "127.0.0.1"
AUTOPILOT_COMP = 1
SIM_COMP = 25

# PX4 custom_mode values the autopilot reports (main << 16 | sub << 24)
HOLD_MODE = px4.HOLD_MODE
TAKEOFF_MODE = px4.TAKEOFF_MODE
LAND_MODE = px4.LAND_MODE
OFFBOARD_MODE = px4.OFFBOARD_MODE
ARMED_FLAG = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
# SET_POSITION_TARGET_LOCAL_NED type_mask: position + yaw used (MAVSDK's mask), and pos+vel+yaw
MASK_POS_YAW = 2552
MASK_POS_VEL_YAW = 64 | 128 | 256 | 2048


def sigint_as_at_a_terminal() -> None:
    """``preexec_fn`` of a child that a test interrupts as a user's Ctrl-C would: SIGINT at its
    default. A shell without job control starts background jobs with SIGINT ignored (``make test
    &``, some CI runners) and children inherit that, so Python would never raise KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def float_as_int32(value: float) -> int:
    """PX4-style PARAM_VALUE of an INT32 parameter: the float's bytes read as an int32."""
    return struct.unpack("<i", struct.pack("<f", value))[0]


def int32_as_float(value: int) -> float:
    """The float whose bytes are the int32 ``value`` (PARAM_SET of an INT32 parameter, PX4 style)."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


class Proc(ChildProcess):
    """A child with ``<name>.out`` / ``<name>.err`` in ``log_dir``; AssertionError (not
    ProcessError) when a wait fails, as the tests expect."""

    def __init__(self, name: str, argv: list[str], log_dir: Path, env: dict | None = None, cwd: Path = REPO,
                 stdin=None, term_timeout: float = 10.0):  # fmt: skip
        import subprocess

        super().__init__(
            name, argv, Path(log_dir) / f"{name}.out", Path(log_dir) / f"{name}.err", env=env, cwd=cwd,
            stdin=subprocess.DEVNULL if stdin is None else stdin, term_timeout_s=term_timeout,
        )  # fmt: skip

    def wait_stderr(self, text: str, timeout: float) -> None:
        try:
            super().wait_stderr(text, timeout)
        except ProcessError as exc:
            raise AssertionError(str(exc)) from None


def _commands(ports: Ports, log_dir: Path) -> SitlProcesses:
    """The launcher's command lines, without the options the tests give themselves."""
    return SitlProcesses(log_dir, ports=ports, rate_hz=250.0, share_cpu=False)


def sim_argv(port: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "simulator", "--port", str(port), *extra]


def autopilot_argv(ports: Ports, log_dir: Path, *extra: str) -> list[str]:
    cmd = _commands(ports, log_dir).autopilot_command()
    i = cmd.index("--rate")
    del cmd[i : i + 2]  # the tests choose their own rate (default 250 Hz)
    j = cmd.index("--output")
    del cmd[j : j + 2]
    return cmd + list(extra)


@dataclass
class _Task:
    period_s: float
    fn: Callable[[], None]
    next_s: float = 0.0
    active: bool = True


# An upper bound on waiting for a process to exit after a signal: there only to end a test
# whose process hangs, never a deadline the test judges (the judgement is the exit code and what
# the process wrote). On a loaded machine a clean exit took over 20 s (issue 26).
EXIT_BOUND_S = 180.0


class WaitTimeout(AssertionError):
    pass


class Gcs:
    """A ground station on ``udpin:127.0.0.1:port`` (system 255, component 190): the project's
    :class:`gcs_tools.link.GcsLink` plus the waits and shortcuts the tests use.

    It learns the autopilot's address from the first packet it receives; :meth:`wait_heartbeat`
    before sending anything. Keeps the newest message of each (type, source component) in
    :attr:`latest`, every STATUSTEXT in :attr:`texts`.
    """

    def __init__(self, port: int = 0, source_system: int = 255, source_component: int = 190, heartbeat: bool = True):
        self.link = GcsLink.open(f"udpin:{HOST}:{port}", source_system=source_system, source_component=source_component)
        self.conn = self.link.conn
        self.port = self.conn.port.getsockname()[1]
        self.mav = self.link.mav
        self.latest: dict[tuple[str, int], object] = {}
        self.texts: list[tuple[int, int, str]] = []  # (src component, severity, text)
        self.counts: dict[str, int] = {}
        self._tasks: list[_Task] = []
        self.observers: list[Callable[[object], None]] = []
        self.link.handlers.append(self._observe)
        self.heartbeats = heartbeat

    @property
    def heartbeats(self) -> bool:
        """Whether the link sends its 1 Hz HEARTBEAT (tests pause it to lose the datalink)."""
        return self.link.send_heartbeats

    @heartbeats.setter
    def heartbeats(self, on: bool) -> None:
        self.link.send_heartbeats = bool(on)

    def close(self) -> None:
        self.link.close()

    # ------------------------------------------------------------- periodic traffic
    def every(self, period_s: float, fn: Callable[[], None]) -> _Task:
        """Call ``fn`` every ``period_s`` of wall time from inside the receive loop."""
        t = _Task(period_s, fn, time.monotonic())
        self._tasks.append(t)
        return t

    def cancel(self, task: _Task) -> None:
        task.active = False
        if task in self._tasks:
            self._tasks.remove(task)

    def pump(self) -> None:
        if not self.latest:  # nobody to send to before the autopilot has spoken
            return
        now = time.monotonic()
        for t in list(self._tasks):
            if t.active and now >= t.next_s:
                t.next_s = max(t.next_s + t.period_s, now)
                t.fn()

    # ------------------------------------------------------------- receiving
    def recv(self, timeout: float):
        """The next message within ``timeout`` [s] of wall time, else None."""
        deadline = time.monotonic() + timeout
        while True:
            self.pump()
            m = self.link.recv(max(0.0, min(deadline - time.monotonic(), 0.01)))
            if m is not None:
                return m
            if time.monotonic() >= deadline:
                return None

    def _observe(self, m) -> None:
        t = m.get_type()
        self.latest[(t, m.get_srcComponent())] = m
        self.counts[t] = self.counts.get(t, 0) + 1
        if t == "STATUSTEXT":
            self.texts.append((m.get_srcComponent(), m.severity, m.text))
        for obs in self.observers:
            obs(m)

    def drain(self, duration: float) -> None:
        """Receive (and so keep heartbeats and tasks going) for ``duration`` seconds."""
        deadline = time.monotonic() + duration
        while time.monotonic() < deadline:
            self.recv(max(0.0, deadline - time.monotonic()))

    def wait_for(
        self,
        mtype: str | Iterable[str],
        predicate: Callable[[object], bool] | None = None,
        timeout: float = 10.0,
        src_component: int | None = None,
    ):
        """The first message of ``mtype`` (a name or names) satisfying ``predicate``; WaitTimeout."""
        types = {mtype} if isinstance(mtype, str) else set(mtype)
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                seen = {
                    t: self.latest.get((t, src_component if src_component is not None else AUTOPILOT_COMP))
                    for t in types
                }
                raise WaitTimeout(
                    f"no {sorted(types)} (component {src_component}) matching within {timeout} s; "
                    f"latest: {seen}; texts: {self.texts[-8:]}"
                )
            m = self.recv(remaining)
            if m is None or m.get_type() not in types:
                continue
            if src_component is not None and m.get_srcComponent() != src_component:
                continue
            if predicate is None or predicate(m):
                return m

    def wait_heartbeat(self, timeout: float = 30.0, component: int = AUTOPILOT_COMP):
        return self.wait_for("HEARTBEAT", None, timeout, component)

    # ------------------------------------------------------------- vehicle state
    def heartbeat(self):
        return self.latest.get(("HEARTBEAT", AUTOPILOT_COMP))

    def position(self, timeout: float = 5.0):
        """A fresh LOCAL_POSITION_NED from the autopilot."""
        return self.wait_for("LOCAL_POSITION_NED", None, timeout, AUTOPILOT_COMP)

    def sim_time_s(self, timeout: float = 5.0) -> float:
        """The autopilot clock (simulated time in lockstep) from a fresh LOCAL_POSITION_NED [s]."""
        return self.position(timeout).time_boot_ms * 1e-3

    def wait_mode(self, custom_mode: int, armed: bool | None = None, timeout: float = 10.0):
        def ok(m):
            if m.custom_mode != custom_mode:
                return False
            return armed is None or bool(m.base_mode & ARMED_FLAG) == armed

        return self.wait_for("HEARTBEAT", ok, timeout, AUTOPILOT_COMP)

    def wait_armed(self, armed: bool, timeout: float = 10.0):
        return self.wait_for("HEARTBEAT", lambda m: bool(m.base_mode & ARMED_FLAG) == armed, timeout, AUTOPILOT_COMP)

    def wait_sim_time(self, t_s: float, timeout: float = 30.0):
        """Until the autopilot clock reaches ``t_s`` [s]; returns that LOCAL_POSITION_NED."""
        return self.wait_for("LOCAL_POSITION_NED", lambda m: m.time_boot_ms * 1e-3 >= t_s, timeout, AUTOPILOT_COMP)

    def collect_positions(self, sim_duration_s: float, timeout: float = 60.0) -> list:
        """LOCAL_POSITION_NED messages over ``sim_duration_s`` of simulated time."""
        first = self.position()
        end = first.time_boot_ms * 1e-3 + sim_duration_s
        out = [first]
        deadline = time.monotonic() + timeout
        while out[-1].time_boot_ms * 1e-3 < end:
            if time.monotonic() > deadline:
                raise WaitTimeout(f"simulated time stuck at {out[-1].time_boot_ms} ms (wanted {end:.3f} s)")
            out.append(self.position(max(0.1, deadline - time.monotonic())))
        return out

    # ------------------------------------------------------------- commands, parameters
    def command_long(
        self,
        command: int,
        p1: float = 0.0,
        p2: float = 0.0,
        p3: float = 0.0,
        p4: float = 0.0,
        p5: float = 0.0,
        p6: float = 0.0,
        p7: float = 0.0,
        target_component: int = AUTOPILOT_COMP,
        timeout: float = 1.5,
        retries: int = 3,
    ):
        """Send COMMAND_LONG (re-sent with confirmation + 1 on silence) and return its COMMAND_ACK."""
        for confirmation in range(retries):
            self.mav.command_long_send(1, target_component, command, confirmation, p1, p2, p3, p4, p5, p6, p7)
            try:
                return self.wait_for("COMMAND_ACK", lambda m: m.command == command, timeout, target_component)
            except WaitTimeout:
                continue
        raise WaitTimeout(
            f"no COMMAND_ACK for command {command} to component {target_component} "
            f"after {retries} tries; texts: {self.texts[-8:]}"
        )

    def arm(self, force: bool = False):
        return self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 21196.0 if force else 0.0)

    def disarm(self, force: bool = False):
        return self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 21196.0 if force else 0.0)

    def takeoff(self, altitude_m: float):
        return self.command_long(mavlink2.MAV_CMD_NAV_TAKEOFF, *([math.nan] * 6), altitude_m)

    def land(self):
        return self.command_long(mavlink2.MAV_CMD_NAV_LAND, *([math.nan] * 7))

    def set_mode(self, main: int, sub: int = 0):
        return self.command_long(
            mavlink2.MAV_CMD_DO_SET_MODE, float(mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub)
        )

    def set_param(
        self,
        name: str,
        value: float,
        target_component: int = AUTOPILOT_COMP,
        param_type: int = mavlink2.MAV_PARAM_TYPE_REAL32,
        timeout: float = 1.5,
        retries: int = 3,
    ):
        """PARAM_SET and the PARAM_VALUE echo of ``name`` (the value in force afterwards).

        For INT32 ``param_type`` ``value`` is the integer, sent PX4 style (its bytes in the float).
        """
        raw = int32_as_float(value) if param_type == mavlink2.MAV_PARAM_TYPE_INT32 else float(value)
        for _ in range(retries):
            self.mav.param_set_send(1, target_component, name.encode(), raw, param_type)
            try:
                return self.wait_for("PARAM_VALUE", lambda m: m.param_id == name, timeout, target_component)
            except WaitTimeout:
                continue
        raise WaitTimeout(f"no PARAM_VALUE echo of {name} from component {target_component}; texts {self.texts[-8:]}")

    def get_param(self, name: str, target_component: int = AUTOPILOT_COMP, timeout: float = 1.5, retries: int = 3):
        for _ in range(retries):
            self.mav.param_request_read_send(1, target_component, name.encode(), -1)
            try:
                return self.wait_for("PARAM_VALUE", lambda m: m.param_id == name, timeout, target_component)
            except WaitTimeout:
                continue
        raise WaitTimeout(f"no PARAM_VALUE of {name} from component {target_component}")

    def setpoint_local(
        self,
        x: float,
        y: float,
        z: float,
        yaw: float = 0.0,
        vx: float = 0.0,
        vy: float = 0.0,
        vz: float = 0.0,
        time_boot_ms: int = 0,
        type_mask: int = MASK_POS_YAW,
        frame: int = mavlink2.MAV_FRAME_LOCAL_NED,
    ) -> None:
        self.mav.set_position_target_local_ned_send(
            time_boot_ms, 1, AUTOPILOT_COMP, frame, type_mask, x, y, z, vx, vy, vz, 0.0, 0.0, 0.0, yaw, 0.0
        )


@dataclass
class Rig:
    """A running simulator + autopilot + GCS (see :func:`start_rig`)."""

    ports: Ports
    gcs: Gcs
    log_dir: Path
    sim: Proc | None = None
    autopilot: Proc | None = None
    procs: list = field(default_factory=list)
    hil_key: bytes | None = None  # the pair's HIL secret (SITL_HIL_KEY of both); None: unauthenticated

    def start_sim(self, *extra: str, name: str = "sim") -> Proc:
        p = Proc(name, sim_argv(self.ports.sim, *extra), self.log_dir, env=hil_env(self.hil_key))
        self.procs.append(p)
        self.sim = p
        return p

    def start_autopilot(self, *extra: str, name: str = "autopilot", wrapper: tuple = ()) -> Proc:
        """``wrapper``: a command to run the autopilot under (e.g. ``prlimit --fsize=N``)."""
        p = Proc(
            name,
            [*wrapper, *autopilot_argv(self.ports, self.log_dir / "tlogs", *extra)],
            self.log_dir,
            env=hil_env(self.hil_key),
        )
        self.procs.append(p)
        self.autopilot = p
        return p

    def assert_alive(self) -> None:
        for p in self.procs:
            assert p.alive, f"{p.name} exited with {p.returncode}\n{p.tail()}"

    def tails(self) -> str:
        return "\n".join(p.tail() for p in self.procs)

    def wait_lockstep(self, timeout: float = 60.0, advance_s: float = 0.5) -> float:
        """Heartbeat from component 1 and simulated time advancing by ``advance_s``; returns the time."""
        try:
            self.gcs.wait_heartbeat(timeout)
            t0 = self.gcs.sim_time_s(timeout)
            return self.gcs.wait_sim_time(t0 + advance_s, timeout).time_boot_ms * 1e-3
        except AssertionError as exc:
            raise AssertionError(f"{exc}\n{self.tails()}") from None

    def stop(self) -> None:
        for p in reversed(self.procs):
            p.stop()
        self.gcs.close()

    def tlogs(self) -> list[Path]:
        return sorted((self.log_dir / "tlogs").glob("*.tlog"))


def start_rig(
    log_dir: Path,
    sim_args: Iterable[str] = ("--speed", "max"),
    autopilot_args: Iterable[str] = (),
    order: str = "sim-first",
    wait: bool = True,
    gcs_on: str = "gcs",
    autopilot_wrapper: tuple = (),
    hil_key: bool = True,
) -> Rig:
    """Start the simulator and the autopilot (``order`` 'sim-first' or 'autopilot-first') with a GCS.

    ``gcs_on``: the pymavlink GCS listens on the autopilot's 'gcs' link (default) or its 'api'
    link (leaving the GCS port to a real client). The caller must call :meth:`Rig.stop` (the
    ``rig`` fixture does it). ``hil_key``: the pair authenticated by a fresh HIL secret (as
    gcs_tools.processes starts pairs), else pinned by address only.
    """
    gcs = Gcs(0)
    ports = Ports.allocate()
    if gcs_on == "gcs":
        ports = dataclasses.replace(ports, gcs=gcs.port)
    elif gcs_on == "api":
        ports = dataclasses.replace(ports, api=gcs.port)
    else:
        gcs.close()
        raise ValueError(f"gcs_on must be 'gcs' or 'api', got {gcs_on!r}")
    rig = Rig(ports, gcs, Path(log_dir), hil_key=generate_key() if hil_key else None)
    try:
        if order == "sim-first":
            rig.start_sim(*sim_args).wait_stderr("sitl-sim: UDP", 60.0)
            rig.start_autopilot(*autopilot_args, wrapper=autopilot_wrapper)
        elif order == "autopilot-first":
            rig.start_autopilot(*autopilot_args, wrapper=autopilot_wrapper)
            gcs.wait_heartbeat(60.0)
            rig.start_sim(*sim_args)
        else:
            raise ValueError(f"order must be 'sim-first' or 'autopilot-first', got {order!r}")
        if wait:
            rig.wait_lockstep()
    except BaseException:
        rig.stop()
        raise
    return rig
