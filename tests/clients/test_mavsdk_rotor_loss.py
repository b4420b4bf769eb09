"""MAVSDK injects a motor failure into the flying vehicle and lands it (issue 20): the autopilot
relays MAV_CMD_INJECT_FAILURE, switches to the rotor-loss override on the simulator's ACCEPTED,
says ``motor 2 lost: fault-tolerant flight`` (CRITICAL), reports MAV_STATE_CRITICAL in its
HEARTBEAT, holds (altitude loss < 2 m) and lands on `land` within 1.5 m of where it held.
The rotor-loss physics is switched on in the simulator first (SIM_* over MAVLink, component 25)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from integration.harness import Proc

from clients.test_mavsdk import free_tcp_port, read_steps

pytest.importorskip("mavsdk_grpc", reason="mavsdk-grpc is not installed (test extra: pip install mavsdk-grpc)")

SCRIPT = Path(__file__).with_name("mavsdk_rotor_loss.py")
SIM_COMP = 25
PHYSICS = {"SIM_ROT_DAMP_Z": 0.01707, "SIM_ROTOR_J": 8.0e-5, "SIM_MOTOR_TAU": 0.03}


def test_mavsdk_injects_a_motor_failure_and_lands(rig_factory, tmp_path):
    rig = rig_factory()
    gcs = rig.gcs
    for name, value in PHYSICS.items():
        assert gcs.set_param(name, value, target_component=SIM_COMP).param_value == pytest.approx(value)
    proc = Proc(
        "mavsdk",
        [sys.executable, str(SCRIPT), "--api-port", str(rig.ports.api), "--grpc-port", str(free_tcp_port())],
        tmp_path / "mavsdk",
    )
    rig.procs.append(proc)
    critical = False
    try:
        while proc.alive:
            m = gcs.recv(0.5)
            if m is not None and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                critical |= m.system_status == 5  # MAV_STATE_CRITICAL
        proc.popen.wait(timeout=240)
    except subprocess.TimeoutExpired:
        pytest.fail(f"MAVSDK flight hung\n{proc.tail(4000)}")
    out = proc.stdout_text()
    steps = read_steps(out)
    assert proc.popen.returncode == 0 and "DONE" in out, f"{proc.tail(4000)}\n{rig.tails()}"
    print("MAVSDK rotor loss:", json.dumps(steps))  # the measured numbers, for the record (pytest -s)
    assert steps["said"]["text"].startswith("motor 2 lost: fault-tolerant flight")
    assert any(sev <= 2 and "motor 2 lost" in text for comp, sev, text in gcs.texts if comp == 1)  # CRITICAL
    assert critical, "the autopilot's HEARTBEAT never said MAV_STATE_CRITICAL"
    assert steps["held"]["altitude_loss_m"] < 2.0
    landed = steps["landed"]
    assert math.hypot(landed["north_m"] - steps["held"]["north_m"], landed["east_m"] - steps["held"]["east_m"]) < 1.5
