"""Several vehicles at once: N ``sitl-sim`` + ``sitl-autopilot`` pairs on one machine, numbered
like PX4's instances, and one status line per vehicle.

Instance ``i`` (0..N-1) is system ``i + 1`` (PX4: MAV_SYS_ID = instance + 1) on the ports of
``-i i`` (:func:`instance_ports`): simulator 4560 + i, the autopilot's GCS link local 18570 + i,
API link local 14580 + i -> 14540 + i, and the ground-station port 14550 shared by all of them
(every autopilot sends there: one QGroundControl or ``mavproxy.py --master udpin:0.0.0.0:14550``
sees the whole fleet). ``free_ports`` takes ephemeral ports instead (tests; a machine where
the standard ones are busy), the ground-station port still shared.

:class:`Fleet` starts the pairs through the one launcher (:class:`gcs_tools.processes.SitlProcesses`),
each in ``<log_dir>/vehicle<i>/``, and stops them all on every path out: SIGTERM to every child
first, then one shared deadline, then SIGKILL of what is left (and ``PR_SET_PDEATHSIG``: a
SIGKILLed ``sitl-gcs fleet`` leaves no child behind). :class:`FleetMonitor` joins each
autopilot's GCS link as a peer (``udpout:`` to its local port, as every ``sitl-gcs`` tool does),
so the monitor never takes 14550 away from a ground station.
"""

from __future__ import annotations

import contextlib
import math
import select
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

from gcs_tools.processes import STOP_TIMEOUT_S, Ports, ProcessError, SitlProcesses, free_udp_ports
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane

SIM_PORT, GCS_PORT, GCS_LOCAL_PORT, API_PORT, API_LOCAL_PORT = 4560, 14550, 18570, 14540, 14580
MAX_VEHICLES = 64  # each pair is two processes: far more than a machine of this size flies
LINK_LOST_S = 3.0  # no heartbeat for this long [s wall]: the status says the link is lost


def instance_ports(i: int, gcs_port: int = GCS_PORT) -> Ports:
    """The ports of ``-i i`` (PX4's scheme; the ground-station port is shared)."""
    return Ports(SIM_PORT + i, gcs_port, GCS_LOCAL_PORT + i, API_PORT + i, API_LOCAL_PORT + i)


def free_instance_ports(n: int, gcs_port: int) -> list[Ports]:
    """``n`` sets of distinct ephemeral ports (all taken at once, so no two sets share one)."""
    p = free_udp_ports(4 * n)
    return [Ports(p[k], gcs_port, p[k + 1], p[k + 2], p[k + 3]) for k in range(0, 4 * n, 4)]


def busy_ports(ports: Ports) -> list[int]:
    """The ports a pair binds (simulator, the autopilot's two local ones) that are taken now."""
    busy = []
    for port in (ports.sim, ports.gcs_local, ports.api_local):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            busy.append(port)
        finally:
            s.close()
    return busy


def home_of(i: int, spacing_m: float, home=DEFAULT_HOME) -> tuple[float, float, float]:
    """Instance ``i``'s home, ``i * spacing_m`` east of ``home``: the vehicles stand side by side
    on a map instead of on top of each other (each one's local NED starts at its own home)."""
    return LocalTangentPlane.at(home).to_geodetic(0.0, i * spacing_m, 0.0)


@dataclass
class Vehicle:
    """One pair: instance, system id, ports, and its launcher."""

    instance: int
    system_id: int
    ports: Ports
    procs: SitlProcesses


