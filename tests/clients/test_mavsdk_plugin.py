"""The template plugin (docs/examples/my_controller) flown by MAVSDK-Python: sitl-autopilot
started with ``--controller my_controller.pd:PdController`` (the package on PYTHONPATH), then the
same MAVSDK flight as test_mavsdk.py (take-off, offboard, go-to, a mission, return, landing),
every milestone reached, with CTRL_TYPE 100 and the plugin's MYPD_* parameters on the link."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from integration.harness import Proc, float_as_int32

from clients.test_mavsdk import SCRIPT, STEPS, free_tcp_port

pytestmark = pytest.mark.slow  # ~40 s: the whole MAVSDK flight

pytest.importorskip("mavsdk_grpc", reason="mavsdk-grpc is not installed (test extra: pip install mavsdk-grpc)")

TEMPLATE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "my_controller"


def test_mavsdk_flies_the_template_plugin(rig_factory, tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(TEMPLATE))  # the started autopilot imports the plugin from here
    rig = rig_factory(autopilot_args=("--controller", "my_controller.pd:PdController"))
    gcs = rig.gcs
    assert float_as_int32(gcs.get_param("CTRL_TYPE").param_value) == 100  # INT32 params travel bytewise
    assert gcs.get_param("MYPD_KP").param_value == pytest.approx(4.0)
    assert gcs.set_param("MYPD_KP", 60.0).param_value == pytest.approx(4.0)  # above its max 50: refused
    assert gcs.set_param("MYPD_KP", 5.0).param_value == pytest.approx(5.0)
    proc = Proc(
        "mavsdk",
        [sys.executable, str(SCRIPT), "--api-port", str(rig.ports.api), "--grpc-port", str(free_tcp_port())],
        tmp_path / "mavsdk",
    )
    rig.procs.append(proc)
    try:
        while proc.alive:
            gcs.recv(0.5)
        proc.popen.wait(timeout=300)
    except subprocess.TimeoutExpired:
        pytest.fail(f"MAVSDK flight hung\n{proc.tail(4000)}")
    out = proc.stdout_text()
    steps = [line.split()[1] for line in out.splitlines() if line.startswith("STEP ")]
    assert proc.popen.returncode == 0 and "DONE" in out, f"{proc.tail(4000)}\n{rig.tails()}"
    assert steps == STEPS
    assert "controller my-pd" not in rig.tails()  # no failsafe of the plugin's containment
