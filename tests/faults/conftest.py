"""Fixtures of the fault campaign: a vehicle hovering at 3 m through the real processes, with
the instruments of :mod:`faults.campaign` attached, and the session's figures table."""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

import socket  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402

import pytest  # noqa: E402
from integration.harness import Rig, start_rig  # noqa: E402
from integration.test_flight import take_off  # noqa: E402

from .campaign import HOVER_ALT_M, Figures, Monitor, Stranger, rss_mb, udp_ports  # noqa: E402

_SO_TIMESTAMPNS = 35
SIGNING_KEY = bytes(range(1, 33))  # the genuine ground station's secret in the signed cases


@pytest.fixture(scope="session")
def figures():
    f = Figures(os.environ.get("FAULTS_FIGURES"))
    yield f
    f.write()


@dataclass
class Hover:
    """A rig whose vehicle hovers in HOLD at HOVER_ALT_M, watched by :attr:`monitor`."""

    rig: Rig
    monitor: Monitor
    rss0_mb: dict
    tlog0_bytes: int
    strangers: list = field(default_factory=list)

    @property
    def gcs(self):
        return self.rig.gcs

    def stranger(self) -> Stranger:
        s = Stranger()
        self.strangers.append(s)
        return s

    def tick(self) -> None:
        """Keep the genuine ground station alive (its heartbeat, its reads) during an attack:
        read all that has arrived, or the monitor's receive buffer overflows in a long attack
        and its losses would look like heartbeat gaps."""
        for _ in range(100_000):  # bounded: telemetry arrives slower than this drains it
            if self.gcs.recv(0.0) is None:
                return

    def autopilot_hil_port(self) -> int:
        """The autopilot's simulator-side UDP port (ephemeral: read from /proc)."""
        ports = udp_ports(self.rig.autopilot.pid) - {self.rig.ports.gcs_local, self.rig.ports.api_local}
        assert len(ports) == 1, ports
        return ports.pop()

    def port(self, name: str) -> int:
        """A port under attack by name: 'sim', 'autopilot_hil', 'gcs', 'api'."""
        p = self.rig.ports
        return {"sim": p.sim, "gcs": p.gcs_local, "api": p.api_local}.get(name) or self.autopilot_hil_port()

    def tlog_bytes(self) -> int:
        return sum(p.stat().st_size for p in self.rig.tlogs())

    def baseline_rate(self, wall_s: float = 1.0) -> float:
        t0 = time.time()
        self.gcs.drain(wall_s)
        return self.monitor.sim_rate(t0, time.time())

    def figures(self, t0: float, t1: float, after_s: float = 1.0, sim_rate_before: float | None = None) -> dict:
        """The standard figures of an attack between wall times t0 and t1 [s since the epoch],
        after ``after_s`` more seconds of watching."""
        self.gcs.drain(after_s)
        t2 = time.time()
        out = {
            "hb_gap_max_s": self.monitor.hb_gap_max_s(t0, t2),
            "hold_err_max_m": self.monitor.hold_err_max_m(t0),
            "sim_rate": self.monitor.sim_rate(t0, t1),
            "to_stranger": sum(s.drain() * 0 + s.received for s in self.strangers),
            "tlog_growth_kb": (self.tlog_bytes() - self.tlog0_bytes) / 1024.0,
        }
        if sim_rate_before is not None:
            out["sim_rate_before"] = sim_rate_before
        for name, proc in (("sim", self.rig.sim), ("autopilot", self.rig.autopilot)):
            if proc is not None and proc.alive and name in self.rss0_mb:
                out[f"rss_growth_mb_{name}"] = rss_mb(proc.pid) - self.rss0_mb[name]
        return out


def _kernel_timestamps(link) -> None:
    link.conn.port.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
    link.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    link.kernel_timestamps = True


@pytest.fixture
def hover_factory(tmp_path, request):
    made: list[Hover] = []

    def make(
        sim_args=("--speed", "max"), autopilot_args=(), name=None, autopilot_wrapper=(), signed=False, hil_key=True
    ) -> Hover:
        """``signed``: the autopilot gets ``--signing-key`` (:data:`SIGNING_KEY`) and the
        genuine ground station signs with it. ``hil_key``: the pair authenticated by a HIL
        secret (as gcs_tools.processes starts pairs; False: pinned by address only)."""
        d = tmp_path / (name or f"rig{len(made)}")
        if signed:
            d.mkdir(parents=True, exist_ok=True)
            key_file = d / "signing.key"
            key_file.write_text(SIGNING_KEY.hex() + "\n")
            key_file.chmod(0o600)
            autopilot_args = (*autopilot_args, "--signing-key", str(key_file))
        rig = start_rig(d, sim_args, autopilot_args, autopilot_wrapper=autopilot_wrapper, hil_key=hil_key)
        try:
            if signed:
                rig.gcs.link.conn.setup_signing(SIGNING_KEY, sign_outgoing=True, link_id=0)
            _kernel_timestamps(rig.gcs.link)
            settled = take_off(rig.gcs, HOVER_ALT_M, settle_s=4.0)
            monitor = Monitor(rig.gcs.link, (settled.x, settled.y, settled.z))
            rig.gcs.observers.append(monitor)
            rss0 = {"sim": rss_mb(rig.sim.pid), "autopilot": rss_mb(rig.autopilot.pid)}
            h = Hover(rig, monitor, rss0, 0)
            h.tlog0_bytes = h.tlog_bytes()
        except BaseException:
            rig.stop()
            raise
        made.append(h)
        return h

    yield make
    for h in made:
        for s in h.strangers:
            s.close()
        h.rig.stop()
        if getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed:
            print(h.rig.tails())


@pytest.fixture
def hover(hover_factory) -> Hover:
    return hover_factory()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """The test's outcome goes with the figures it recorded."""
    rep = (yield).get_result()
    figs = item.funcargs.get("figures")
    if rep.when == "call" and figs is not None:
        figs.outcome(rep.outcome)


@pytest.fixture(scope="session")
def corpus(tmp_path_factory) -> dict:
    """Recorded real traffic by direction (:mod:`faults.corpus`), recorded once per session."""
    from gcs_tools.processes import free_udp_ports

    from .corpus import ground_corpus, hil_corpus

    d = tmp_path_factory.mktemp("corpus")
    out = ground_corpus(d / "ground")
    out.update(hil_corpus(d / "hil", free_udp_ports(1)[0]))
    return out
