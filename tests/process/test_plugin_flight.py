"""The template plugin (docs/examples/my_controller) flown through the processes over MAVLink:
`sitl-gcs scenario --controller package.module:Class` starts sitl-sim and sitl-autopilot, the
autopilot installs the plugin (its MYPD_* parameters are set over PARAM_SET) and flies it."""

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TEMPLATE = REPO / "docs" / "examples" / "my_controller"
SCENARIO = """name: plugin-hover
duration_s: 3.0
initial: {position_ned: [0.0, 0.0, -1.0]}
trajectory: {type: hold, position_ned: [0.0, 0.0, -1.5], yaw_rad: 0.0}
environment: {ground: false}
actuator: motors
"""


def test_the_template_plugin_flies_through_the_processes(tmp_path):
    (tmp_path / "hover.yaml").write_text(SCENARIO)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(TEMPLATE), os.environ.get("PYTHONPATH")]))}
    gcs = Path(sys.executable).with_name("sitl-gcs")
    argv = [str(gcs), "scenario", str(tmp_path / "hover.yaml"), "--controller", "my_controller.pd:PdController",
            "--param", "MYPD_KP=5", "--report", str(tmp_path / "run"), "--no-plots"]  # fmt: skip
    p = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert p.returncode == 0, p.stdout + p.stderr
    report = json.loads(next((tmp_path / "run").rglob("metrics.json")).read_text())
    meta, m = report["metadata"], report["metrics"]
    assert report["controller"] == meta["controller"] == "my-pd" and meta["source"] == "mavlink-processes"
    assert meta["params"]["MYPD_KP"] == 5.0  # set over PARAM_SET (refused values raise in the link)
    assert not m["diverged"] and m["track_err_final_m"] < 0.05 and meta["failsafes"] == []


def test_sitl_autopilot_refuses_a_colliding_plugin_at_start_naming_both(tmp_path):
    (tmp_path / "clash.py").write_text(
        "from my_controller.pd import PdController\n\n\n"
        "class Clash(PdController):\n    name = 'lee'\n    ctrl_type = 150\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(TEMPLATE)])}
    ap = Path(sys.executable).with_name("sitl-autopilot")
    p = subprocess.run([str(ap), "--controller", "clash:Clash", "--no-log"], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert p.returncode == 2, p.stderr
    assert "controller plugin lee (clash:Clash) and lee (built-in) share the name 'lee'" in p.stderr
