"""gcs_tools.processes without flying: per-run ports, command lines, idempotent stop."""

import sys
import time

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


def test_stop_after_a_sigterm_does_not_send_a_second_one(tmp_path):
    """A child that has begun its clean exit may be back on the default SIGTERM action (Python
    restores it while finalizing): a second SIGTERM would kill it (-15). Here the child restores
    SIG_DFL in its handler, says so, and exits 0 a little later; stop() after send_signal(SIGTERM)
    must let it (the fleet's stop used to SIGTERM each autopilot three times: exit -15 under load)."""
    import signal

    from gcs_tools.processes import ChildProcess

    script = (
        "import signal, sys, time\n"
        "def h(*_):\n"
        "    signal.signal(signal.SIGTERM, signal.SIG_DFL)\n"
        "    print('exiting', flush=True); time.sleep(1.0); sys.exit(0)\n"
        "signal.signal(signal.SIGTERM, h)\nprint('ready', flush=True)\n"
        "while True: time.sleep(0.05)\n"
    )
    c = ChildProcess("child", [sys.executable, "-c", script], tmp_path / "out.txt")

    def wait_text(text):
        for _ in range(2400):  # up to 120 s of polling: a bound for a hang, judged on what it printed
            if text in (tmp_path / "out.txt").read_text().splitlines()[1:]:  # line 1: the command line
                return
            if c.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError((tmp_path / "out.txt").read_text())

    wait_text("ready")
    c.send_signal(signal.SIGTERM)
    wait_text("exiting")  # in its exit path, SIGTERM back to the default action
    c.send_signal(signal.SIGTERM)  # asked again (a fleet's stop, then its pair's): still not sent
    assert c.stop(timeout_s=120.0) == 0
