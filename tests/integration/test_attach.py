"""``sitl-gcs scenario NAME --attach`` against processes started by hand: ``sitl-sim --scenario
paper-1-free --paused`` keeps the scenario's initial state until the attached run lets time go, so
the run flies the paper's case 1 (untethered) from its start, as the runner that starts the
processes itself does.

Criteria (physics, not numbers copied from a run): simulated time stands still while paused;
the attached run starts where eq. (29) starts (x = (2, 0, 0), |x| = r); it ends on the circle's
radius plus the standing radial offset of the paper's law, e(r + e) = V^2 / (k_v k_p) with V = r w
(0.35 m for r = 2 m, w = 0.785 rad/s, k_v = 1.5, k_p = 2), within 5 cm."""

from __future__ import annotations

import io
import json
import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.cli import main
from gcs_tools.report import RUN_LOG_NAME
from gcs_tools.run_log import RunLog
from simulator.scenario import load_scenario

from .harness import AUTOPILOT_COMP, SIM_COMP


def test_attach_to_a_paused_scenario_flies_it_from_its_start(rig_factory, tmp_path):
    rig = rig_factory(sim_args=("--scenario", "paper-1-free", "--paused", "--speed", "max"), wait=False, gcs_on="api")
    gcs = rig.gcs
    gcs.wait_heartbeat(60.0)
    gcs.drain(1.0)
    lpos = gcs.latest.get(("LOCAL_POSITION_NED", AUTOPILOT_COMP))
    assert lpos is None or lpos.time_boot_ms == 0, "simulated time ran while --paused"

    out, err = io.StringIO(), io.StringIO()
    code = main(
        [
            "scenario",
            "paper-1-free",
            "--attach",
            "--connect",
            f"udpin:127.0.0.1:{rig.ports.gcs}",
            "--report",
            str(tmp_path / "report"),
            "--no-plots",
        ],
        out=out,
        err=err,
    )
    assert code == 0, f"{out.getvalue()}\n{err.getvalue()}\n{rig.tails()}"
    assert "attached" in err.getvalue()
    report = tmp_path / "report"
    m = json.loads((report / "metrics.json").read_text())["metrics"]
    log = RunLog.load_npz(report / RUN_LOG_NAME)
    sc = load_scenario("paper-1-free")
    r, w = sc.trajectory.radius_m, sc.trajectory.omega_rad_s
    np.testing.assert_allclose(log.position_ned_m[0], sc.initial.position_ned_m, atol=0.02)
    e = (-r + math.sqrt(r * r + 4 * (r * w) ** 2 / (1.5 * 2.0))) / 2  # e (r + e) = V^2 / (k_v k_p)
    assert abs(m["path_err_final_m"] - e) < 0.05, (m["path_err_final_m"], e)
    # the simulator (component 25) is still reached through the autopilot after the attached run
    ack = gcs.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 1.0, target_component=SIM_COMP)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED


TURBULENT_HOLD = """\
name: attached-turbulence
duration_s: 0.5
initial:
  position_ned: [0.0, 0.0, -1.0]
trajectory: {type: hold, position_ned: [0.0, 0.0, -1.0], yaw_rad: 0.0}
environment:
  drag: {mu1: 0.172, mu2: 0.0025}
  wind_ned: [2.0, 0.0, 0.0]
  turbulence: {intensity_m_s: 1.25, length_scale_m: 7.5, seed: 5}
  com_offset_frd: [0.01, 0.0, 0.0]
  ground: false
events:
  - {t_s: 0.25, set: {SIM_WIND_TURB: 0.75}}
"""


def test_attach_sets_the_scenarios_turbulence_on_the_simulator(rig_factory, tmp_path):
    """--attach sets the scenario's whole SIM_* environment as the simulator starts a run with it
    (simulator.sim_params.scenario_values; it used to omit SIM_WIND_TURB, SIM_WIND_TURB_L,
    SIM_WIND_SEED and the centre of mass: an attached turbulent scenario flew in still air), and
    its parameter events at their time: SIM_WIND_TURB is the event's value once it has run."""
    from simulator.sim_params import scenario_values

    scenario_file = tmp_path / "attached-turbulence.yaml"
    scenario_file.write_text(TURBULENT_HOLD)
    rig = rig_factory(sim_args=("--speed", "max"), gcs_on="api")  # a simulator with none of it
    gcs = rig.gcs
    assert gcs.get_param("SIM_WIND_TURB", SIM_COMP).param_value == 0.0
    out, err = io.StringIO(), io.StringIO()
    code = main(
        ["scenario", str(scenario_file), "--attach", "--connect", f"udpin:127.0.0.1:{rig.ports.gcs}", "--no-plots"],
        out=out,
        err=err,
    )
    assert code == 0, f"{out.getvalue()}\n{err.getvalue()}\n{rig.tails()}"
    expected = scenario_values(load_scenario(scenario_file))
    expected["SIM_WIND_TURB"] = 0.75  # the event at 0.25 s of the 0.5 s run has landed
    for name in ("SIM_WIND_TURB", "SIM_WIND_TURB_L", "SIM_WIND_SEED", "SIM_WIND_N", "SIM_DRAG_MU1", "SIM_COM_OFS_X"):
        got = gcs.get_param(name, SIM_COMP).param_value
        assert math.isclose(got, expected[name], rel_tol=1e-6), (name, got, expected[name])
    assert (expected["SIM_WIND_TURB_L"], expected["SIM_WIND_SEED"]) == (7.5, 5)  # the file's, not defaults


def test_attach_refuses_a_gust_before_changing_anything(rig_factory, tmp_path):
    """A gust (or a failure) cannot be scheduled over MAVLink: --attach says so (exit 2) and leaves
    the simulator as it was (it used to set the environment, then fail on the event)."""
    scenario_file = tmp_path / "attached-gust.yaml"
    scenario_file.write_text(
        TURBULENT_HOLD.replace(
            "{t_s: 0.25, set: {SIM_WIND_TURB: 0.75}}",
            "{t_s: 0.25, gust: {amplitude_ned: [0.0, 1.0, 0.0], duration_s: 0.1}}",
        )
    )
    rig = rig_factory(sim_args=("--speed", "max"), gcs_on="api")
    out, err = io.StringIO(), io.StringIO()
    code = main(
        ["scenario", str(scenario_file), "--attach", "--connect", f"udpin:127.0.0.1:{rig.ports.gcs}", "--no-plots"],
        out=out,
        err=err,
    )
    assert code == 2, err.getvalue()
    assert "gust at t = 0.25 s cannot be scheduled over MAVLink" in err.getvalue()
    assert rig.gcs.get_param("SIM_WIND_TURB", SIM_COMP).param_value == 0.0
