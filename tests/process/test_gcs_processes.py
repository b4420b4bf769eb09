"""gcs_tools.processes without flying: per-run ports, command lines, idempotent stop."""

import sys

from gcs_tools.processes import Ports, SitlProcesses, free_udp_ports


def test_ports_are_distinct_and_free():
    ports = free_udp_ports(5)
    assert len(set(ports)) == 5 and all(1024 <= p < 65536 for p in ports)
    a, b = Ports.allocate(), Ports.allocate()
    assert a.gcs_url == f"udpin:127.0.0.1:{a.gcs}" and a.sim_url == f"udpout:127.0.0.1:{a.sim}"
    assert len({a.sim, a.gcs, a.gcs_local, a.api, a.api_local}) == 5 and isinstance(b, Ports)


def test_command_lines_use_the_run_ports_and_log_dir(tmp_path):
    p = SitlProcesses(
        tmp_path,
        scenario="paper-2c",
        controller="lee",
        rate_hz=250,
        speed="max",
        output="ideal-wrench",
        sim_duration_s=15.01,
        truth_rate_hz=250,
    )
    sim, ap = p.sim_command(), p.autopilot_command()
    assert sim[:3] == [sys.executable, "-m", "simulator"]
    assert sim[sim.index("--port") + 1] == str(p.ports.sim) and "paper-2c" in sim and "15.01" in sim
    assert ap[ap.index("--sim-port") + 1] == str(p.ports.sim)
    assert ap[ap.index("--gcs-port") + 1] == str(p.ports.gcs)
    assert ap[ap.index("--api-port") + 1] == str(p.ports.api)
    assert ap[ap.index("--log-dir") + 1] == str(tmp_path) and "ideal-wrench" in ap and "lee" in ap


def test_stop_without_children_is_safe(tmp_path):
    p = SitlProcesses(tmp_path)
    assert p.stop() == {} and p.stop() == {} and p.pids == []
