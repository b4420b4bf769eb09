"""What MAVSDK-Python's own examples do (offboard_attitude, do_orbit, geofence, mission_import),
written here as mavsdk_examples.py and run in its own process against a fresh rig each.

Criteria (what each example promises, as PX4 would answer):
* attitude: actuator-control offboard refused (COMMAND_DENIED: PX4 >= 1.14 has none), attitude
  offboard entered, climbed above 4 m at 70 % thrust, rolled to 30 +- 3 deg, yawed at
  30 +- 3 deg/s on a rate target, HOLD after offboard.stop(), landed and disarmed; our pymavlink
  GCS saw OFFBOARD in the heartbeat.
* orbit: do_orbit accepted; over 4 s (8 s simulated) the radius stays within 5 +- 0.5 m (the default law, the
  paper's, flies 0.26 m outside: no acceleration feed-forward), the speed 2 +- 0.3 m/s, the turn
  clockwise, the height 5 +- 0.3 m; changed while orbiting to r = -3 m: 3 +- 0.6 m,
  counter-clockwise; our GCS saw POSCTL.ORBIT in the heartbeat and ORBIT_EXECUTION_STATUS with
  the signed radius (5 then -3) and the centre's latitude.
* geofence: the example's own data is refused by MAVSDK before any MAVLink (INVALID_ARGUMENT:
  mavsdk_server 4.0.5 checks circle radii; the autopilot takes the zero-radius circle, see
  tests/process/test_fence_protocol.py); a square and an exclusion circle are uploaded and
  downloaded back (4 vertices, radius 2 m); the go-to 20 m north breaches the fence: our GCS sees
  the CRITICAL "geofence breached" text, the vehicle holds (HOLD, still) inside, within 1 m of
  the fence's north edge (11.13 m).
* mission_import: a plan written here (tests/unit/test_plan_file.py) imported by MAVSDK (4
  mission items, 5 fence items, 2 rally points), uploaded with mission_raw (mission, geofence,
  rally points), the rally points downloaded back; our GCS reads the counts back per mission
  type; then ``sitl-gcs mission upload`` of the same plan prints ACCEPTED for all three parts.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
from integration.harness import OFFBOARD_MODE, Proc

from clients.test_mavsdk import free_tcp_port, read_steps
from sitl_common import px4

pytest.importorskip("mavsdk_grpc", reason="mavsdk-grpc is not installed (test extra: pip install mavsdk-grpc)")

SCRIPT = Path(__file__).with_name("mavsdk_examples.py")


def run_flight(rig, tmp_path, name: str, timeout_s: float = 240.0, seen=None, extra=()):
    """Run one flight of mavsdk_examples.py; returns ({step: info}, custom modes the GCS saw, stdout).
    ``seen(message)``: called with every message our GCS receives meanwhile.

    A script that failed before MAVSDK reported the vehicle connected and healthy is run once
    more (said on stdout): seen about once in ten runs on a loaded machine, with the autopilot
    having received nothing from mavsdk_server but its AUTOPILOT_VERSION request, i.e. before
    the example did anything. Every failure after "connected" fails the test."""
    for attempt in (1, 2):
        proc, modes = _start_and_watch(rig, tmp_path / f"mavsdk{attempt}", name, timeout_s, seen, extra)
        out = proc.stdout_text()
        if proc.popen.returncode == 0 or "STEP connected" in out or attempt == 2:
            break
        print(f"MAVSDK {name}: not connected (attempt {attempt}), again:\n{proc.tail(2000)}")
    steps = read_steps(out)
    assert proc.popen.returncode == 0 and "DONE" in out, f"{proc.tail(4000)}\n{rig.tails()}"
    return steps, modes, out


def _start_and_watch(rig, log_dir, name, timeout_s, seen, extra):
    gcs = rig.gcs
    proc = Proc(
        f"mavsdk-{name}",
        [
            sys.executable,
            str(SCRIPT),
            name,
            "--api-port",
            str(rig.ports.api),
            "--grpc-port",
            str(free_tcp_port()),
            *extra,
        ],  # fmt: skip
        log_dir,
    )
    rig.procs.append(proc)
    modes = set()
    deadline = time.monotonic() + timeout_s  # only ends a hung script (its own flight bound is 240 s)
    try:
        while proc.alive and time.monotonic() < deadline:
            m = gcs.recv(0.5)
            if m is not None and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                modes.add(m.custom_mode)
            if m is not None and seen is not None:
                seen(m)
        proc.popen.wait(timeout=10.0)
    except subprocess.TimeoutExpired:
        pytest.fail(f"MAVSDK {name} hung\n{proc.tail(4000)}")
    return proc, modes


def test_offboard_attitude_rate_and_refused_actuator_control(rig_factory, tmp_path):
    rig = rig_factory()
    steps, modes, _ = run_flight(rig, tmp_path, "attitude")
    assert list(steps) == [
        "connected", "armed", "actuator_control_refused", "offboard", "climbed", "rolled", "yaw_rate",
        "offboard_stopped", "landed",
    ]  # fmt: skip
    assert steps["actuator_control_refused"]["result"] == "COMMAND_DENIED"
    assert steps["climbed"]["down_m"] < -4.0
    assert abs(steps["rolled"]["roll_deg"] - 30.0) < 3.0
    assert abs(steps["yaw_rate"]["yaw_deg_s"] - 30.0) < 3.0
    assert OFFBOARD_MODE in modes
    hb = rig.gcs.wait_heartbeat()
    assert not hb.base_mode & 128


def test_do_orbit_and_change_while_orbiting(rig_factory, tmp_path):
    rig = rig_factory()
    status = []
    steps, modes, _ = run_flight(
        rig, tmp_path, "orbit", seen=lambda m: m.get_type() == "ORBIT_EXECUTION_STATUS" and status.append(m)
    )
    assert list(steps) == ["connected", "took_off", "orbit_accepted", "orbiting", "changed", "rtl"]
    o, ch = steps["orbiting"], steps["changed"]
    assert 4.5 < o["r_min"] and o["r_max"] < 5.5 and abs(o["speed"] - 2.0) < 0.3 and o["turn"] == 1.0, o
    assert -5.3 < o["down_min"] and o["down_max"] < -4.7, o
    assert 2.4 < ch["r_min"] and ch["r_max"] < 3.6 and ch["turn"] == -1.0, ch
    assert px4.ORBIT_MODE in modes
    radii = [m.radius for m in status]
    assert 5.0 in radii and -3.0 in radii, radii
    assert status[-1].frame == 0 and abs(status[-1].x * 1e-7 - 47.397742 - 8.0 / 111_132.0) < 2e-6


def test_geofence_upload_and_breach(rig_factory, tmp_path):
    rig = rig_factory()
    steps, modes, _ = run_flight(rig, tmp_path, "geofence")
    assert list(steps) == ["connected", "example_data", "uploaded", "held"]
    assert steps["example_data"]["result"] == "INVALID_ARGUMENT"  # MAVSDK's own check (module docstring)
    up, held = steps["uploaded"], steps["held"]
    assert (up["polygons"], up["vertices"], up["circles"], up["radius"]) == (1, 4, 1, 2.0)
    edge_m = math.radians(0.0001) * 6378137.0  # the square's north edge, 11.13 m (the autopilot's sphere)
    assert "HOLD" in held["mode"] and held["speed"] < 0.3 and edge_m - 1.0 < held["north_m"] < edge_m, held
    assert any(sev == 2 and "geofence breached: outside the inclusion areas" in t for _, sev, t in rig.gcs.texts)


def test_mission_import_plan_with_fence_and_rally(rig_factory, tmp_path):
    from unit.test_plan_file import write_plan

    from gcs_tools import cli

    rig = rig_factory()
    plan = write_plan(tmp_path / "example.plan")
    steps, _, _ = run_flight(rig, tmp_path, "mission_import", extra=("--plan", str(plan)))
    assert steps["imported"] == {"mission": 4, "fence": 5, "rally": 2}
    assert len(steps["uploaded"]["rally"]) == 2
    gcs = rig.gcs
    for mission_type, n in ((0, 4), (1, 5), (2, 2)):
        gcs.mav.mission_request_list_send(1, 1, mission_type)
        count = gcs.wait_for("MISSION_COUNT", lambda m, t=mission_type: m.mission_type == t, timeout=5.0)
        assert count.count == n
    import io

    out = io.StringIO()
    code = cli.main(["mission", "upload", str(plan), "--connect", f"udpout:127.0.0.1:{rig.ports.gcs_local}"], out=out)
    lines = out.getvalue().splitlines()
    assert code == 0 and [ln.split(":")[0] for ln in lines] == ["mission upload", "fence upload", "rally upload"]
    assert all(ln.endswith("ACCEPTED") for ln in lines), lines