@dataclass
class Fleet:
    """N pairs (module docstring). Use as a context manager: :meth:`stop` on every way out."""

    n: int
    log_dir: Path
    scenario: str | None = None
    speed: str | None = None
    controller: str | None = None
    gcs_port: int = GCS_PORT
    gcs_host: str | None = None
    free_ports: bool = False
    spacing_m: float = 0.0
    signing_key_file: str | None = None
    vehicles: list[Vehicle] = field(default_factory=list)

    def __post_init__(self):
        if not (isinstance(self.n, int) and 1 <= self.n <= MAX_VEHICLES):
            raise ValueError(f"fleet size must be in 1..{MAX_VEHICLES}, got {self.n!r}")
        if not (math.isfinite(self.spacing_m) and 0.0 <= self.spacing_m <= 1000.0):
            raise ValueError(f"spacing must be in 0..1000 m, got {self.spacing_m!r}")
        self.log_dir = Path(self.log_dir)

    def plan(self) -> list[Vehicle]:
        """The pairs' command lines (nothing started); ProcessError naming a busy port."""
        vehicles = []
        free = free_instance_ports(self.n, self.gcs_port) if self.free_ports else None
        for i in range(self.n):
            ports = free[i] if free else instance_ports(i, self.gcs_port)
            busy = [] if self.free_ports else busy_ports(ports)
            if busy:
                raise ProcessError(
                    f"instance {i}: UDP port {busy[0]} on 127.0.0.1 is taken (another vehicle or fleet runs? "
                    "stop it, or give --free-ports)"
                )
            home = ("--home", *(repr(v) for v in home_of(i, self.spacing_m))) if self.spacing_m else ()
            extra_ap = list(home)
            if self.signing_key_file:
                extra_ap += ["--signing-key", str(self.signing_key_file)]
            if self.gcs_host:
                extra_ap += ["--gcs-host", self.gcs_host]
            procs = SitlProcesses(
                self.log_dir / f"vehicle{i}",
                scenario=self.scenario,
                controller=self.controller,
                speed=self.speed,
                share_cpu=False,  # N pairs: let the kernel spread them over the CPUs
                ports=ports,
                system_id=i + 1,
                extra_sim_args=home,
                extra_autopilot_args=extra_ap,
            )
            vehicles.append(Vehicle(i, i + 1, ports, procs))
        return vehicles

    def start(self) -> list[Vehicle]:
        """Start every pair (simulators first: either order works, this one avoids the
        autopilots' first seconds without sensors). On a failure what was started is stopped."""
        self.vehicles = self.plan()
        try:
            for v in self.vehicles:
                v.procs.start_sim()
            for v in self.vehicles:
                v.procs.start_autopilot()
        except BaseException:
            self.stop()
            raise
        return self.vehicles

    def exited(self) -> dict[int, str]:
        """{system id: 'sitl-sim exited 2 (...)'} for the pairs with a child gone."""
        out = {}
        for v in self.vehicles:
            try:
                v.procs.check_alive()
            except ProcessError as exc:
                out[v.system_id] = str(exc)
        return out

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> dict[int, dict]:
        """SIGTERM every child of every pair (autopilots first), wait up to ``timeout_s`` in all,
        SIGKILL what is left; {system id: exit codes}. Safe to call more than once."""
        import signal

        for role in ("autopilot", "sim"):
            for v in self.vehicles:
                child = getattr(v.procs, role)
                if child is not None and child.poll() is None:
                    child.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        return {v.system_id: v.procs.stop(max(0.0, deadline - time.monotonic())) for v in self.vehicles}

    def __enter__(self) -> Fleet:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class FleetMonitor:
    """One :class:`gcs_tools.link.GcsLink` per vehicle, to its autopilot's GCS link (a peer
    there), each talking to that vehicle's system id. :meth:`pump` reads them all;
    :meth:`lines` gives one status line per vehicle."""

    def __init__(self, vehicles: list[Vehicle], signing_key: bytes | None = None, clock=time.monotonic):
        from gcs_tools.link import GcsLink

        self.vehicles = list(vehicles)
        self.clock = clock
        self.started = clock()
        self.links = []
        self.heard_s: dict[int, float] = {}  # system id -> when its autopilot's heartbeat last came [s]
        try:
            for v in self.vehicles:
                link = GcsLink.open(f"udpout:127.0.0.1:{v.ports.gcs_local}", signing_key=signing_key)
                link.select_system(v.system_id)
                link.handlers.append(self._heard(link))
                self.links.append(link)
        except BaseException:
            self.close()
            raise

    def _heard(self, link):
        def handler(m):
            if m.get_type() == "HEARTBEAT" and (m.get_srcSystem(), m.get_srcComponent()) == link.autopilot:
                self.heard_s[link.system_id] = self.clock()

        return handler

    def pump(self, duration_s: float) -> None:
        """Read every link for ``duration_s`` [s wall] (and keep their heartbeats going)."""
        end = self.clock() + duration_s
        while True:
            for link in self.links:
                link.pump(0.0)
            remaining = end - self.clock()
            if remaining <= 0:
                return
            with contextlib.suppress(OSError, ValueError):
                select.select([lk.conn.port for lk in self.links], [], [], min(remaining, 0.05))

    def line(self, v: Vehicle, link, exited: str | None = None) -> str:
        from gcs_tools.link import mavlink2, mode_name

        head = f"sys {v.system_id:3d} (i{v.instance})"
        if exited:
            return f"{head}  STOPPED: {exited}"
        hb = link.get("HEARTBEAT")
        if hb is None:
            return f"{head}  starting ({self.clock() - self.started:.0f} s)"
        armed = bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
        parts = [head, f"{mode_name(hb.custom_mode):8s}", f"{'ARMED' if armed else 'disarmed':8s}"]
        lp = link.get("LOCAL_POSITION_NED")
        parts.append(f"x [{lp.x:+7.2f} {lp.y:+7.2f} {lp.z:+7.2f}] m" if lp is not None else "x -")
        st = link.get("SYS_STATUS")
        remaining = None if st is None else int(st.battery_remaining)
        parts.append(f"bat {remaining:3d} %" if remaining is not None and remaining >= 0 else "bat   -  ")
        silent = self.clock() - self.heard_s.get(v.system_id, self.started)
        parts.append("link ok" if silent < LINK_LOST_S else f"link LOST {silent:.0f} s")
        return "  ".join(parts)

    def lines(self, exited: dict[int, str] | None = None) -> list[str]:
        exited = exited or {}
        return [self.line(v, lk, exited.get(v.system_id)) for v, lk in zip(self.vehicles, self.links, strict=True)]

    def close(self) -> None:
        for link in self.links:
            link.close()
        self.links = []


def describe_ports(v: Vehicle) -> str:
    p = v.ports
    return (
        f"system {v.system_id} (instance {v.instance}): sim 127.0.0.1:{p.sim}, GCS link 127.0.0.1:{p.gcs_local} "
        f"-> {p.gcs}, API link {p.api_local} -> {p.api}; logs {v.procs.log_dir}"
    )


__all__ = ["Fleet", "FleetMonitor", "Vehicle", "instance_ports", "free_instance_ports", "describe_ports", "home_of"]
