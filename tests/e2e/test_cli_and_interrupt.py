"""The commands as processes: bad input and unreachable autopilots give a message and a
non-zero exit within a bounded time; Ctrl-C during ``scenario`` leaves no child process behind."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from integration.harness import EXIT_BOUND_S, sigint_as_at_a_terminal

from gcs_tools.processes import free_udp_ports

pytestmark = pytest.mark.timeout(300)  # upper bounds for a hang, as EXIT_BOUND_S
GCS = [sys.executable, "-m", "gcs_tools"]  # = sitl-gcs
ROOT = Path(__file__).resolve().parents[2]


def _run(*args, timeout=EXIT_BOUND_S):
    t0 = time.monotonic()
    p = subprocess.run(GCS + list(args), capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    return p.returncode, p.stdout, p.stderr, time.monotonic() - t0


@pytest.mark.parametrize(
    "command",
    [
        ("telemetry",),
        ("record", "x.tlog", "--duration", "1"),
        ("inject", "mass", "5"),
        ("circle", "--radius", "2", "--omega", "1"),
        ("scenario", "paper-1", "--attach"),
    ],
)
def test_unreachable_autopilot(command, tmp_path):
    port = free_udp_ports(1)[0]
    args = list(command) + ["--connect", f"udpin:127.0.0.1:{port}", "--timeout", "1"]
    if command[0] == "record":
        args[1] = str(tmp_path / "x.tlog")
    code, out, err, _ = _run(*args)  # judged on what it said, not on how long it took
    assert code != 0
    assert "no HEARTBEAT" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "args, message",
    [
        (("circle", "--radius", "0", "--omega", "1"), "must be a positive number"),
        (("circle", "--omega", "1"), "--radius"),
        (("inject", "tether", "loose"), "invalid choice"),
        (("inject", "drag", "-1", "0"), "must be >= 0"),
        (("scenario", "no-such-scenario"), "no-such-scenario"),
        (("scenario",), "give NAME|FILE or --all"),
        (("scenario", "--all"), "--all needs --report"),
        (
            ("scenario", "paper-1", "--controller", "paper,lee"),
            "several controllers (--all or --controller a,b,...) need",
        ),
        (("scenario", "paper-1", "--controller", "paper,lee", "--report", "x", "--attach"), "cannot --attach"),
        (("scenario", "paper-1", "--speed", "fast"), "is not a number"),
        (("plot", "missing.tlog", "--out", "x"), "no such file"),
    ],
)
def test_bad_arguments(args, message):
    code, out, err, _ = _run(*args)
    assert code == 2
    assert message in err and "Traceback" not in err


def _children(pid):
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(entry))
    return kids


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_ctrl_c_mid_run_leaves_no_child(tmp_path):
    p = subprocess.Popen(
        # --speed 1: the 15 s flight lasts 15 s of wall time, so the interrupt lands mid-run
        GCS + ["scenario", "paper-2a", "--report", str(tmp_path / "r"), "--no-plots", "--speed", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        preexec_fn=sigint_as_at_a_terminal,
    )
    kids, deadline = set(), time.monotonic() + 90
    try:
        for line in p.stderr:  # wait until it flies
            kids.update(_children(p.pid))
            if "entering OFFBOARD" in line or time.monotonic() > deadline:
                break
        time.sleep(1.0)
        kids.update(_children(p.pid))
        assert len(kids) == 2, "sim and autopilot should both be running"
        p.send_signal(signal.SIGINT)
        code = p.wait(EXIT_BOUND_S)
    finally:
        if p.poll() is None:
            p.kill()
    assert code == 130
    gone = time.monotonic() + EXIT_BOUND_S
    while any(_alive(k) for k in kids) and time.monotonic() < gone:
        time.sleep(0.1)
    assert not any(_alive(k) for k in kids)


def test_killed_ground_station_leaves_no_child(tmp_path):
    """Even SIGKILL (no clean-up possible) takes the children down: PR_SET_PDEATHSIG."""
    script = (
        "import sys, time\nfrom gcs_tools.processes import SitlProcesses\n"
        f"p = SitlProcesses({str(tmp_path)!r}); p.start_sim(); p.start_autopilot()\n"
        "print(p.pids, flush=True); time.sleep(60)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        pids = eval(p.stdout.readline())
        assert len(pids) == 2 and all(_alive(k) for k in pids)
    finally:
        p.kill()
        p.wait(EXIT_BOUND_S)
    gone = time.monotonic() + EXIT_BOUND_S
    while any(_alive(k) for k in pids) and time.monotonic() < gone:
        time.sleep(0.1)
    assert not any(_alive(k) for k in pids)


@pytest.mark.slow
def test_one_scenario_file_with_two_controllers_through_the_processes(tmp_path):
    """Issue 26: ``scenario FILE --controller lee,pid`` through the real processes: one comparison
    table and the overlaid figure over both runs."""
    code, out, err, _ = _run("scenario", "config/scenarios/figure8.yaml", "--controller", "lee,pid", "--duration",
                             "1", "--report", str(tmp_path / "r"))  # fmt: skip
    assert code == 0, err
    md = (tmp_path / "r" / "summary.md").read_text()
    assert "through the sitl-sim and sitl-autopilot processes" in md
    assert "| figure8 | lee | no |" in md and "| figure8 | pid | no |" in md
    assert (tmp_path / "r" / "overlay_figure8.png").is_file()
    assert (tmp_path / "r" / "figure8" / "pid" / "run.tlog").is_file()
