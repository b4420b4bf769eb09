"""Start ``sitl-sim`` and ``sitl-autopilot`` as child processes for one run, and stop them: the
one process launcher of the project (``sitl-gcs``, the tests and the benchmarks use it).

:class:`ChildProcess` is one child: its output in files, stopped on every path out (SIGTERM,
then SIGKILL of its process group), and given ``PR_SET_PDEATHSIG`` so a SIGKILLed parent leaves
nothing behind.

:class:`SitlProcesses` picks free per-run UDP ports on 127.0.0.1 (so runs and tests never share
a port), writes each child's stdout/stderr to ``<log_dir>/sim.log`` and
``<log_dir>/autopilot.log``, points the autopilot's ``.tlog`` at ``log_dir``, and stops the
children on every path out: :meth:`SitlProcesses.stop` sends SIGTERM (both processes exit
cleanly on it), waits, then SIGKILLs what is left. On Linux each child also gets
``PR_SET_PDEATHSIG`` = SIGTERM, so even a SIGKILLed ground station leaves no child behind.
Use it as a context manager.

The pair is authenticated (:mod:`sitl_common.hil_auth`): each run generates a fresh HIL secret
(:attr:`SitlProcesses.hil_key`) and gives it to both children in their environment
(``SITL_HIL_KEY``), never on a command line; ``hil_key=None`` runs the pair unauthenticated.

Start order: the simulator first, paused before anyone steps it (``sitl-sim --paused``: an
authenticated simulator takes no pause from a ground station's direct datagram), then the
autopilot, so simulated time is still 0 (the scenario's initial state) when the
ground station arms. Children run as ``python -m simulator`` / ``python -m autopilot`` with this
interpreter (the console scripts need not be installed).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
STOP_TIMEOUT_S = 5.0


def _new_hil_key() -> bytes:
    from sitl_common.signing import generate_key

    return generate_key()


def hil_env(key: bytes | None) -> dict:
    """The environment that gives a child the HIL pair secret ``key`` (sitl_common.hil_auth);
    with None, an inherited one is removed (the pair runs unauthenticated)."""
    from sitl_common.hil_auth import ENV_VAR

    return {ENV_VAR: "" if key is None else key.hex()}


class ProcessError(RuntimeError):
    """A child could not be started or died; the message names it and points to its log."""


# "LO-HI": pick free ports in that range instead of the kernel's ephemeral one. A port picked
# here is free only until its process binds it; outside the ephemeral range no client socket
# (bound to port 0) can take it meanwhile, and disjoint ranges keep parallel test workers apart.
PORT_RANGE_ENV = "SITL_FREE_PORTS"


def _port_range() -> range | None:
    text = os.environ.get(PORT_RANGE_ENV, "").strip()
    if not text:
        return None
    try:
        lo, hi = (int(v) for v in text.split("-"))
    except ValueError:
        raise ValueError(f"{PORT_RANGE_ENV}={text!r}: expected LO-HI, e.g. 20000-23999") from None
    if not 1024 <= lo <= hi <= 65535:
        raise ValueError(f"{PORT_RANGE_ENV}={text!r}: need 1024 <= LO <= HI <= 65535")
    return range(lo, hi + 1)


def free_udp_ports(n: int, host: str = "127.0.0.1") -> list[int]:
    """``n`` distinct UDP ports free right now on ``host``: the kernel's ephemeral choice, or
    random free ones in ``$SITL_FREE_PORTS`` (``LO-HI``) when that is set."""
    span = _port_range()
    if span is not None and len(span) < 2 * n:
        raise ValueError(f"{PORT_RANGE_ENV}: {len(span)} ports cannot give {n} free ones")
    socks, ports = [], []
    try:
        for _ in range(100 * n + 100):  # bounded: a range full of bound ports is an error
            if len(ports) == n:
                return ports
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks.append(s)
            try:
                s.bind((host, 0 if span is None else random.choice(span)))
            except OSError:
                continue  # taken: try another
            port = s.getsockname()[1]
            if port not in ports:
                ports.append(port)
    finally:
        for s in socks:
            s.close()
    raise OSError(f"no {n} free UDP ports on {host} in {PORT_RANGE_ENV}={os.environ.get(PORT_RANGE_ENV)}")


@dataclass(frozen=True)
class Ports:
    """UDP ports of one run on 127.0.0.1. ``gcs`` is where the autopilot sends its GCS link (we
    listen there); ``*_local`` are the autopilot's own sockets; ``api`` gets the API link."""

    sim: int
    gcs: int
    gcs_local: int
    api: int
    api_local: int

    @classmethod
    def allocate(cls, gcs: int | None = None) -> Ports:
        """Free ports; ``gcs`` fixes the ground-station port (e.g. one a client already listens on)."""
        p = free_udp_ports(5)
        return cls(p[0], gcs if gcs is not None else p[1], p[2], p[3], p[4])

    @property
    def gcs_url(self) -> str:
        return f"udpin:127.0.0.1:{self.gcs}"

    @property
    def sim_url(self) -> str:
        return f"udpout:127.0.0.1:{self.sim}"


