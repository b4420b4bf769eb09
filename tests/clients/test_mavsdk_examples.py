"""What MAVSDK-Python's own examples do (offboard_attitude, do_orbit, geofence, mission_import),
written here as mavsdk_examples.py and run in its own process against a fresh rig each.

Criteria (what each example promises, as PX4 would answer):
* attitude: actuator-control offboard refused (COMMAND_DENIED: PX4 >= 1.14 has none), attitude
  offboard entered, climbed above 1.5 m at 70 % thrust, rolled to 30 +- 3 deg, yawed at
  30 +- 3 deg/s on a rate target, HOLD after offboard.stop(), landed and disarmed; our pymavlink
  GCS saw OFFBOARD in the heartbeat.
* orbit: do_orbit accepted; over 4 s (8 s simulated) the radius stays within 5 +- 0.5 m (the default law, the
  paper's, flies 0.26 m outside: no acceleration feed-forward), the speed 2 +- 0.3 m/s, the turn
  clockwise, the height 5 +- 0.3 m; changed while orbiting to r = -3 m: 3 +- 0.6 m,
  counter-clockwise; our GCS saw POSCTL.ORBIT in the heartbeat and ORBIT_EXECUTION_STATUS with
  the signed radius (5 then -3) and the centre's latitude.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from integration.harness import OFFBOARD_MODE, Proc

from clients.test_mavsdk import free_tcp_port
from sitl_common import px4

pytest.importorskip("mavsdk_grpc", reason="mavsdk-grpc is not installed (test extra: pip install mavsdk-grpc)")

SCRIPT = Path(__file__).with_name("mavsdk_examples.py")


def run_flight(rig, tmp_path, name: str, timeout_s: float = 240.0, seen=None):
    """Run one flight of mavsdk_examples.py; returns ({step: info}, custom modes the GCS saw, stdout).
    ``seen(message)``: called with every message our GCS receives meanwhile."""
    gcs = rig.gcs
    proc = Proc(
        f"mavsdk-{name}",
        [sys.executable, str(SCRIPT), name, "--api-port", str(rig.ports.api), "--grpc-port", str(free_tcp_port())],
        tmp_path / "mavsdk",
    )
    rig.procs.append(proc)
    modes = set()
    try:
        while proc.alive:
            m = gcs.recv(0.5)
            if m is not None and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                modes.add(m.custom_mode)
            if m is not None and seen is not None:
                seen(m)
        proc.popen.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        pytest.fail(f"MAVSDK {name} hung\n{proc.tail(4000)}")
    out = proc.stdout_text()
    steps = {ln.split()[1]: json.loads(ln.split(" ", 2)[2]) for ln in out.splitlines() if ln.startswith("STEP ")}
    assert proc.popen.returncode == 0 and "DONE" in out, f"{proc.tail(4000)}\n{rig.tails()}"
    return steps, modes, out


def test_offboard_attitude_rate_and_refused_actuator_control(rig_factory, tmp_path):
    rig = rig_factory()
    steps, modes, _ = run_flight(rig, tmp_path, "attitude")
    assert list(steps) == [
        "connected", "armed", "actuator_control_refused", "offboard", "climbed", "rolled", "yaw_rate",
        "offboard_stopped", "landed",
    ]  # fmt: skip
    assert steps["actuator_control_refused"]["result"] == "COMMAND_DENIED"
    assert steps["climbed"]["down_m"] < -1.5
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
