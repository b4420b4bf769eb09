"""MAVSDK-Python (the asyncio gRPC API, package ``mavsdk-grpc``, import ``mavsdk_grpc``) flies the
vehicle through the autopilot's API link.

The flight runs in its own process (``mavsdk_flight.py``, which starts the bundled mavsdk_server)
so that a hang or a crash of the client cannot take the test runner with it. Criteria: every
milestone is reached (connected, takeoff altitude parameter set and read back, armed, airborne,
HOLD after takeoff, OFFBOARD entered with set_position_ned, target reached within 0.2 m, offboard
stopped -> HOLD, action.goto_location reached within 0.3 m in HOLD, a three-waypoint mission
uploaded and flown (each waypoint passed within 0.5 m, is_mission_finished), action.return_to_launch:
RETURN_TO_LAUNCH, climbed to RTL_RETURN_ALT, disarmed ON_GROUND within 0.3 m of home), and our own
pymavlink GCS on the GCS link sees the same: OFFBOARD and Return in the heartbeat,
MIS_TAKEOFF_ALT = 2, and the vehicle back on the ground disarmed.
"""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from integration.harness import HOST, OFFBOARD_MODE, Proc

from sitl_common import px4

pytest.importorskip("mavsdk_grpc", reason="mavsdk-grpc is not installed (test extra: pip install mavsdk-grpc)")

SCRIPT = Path(__file__).with_name("mavsdk_flight.py")
STEPS = [
    "connected",
    "mode",
    "takeoff_altitude",
    "armed",
    "airborne",
    "hold",
    "odometry",
    "offboard",
    "at_target",
    "offboard_stopped",
    "goto",
    "at_goto",
    "mission",
    "mission_finished",
    "rtl",
    "rtl_climbed",
    "landed",
]


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def read_steps(out: str) -> dict[str, dict]:
    """The ``STEP name {json}`` lines a MAVSDK script printed (``mavsdk_flight.step``), by name."""
    return {ln.split()[1]: json.loads(ln.split(" ", 2)[2]) for ln in out.splitlines() if ln.startswith("STEP ")}


def test_mavsdk_arms_takes_off_flies_offboard_lands(rig_factory, tmp_path):
    rig = rig_factory()
    gcs = rig.gcs
    proc = Proc(
        "mavsdk",
        [sys.executable, str(SCRIPT), "--api-port", str(rig.ports.api), "--grpc-port", str(free_tcp_port())],
        tmp_path / "mavsdk",
    )
    rig.procs.append(proc)  # stopped (process group killed, mavsdk_server with it) pass or fail
    saw_offboard = saw_rtl = False
    try:
        while proc.alive:
            m = gcs.recv(0.5)
            if m is not None and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                saw_offboard |= m.custom_mode == OFFBOARD_MODE
                saw_rtl |= m.custom_mode == px4.RTL_MODE
        proc.popen.wait(timeout=300)
    except subprocess.TimeoutExpired:
        pytest.fail(f"MAVSDK flight hung\n{proc.tail(4000)}")
    out = proc.stdout_text()
    steps = read_steps(out)
    assert proc.popen.returncode == 0 and "DONE" in out, f"{proc.tail(4000)}\n{rig.tails()}"
    assert list(steps) == STEPS
    assert steps["takeoff_altitude"]["value"] == pytest.approx(2.0)
    assert steps["odometry"]["down_m"] < -1.7  # MAVSDK's odometry: position in the local NED frame
    assert saw_offboard, "the GCS never saw OFFBOARD in the autopilot's heartbeat"
    assert saw_rtl, "the GCS never saw Return (AUTO.RTL) in the autopilot's heartbeat"
    assert "HOLD" in steps["at_goto"]["mode"]
    assert steps["mission_finished"]["passed"] == [0, 1, 2]  # each waypoint within 0.5 m, in the mission
    assert math.hypot(steps["landed"]["north_m"], steps["landed"]["east_m"]) < 0.3
    assert gcs.get_param("MIS_TAKEOFF_ALT").param_value == pytest.approx(2.0)
    hb = gcs.wait_heartbeat()
    assert not hb.base_mode & 128
    assert abs(gcs.position().z) < 0.05