def _child_setup():
    """preexec_fn: a process group of its own (stopped as a whole), and SIGTERM when the parent
    dies (Linux prctl PR_SET_PDEATHSIG)."""
    os.setpgrp()
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM, 0, 0, 0)
    except Exception:
        pass


def _child_env() -> dict:
    env = dict(os.environ)
    path = env.get("PYTHONPATH", "")
    env["PYTHONPATH"] = str(REPO_ROOT) + (os.pathsep + path if path else "")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


class ChildProcess:
    """A child process with stdout and stderr in files (one merged file unless ``stderr_path`` is
    given); a process group of its own; :meth:`stop` = SIGTERM, then SIGKILL of the group.

    Popen-like: ``pid``, ``returncode``, :meth:`poll`, :meth:`wait`, :meth:`send_signal`, :meth:`kill`.
    """

    def __init__(
        self,
        name: str,
        argv: Sequence[str],
        stdout_path: Path,
        stderr_path: Path | None = None,
        *,
        env: dict | None = None,
        cwd: Path | str = REPO_ROOT,
        stdin=subprocess.DEVNULL,
        term_timeout_s: float = STOP_TIMEOUT_S,
    ):
        self.name = name
        self.argv = list(argv)
        self.term_timeout_s = term_timeout_s
        self._terminated = False  # SIGTERM sent (by stop() or send_signal)
        self.stdout_path = Path(stdout_path)
        self.stderr_path = Path(stderr_path) if stderr_path is not None else self.stdout_path
        self.stdout_path.parent.mkdir(parents=True, exist_ok=True)
        self._files = [open(self.stdout_path, "wb")]  # noqa: SIM115 (closed by stop())
        if self.stderr_path != self.stdout_path:
            self._files.append(open(self.stderr_path, "wb"))  # noqa: SIM115
        else:
            self._files[0].write((" ".join(self.argv) + "\n").encode())
            self._files[0].flush()
        stderr = self._files[1] if len(self._files) > 1 else subprocess.STDOUT
        try:
            self.popen = subprocess.Popen(
                self.argv,
                stdin=stdin,
                stdout=self._files[0],
                stderr=stderr,
                env={**_child_env(), **(env or {})},
                cwd=str(cwd),
                preexec_fn=_child_setup,
            )
        except OSError as exc:
            self._close_files()
            raise ProcessError(f"cannot start {name} ({self.argv[0]}): {exc}") from None

    # Popen-like
    @property
    def pid(self) -> int:
        return self.popen.pid

    @property
    def returncode(self) -> int | None:
        return self.popen.returncode

    @property
    def alive(self) -> bool:
        return self.popen.poll() is None

    def poll(self) -> int | None:
        return self.popen.poll()

    def wait(self, timeout: float | None = None) -> int:
        return self.popen.wait(timeout)

    def send_signal(self, sig: int) -> None:
        if sig == signal.SIGTERM:
            if self._terminated:
                return  # one SIGTERM only, whoever asks again (see stop): a fleet's stop asked twice
            self._terminated = True
        with contextlib.suppress(ProcessLookupError):
            self.popen.send_signal(sig)

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.popen.pid, signal.SIGKILL)

    # output
    def stdout_text(self) -> str:
        try:
            return self.stdout_path.read_text(errors="replace")
        except OSError:
            return ""

    def stderr_text(self) -> str:
        try:
            return self.stderr_path.read_text(errors="replace")
        except OSError:
            return ""

    def wait_stderr(self, text: str, timeout_s: float) -> None:
        """Until ``text`` appears on stderr; ProcessError on timeout or exit."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.stderr_text():
                return
            if not self.alive:
                break
            time.sleep(0.05)
        raise ProcessError(
            f"{self.name}: {text!r} not on stderr within {timeout_s} s (alive={self.alive})\n{self.tail()}"
        )

    def tail(self, n: int = 2000) -> str:
        out = f"--- {self.name} {' '.join(self.argv[1:])}\n--- stderr:\n{self.stderr_text()[-n:]}"
        if self.stderr_path != self.stdout_path:
            out += f"\n--- stdout:\n{self.stdout_text()[-n:]}"
        return out

    def log_tail(self, lines: int = 3) -> str:
        text = self.stderr_text().strip().splitlines()
        return " | ".join(text[-lines:]) + f" (log: {self.stderr_path})"

    def stop(self, timeout_s: float | None = None) -> int | None:
        """SIGTERM, wait up to ``timeout_s`` (default ``term_timeout_s``), then SIGKILL the process
        group (children it spawned itself, e.g. mavsdk_server, go with it). Returns the exit code;
        safe to call more than once."""
        timeout_s = self.term_timeout_s if timeout_s is None else timeout_s
        p = self.popen
        if p.poll() is None:
            # One SIGTERM only: a process already exiting cleanly may have its default handler back
            # (Python restores SIG_DFL as it finalizes), and a second one would kill it mid-exit,
            # with exit code -15 instead of its own 0 (a fleet's stop sent three; issue 26).
            if not self._terminated:
                self.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.kill()
                p.wait(timeout=10.0)
        self.kill()
        self._close_files()
        return p.returncode

    def _close_files(self) -> None:
        for f in self._files:
            with contextlib.suppress(OSError):
                f.close()


@dataclass
class SitlProcesses:
    """The two children of one run (see the module docstring).

    Args:
        log_dir: where the children's logs and the autopilot's .tlog go (created).
        scenario: ``--scenario`` of the simulator (name or file), None = landed at the origin.
        controller: ``--controller`` of the autopilot (None: its CTRL_TYPE default).
        rate_hz: exchange rate of the simulator = control rate of the autopilot [Hz].
        speed: ``--speed`` of the simulator ('max' or a factor), None = its default.
        output: 'motors' or 'ideal-wrench' (the autopilot's actuator layout).
        sim_duration_s: ``--duration`` of the simulator [s of simulated time], None = until stopped.
        truth_rate_hz: the simulator's truth (NAMED_VALUE_FLOAT) rate, None = its default.
        share_cpu: both children with ``--cpu auto`` (one shared CPU: a lockstep hand-over then
            wakes no idle CPU, faster on VMs: docs/tuning.md; the ground station keeps the other).
        extra_sim_args / extra_autopilot_args: appended to the command lines.
        system_id: ``--sysid`` of both children (None: theirs, 1 with these explicit ports).
        hil_key: the pair's HIL secret, passed to both in ``SITL_HIL_KEY`` (default: a fresh one
            per run; None: unauthenticated).
        paused: the simulator starts with ``--paused``.
    """

    log_dir: Path
    scenario: str | None = None
    controller: str | None = None
    rate_hz: float = 250.0
    speed: str | None = None
    output: str = "motors"
    sim_duration_s: float | None = None
    truth_rate_hz: float | None = None
    vehicle: str | None = None
    extra_sim_args: Sequence[str] = ()
    share_cpu: bool = True
    extra_autopilot_args: Sequence[str] = ()
    physics_rate_hz: float | None = None
    realtime: bool = False
    autopilot_log: bool = True
    wrap_sim: Sequence[str] = ()
    wrap_autopilot: Sequence[str] = ()
    ports: Ports = field(default_factory=Ports.allocate)
    system_id: int | None = None
    hil_key: bytes | None = field(default_factory=_new_hil_key, repr=False)
    paused: bool = False
    python: str = sys.executable
    sim: ChildProcess | None = None
    autopilot: ChildProcess | None = None

    def __post_init__(self):
        self.log_dir = Path(self.log_dir).resolve()  # the children run in another directory
        self.log_dir.mkdir(parents=True, exist_ok=True)

    # ------------------------------------------------------------------ command lines
    def sim_command(self) -> list[str]:
        cmd = [
            *self.wrap_sim,
            self.python,
            "-m",
            "simulator",
            "--port",
            str(self.ports.sim),
            "--rate",
            f"{self.rate_hz:g}",
        ]
        if self.physics_rate_hz is not None:
            cmd += ["--physics-rate", f"{self.physics_rate_hz:g}"]
        if self.realtime:
            cmd += ["--realtime"]
        if self.scenario:
            cmd += ["--scenario", str(self.scenario)]
        if self.speed is not None:
            cmd += ["--speed", str(self.speed)]
        if self.sim_duration_s is not None:
            cmd += ["--duration", repr(float(self.sim_duration_s))]
        if self.truth_rate_hz is not None:
            cmd += ["--truth-rate", f"{self.truth_rate_hz:g}"]
        if self.vehicle:
            cmd += ["--vehicle", str(self.vehicle)]
        if self.share_cpu:
            cmd += ["--cpu", "auto"]
        if self.system_id is not None:
            cmd += ["--sysid", str(int(self.system_id))]
        if self.paused:
            cmd += ["--paused"]
        return cmd + list(self.extra_sim_args)

    def autopilot_command(self) -> list[str]:
        p = self.ports
        cmd = [
            *self.wrap_autopilot,
            self.python,
            "-m",
            "autopilot",
            "--rate",
            f"{self.rate_hz:g}",
            "--sim-port",
            str(p.sim),
            "--gcs-port",
            str(p.gcs),
            "--gcs-local-port",
            str(p.gcs_local),
            "--api-port",
            str(p.api),
            "--api-local-port",
            str(p.api_local),
            "--log-dir",
            str(self.log_dir),
            "--output",
            self.output,
        ]
        if not self.autopilot_log:
            cmd += ["--no-log"]
        if self.controller:
            cmd += ["--controller", self.controller]
        if self.vehicle:
            cmd += ["--vehicle", str(self.vehicle)]
        if self.share_cpu:
            cmd += ["--cpu", "auto"]
        if self.system_id is not None:
            cmd += ["--sysid", str(int(self.system_id))]
        return cmd + list(self.extra_autopilot_args)

    # ------------------------------------------------------------------ lifecycle
    def spawn(self, name: str, cmd: Sequence[str]) -> ChildProcess:
        """A child named ``name`` with its output in ``<log_dir>/<name>.log``, run in log_dir."""
        return ChildProcess(name, cmd, self.log_dir / f"{name}.log", cwd=self.log_dir, env=self.child_env())

    def child_env(self) -> dict:
        """What the children get in their environment beyond ours: the HIL secret."""
        return hil_env(self.hil_key)

    def start_sim(self) -> ChildProcess:
        self.sim = self.spawn("sim", self.sim_command())
        return self.sim

    def start_autopilot(self) -> ChildProcess:
        self.autopilot = self.spawn("autopilot", self.autopilot_command())
        return self.autopilot

    @property
    def children(self) -> list[subprocess.Popen]:
        return [p for p in (self.sim, self.autopilot) if p is not None]

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self.children]

    def check_alive(self) -> None:
        """ProcessError naming a child that has exited, with the tail of its log."""
        for name, proc in (("sitl-sim", self.sim), ("sitl-autopilot", self.autopilot)):
            if proc is not None and proc.poll() is not None:
                raise ProcessError(f"{name} exited with status {proc.returncode}: {proc.log_tail()}")

    def log_tail(self, name: str, lines: int = 3) -> str:
        proc = self.sim if "sim" in name and "autopilot" not in name else self.autopilot
        return proc.log_tail(lines) if proc is not None else "(not started)"

    def wait_sim_exit(self, timeout_s: float) -> int | None:
        if self.sim is None:
            return None
        try:
            return self.sim.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> dict[str, int | None]:
        """SIGTERM both children (the autopilot first, so the simulator sees no stale peer), wait
        up to ``timeout_s``, SIGKILL what is left; their exit codes. Safe to call more than once
        and from a signal-interrupted path."""
        procs = [("autopilot", self.autopilot), ("sim", self.sim)]
        for _, proc in procs:
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        return {name: proc.stop(max(0.0, deadline - time.monotonic())) for name, proc in procs if proc is not None}

    def __enter__(self) -> SitlProcesses:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ------------------------------------------------------------------ the paused start
    def tlogs(self) -> list[Path]:
        """The autopilot's .tlog files in log_dir, oldest first."""
        return sorted(self.log_dir.glob("*.tlog"), key=lambda p: p.stat().st_mtime)


