"""Two vehicles at once from one ground-station socket: ``sitl-gcs fleet 2`` (systems 1 and 2,
each pair on its own ports, both autopilots sending to one shared ground-station port, as
QGroundControl's 14550).

Criteria: both vehicles are found by their heartbeats on the shared port, from two addresses
(their GCS links), and a choice without a system id is refused naming both; system 1 armed and
taking off by its id climbs to 2 m while system 2 stays disarmed on the ground; system 2 taken
off to 4 m by ``sitl-gcs takeoff`` on its own GCS link (found there by heartbeat, no --sysid)
climbs while system 1 holds its 2 m; ``--sysid 1`` on system 2's link is refused naming the
system heard; the fleet's status lines show both armed; SIGTERM stops the fleet with status 0
and leaves none of its four processes behind.
"""

from __future__ import annotations

import io
import math
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from gcs_tools.cli import main
from gcs_tools.link import GcsLink, LinkError, choose_vehicle

from .harness import ARMED_FLAG, EXIT_BOUND_S, Proc

START_S = 90.0  # four processes starting at once on a loaded 2-core machine took 12 s


def _wait(gcs: GcsLink, cond, timeout_s: float, what: str, fleet: Proc):
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert fleet.alive, f"the fleet exited: {fleet.tail()}"
        assert time.monotonic() < deadline, f"{what} not within {timeout_s} s\n{fleet.tail()}"
        gcs.pump(0.05)


def test_two_vehicles_fly_from_one_ground_station(tmp_path):
    gcs = GcsLink.open("udpin:127.0.0.1:0")  # the shared ground-station port
    port = gcs.conn.port.getsockname()[1]
    track = {s: {"armed": False, "max_alt": 0.0, "z": math.nan, "t": 0.0} for s in (1, 2)}

    def note(m):
        s = m.get_srcSystem()
        if s not in track or m.get_srcComponent() != 1:
            return
        if m.get_type() == "HEARTBEAT":
            track[s]["armed"] |= bool(m.base_mode & ARMED_FLAG)
        elif m.get_type() == "LOCAL_POSITION_NED":
            track[s]["z"], track[s]["t"] = m.z, m.time_boot_ms * 1e-3
            track[s]["max_alt"] = max(track[s]["max_alt"], -m.z)

    gcs.handlers.append(note)
    argv = [sys.executable, "-m", "gcs_tools", "fleet", "2", "--free-ports", "--gcs-port", str(port)]
    fleet = Proc("fleet", [*argv, "--speed", "2", "--log-dir", str(tmp_path / "fleet")], tmp_path)
    try:
        fleet.wait_stderr("Ctrl-C stops them all", 30.0)
        info = fleet.stderr_text()
        gcs_local = {
            int(s): int(p) for s, p in re.findall(r"system (\d) \(instance \d\): .*?GCS link 127\.0\.0\.1:(\d+)", info)
        }
        pids = [int(p) for p in re.findall(r"pids sim (\d+) autopilot (\d+)", info) for p in p]
        assert sorted(gcs_local) == [1, 2] and len(pids) == 4, info

        _wait(gcs, lambda: {1, 2} <= set(gcs.vehicles), START_S, "heartbeats of systems 1 and 2", fleet)
        assert gcs.vehicles[1] == f"127.0.0.1:{gcs_local[1]}" and gcs.vehicles[2] == f"127.0.0.1:{gcs_local[2]}"
        with pytest.raises(LinkError, match=r"2 vehicles on .*system 1 at .*system 2 at .*--sysid"):
            choose_vehicle(gcs, None, 0.0)
        # both in lockstep with their simulators (simulated time runs)
        _wait(gcs, lambda: min(track[1]["t"], track[2]["t"]) > 0.5, START_S, "simulated time on both", fleet)

        # system 1 by its id; system 2 must not move
        gcs.select_system(1)
        gcs.arm()
        gcs.takeoff(2.0)
        # settled: within 5 cm of 2 m for 1 s of simulated time, not a sample of the climb's
        # overshoot (which a loaded machine's late reads would otherwise take as its height)
        band_since = [math.inf]

        def system1_settled():
            inside = abs(track[1]["z"] + 2.0) < 0.05
            band_since[0] = min(band_since[0], track[1]["t"]) if inside else math.inf
            return track[1]["t"] - band_since[0] >= 1.0

        _wait(gcs, system1_settled, 30.0, "system 1 settled at 2 m", fleet)
        gcs.pump(1.0)  # system 2 had every chance to react
        assert not track[2]["armed"] and track[2]["max_alt"] < 0.05, track

        # system 2 through sitl-gcs on its own GCS link, found by heartbeat
        z1 = -2.0  # the height it holds
        out, err = io.StringIO(), io.StringIO()
        url = f"udpout:127.0.0.1:{gcs_local[2]}"
        assert main(["takeoff", "4", "--connect", url, "--timeout", "10"], out=out, err=err) == 0, err.getvalue()
        assert out.getvalue().startswith("takeoff 4 m: ACCEPTED")
        out, err = io.StringIO(), io.StringIO()
        assert main(["arm", "--connect", url, "--sysid", "1", "--timeout", "3"], out=out, err=err) == 1
        assert f"heard system 2 at 127.0.0.1:{gcs_local[2]}" in err.getvalue(), err.getvalue()
        low1 = [math.inf, -math.inf]

        def system1_holds():
            low1[0], low1[1] = min(low1[0], track[1]["z"]), max(low1[1], track[1]["z"])
            return track[2]["z"] < -3.9

        _wait(gcs, system1_holds, 30.0, "system 2 at 4 m", fleet)
        assert track[2]["armed"]
        assert abs(low1[0] - z1) < 0.2 and abs(low1[1] - z1) < 0.2, (z1, low1)

        line2 = r"sys +2 \(i1\) +HOLD +ARMED +x \[ *[+-]\d+\.\d\d +[+-]\d+\.\d\d +-(3\.9|4\.0)\d\] m .* link ok"
        _wait(
            gcs,
            lambda: re.search(r"sys +1 .*ARMED.*\n" + line2, fleet.stdout_text()) is not None,
            15.0,
            "the fleet's status lines: both armed, system 2 holding at 4 m",
            fleet,
        )
    finally:
        gcs.close()
        fleet.send_signal(signal.SIGTERM)
        try:
            code = fleet.wait(EXIT_BOUND_S)
        except subprocess.TimeoutExpired:
            code = f"still running {EXIT_BOUND_S:g} s after SIGTERM"
        fleet.stop()
    assert code == 0, fleet.tail()
    assert "fleet: stopped system 1: autopilot 0 sim 0, system 2: autopilot 0 sim 0" in fleet.stderr_text()
    left = []
    for pid in pids:
        try:
            os.kill(pid, 0)
            left.append(pid)
        except ProcessLookupError:
            pass
    assert not left, f"processes left behind: {left}"
