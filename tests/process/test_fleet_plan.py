"""``sitl-gcs fleet``'s plan on real ports, nothing started: each pair its own ports (free
ones with --free-ports) and system id instance + 1 on both command lines, the same home on both
processes, the ground-station port shared; a busy instance port named before anything starts."""

from __future__ import annotations

import socket

import pytest

import gcs_tools.fleet as fleet_mod
from gcs_tools.fleet import Fleet
from gcs_tools.processes import Ports, ProcessError


def _arg(cmd, name):
    return cmd[cmd.index(name) + 1]


def test_free_ports_plan_gives_each_pair_its_own_ports_and_system_id(tmp_path):
    f = Fleet(3, tmp_path, free_ports=True, gcs_port=40000, spacing_m=3.0, scenario="paper-1")
    vs = f.plan()
    own = [port for v in vs for port in (v.ports.sim, v.ports.gcs_local, v.ports.api, v.ports.api_local)]
    assert len(set(own)) == len(own) == 12
    for i, v in enumerate(vs):
        sim, ap = v.procs.sim_command(), v.procs.autopilot_command()
        assert v.system_id == i + 1 and _arg(sim, "--sysid") == _arg(ap, "--sysid") == str(i + 1)
        assert _arg(ap, "--gcs-port") == "40000" and _arg(sim, "--port") == str(v.ports.sim)
        assert _arg(sim, "--scenario") == "paper-1"
        assert (
            sim[sim.index("--home") + 1 : sim.index("--home") + 4]
            == ap[ap.index("--home") + 1 : ap.index("--home") + 4]
        )
        assert v.procs.log_dir == (tmp_path / f"vehicle{i}").resolve()


def test_a_busy_instance_port_is_named_before_anything_starts(tmp_path, monkeypatch):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    try:
        monkeypatch.setattr(fleet_mod, "instance_ports", lambda i, g: Ports(port, g, port + 1, port + 2, port + 3))
        f = Fleet(2, tmp_path)
        with pytest.raises(ProcessError, match=rf"instance 0: UDP port {port} .*--free-ports"):
            f.start()
        assert f.vehicles == [] and not list(tmp_path.rglob("*.log"))  # nothing was started
    finally:
        s.close()