def start_paused(procs: SitlProcesses, timeout_s: float = 60.0, progress=None, signing_key: bytes | None = None):
    """Start the simulator paused (``--paused``: simulated time frozen before any autopilot
    exists), then the autopilot. Returns an open :class:`gcs_tools.link.GcsLink` to the autopilot
    (heartbeat seen), signing with ``signing_key`` (the autopilot must be started with the same
    key: give ``--signing-key FILE`` in ``procs.extra_autopilot_args``; the HIL link has the
    pair's own secret, :attr:`SitlProcesses.hil_key`). The caller lets time go
    (``link.pause_simulator(False)``, through the autopilot).

    Raises ProcessError / LinkError with the reason (children are left to the caller to stop).
    """
    from gcs_tools.link import GcsLink, LinkError

    deadline = time.monotonic() + timeout_s
    procs.paused = True  # simulated time frozen from the start: nobody steps it before we arm
    procs.start_sim()
    if progress:
        progress("starting sitl-sim (paused)")
    while True:
        procs.check_alive()
        if time.monotonic() > deadline:
            raise ProcessError(f"sitl-sim did not start within {timeout_s:g} s: {procs.log_tail('sim')}")
        try:
            procs.sim.wait_stderr("sitl-sim: UDP", 0.25)
            break
        except ProcessError:
            continue
    if progress:
        progress("starting sitl-autopilot")
    procs.start_autopilot()
    link = GcsLink.open(procs.ports.gcs_url, signing_key=signing_key)
    if procs.system_id is not None:
        link.select_system(int(procs.system_id))
    try:
        while True:
            procs.check_alive()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ProcessError(
                    f"sitl-autopilot sent no heartbeat within {timeout_s:g} s: {procs.log_tail('autopilot')}"
                )
            try:
                link.wait_heartbeat(min(1.0, remaining))
                break
            except LinkError:
                continue
        link.heartbeat(force=True)
    except BaseException:
        link.close()
        raise
    return link


__all__ = ["SitlProcesses", "Ports", "ProcessError", "free_udp_ports", "start_paused"]
