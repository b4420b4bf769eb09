"""What MAVSDK-Python's own examples do (offboard_attitude, do_orbit, geofence, mission_import),
written here as mavsdk_examples.py and run in its own process against a fresh rig each.

Criteria (what each example promises, as PX4 would answer):
* attitude: actuator-control offboard refused (COMMAND_DENIED: PX4 >= 1.14 has none), attitude
  offboard entered, climbed above 1.5 m at 70 % thrust, rolled to 30 +- 3 deg, yawed at
  30 +- 3 deg/s on a rate target, HOLD after offboard.stop(), landed and disarmed; our pymavlink
  GCS saw OFFBOARD in the heartbeat.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from integration.harness import OFFBOARD_MODE, Proc

from clients.test_mavsdk import free_tcp_port

pytest.importorskip("mavsdk_grpc", reason="mavsdk-grpc is not installed (test extra: pip install mavsdk-grpc)")

SCRIPT = Path(__file__).with_name("mavsdk_examples.py")


def run_flight(rig, tmp_path, name: str, timeout_s: float = 240.0):
    """Run one flight of mavsdk_examples.py; returns ({step: info}, custom modes the GCS saw, stdout)."""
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
