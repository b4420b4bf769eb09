"""The scenario plan (gcs_tools.runners.plan.ScenarioPlan): what both runners carry out.

- The SIM_* environment an attached run sets, over a simulator started without a scenario, gives
  every SIM_* value the simulator starts that scenario with (one scenario -> SIM_* mapping:
  ``simulator.sim_params.scenario_values``), for every bundled scenario.
- The autopilot parameters in the order a ground station must set them.
- An attached run refuses what MAVLink cannot schedule (a gust, a failure) before it changes anything.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs_tools.runners.mavlink import _attach_events
from gcs_tools.runners.plan import SCENARIO_PARAMS, ScenarioPlan
from gcs_tools.usage import UsageError
from simulator.scenario import load_scenario
from simulator.sim_params import initial_values
from sitl_common.vehicle_config import DEFAULT_VEHICLE, load_vehicle

SCENARIOS = sorted(p.stem for p in (Path(__file__).parents[2] / "config" / "scenarios").glob("*.yaml"))
VEHICLE = load_vehicle(DEFAULT_VEHICLE)


@pytest.mark.parametrize("name", SCENARIOS)
def test_attached_environment_is_the_one_the_simulator_starts_the_scenario_with(name):
    sc = load_scenario(name)
    values = ScenarioPlan(sc).sim_values()
    assert list(values)[-1] == "SIM_TETHER"  # last: the simulator checks it against |x|
    assert {**initial_values(VEHICLE), **values} == initial_values(VEHICLE, sc)


def test_a_turbulent_scenario_plans_its_turbulence():
    values = ScenarioPlan(load_scenario("hover-turbulence")).sim_values()
    assert (values["SIM_WIND_TURB"], values["SIM_WIND_TURB_L"], values["SIM_WIND_SEED"]) == (1.5, 10.0, 2)
    assert ScenarioPlan(load_scenario("paper-1")).sim_values()["SIM_WIND_TURB"] == 0.0  # an earlier run's goes


def test_autopilot_parameters_in_order_fresh_and_attached():
    plan = ScenarioPlan(load_scenario("paper-2a-realistic"))  # on the EKF: EST_* then EST_TYPE
    fresh = plan.autopilot_params("lee", {"LEE_KX": 3.0})
    names = [n for n, _, _ in fresh]
    assert names[0] == "CTRL_TYPE" and names[1 : 1 + len(SCENARIO_PARAMS)] == list(SCENARIO_PARAMS)
    assert names.index("EST_GPS_DELAY") < names.index("EST_TYPE") < names.index("LEE_KX") == len(names) - 1
    attached = [n for n, _, _ in plan.autopilot_params("lee", fresh=False)]
    assert not set(SCENARIO_PARAMS) & set(attached)  # an attached vehicle keeps its own protections
    truth = [n for n, _, _ in ScenarioPlan(load_scenario("paper-1")).autopilot_params("paper")]
    assert "EST_TYPE" not in truth  # a fresh autopilot's default (the truth): not sent
    assert "EST_TYPE" in [
        n for n, _, _ in ScenarioPlan(load_scenario("paper-1")).autopilot_params("paper", fresh=False)
    ]


def test_attach_refuses_a_gust_and_schedules_parameter_events_at_their_time():
    with pytest.raises(UsageError, match="gust at t = 8 s cannot be scheduled over MAVLink"):
        _attach_events(ScenarioPlan(load_scenario("hover-turbulence")), 0.0)
    with pytest.raises(UsageError, match="failure at t = 6 s"):
        _attach_events(ScenarioPlan(load_scenario("circle-gps-loss")), 0.0)
    from simulator.sim_params import SIM_PARAM_NAMES

    events = _attach_events(ScenarioPlan(load_scenario("circle-motor-degraded")), 10.0)
    assert events == [
        (15.0, SIM_PARAM_NAMES.index("SIM_ENGINE_FAIL"), 1.0),
        (15.0, SIM_PARAM_NAMES.index("SIM_ENGINE_MUL"), 0.7),
    ]


def test_both_runners_upload_the_same_samples():
    """The in-process runner hands ``plan.upload`` to the autopilot, the MAVLink runner sends it:
    one grid, one set of values (x_d(0) at t0, nothing at or before the clock)."""
    plan = ScenarioPlan(load_scenario("paper-2a"))
    up = plan.upload(t0_s=0.5, now_s=0.4995)
    assert up.time_boot_ms[0] == 500 and (up.time_boot_ms[1:] - up.time_boot_ms[:-1] == 1).all()
    assert up.time_boot_ms[-1] == 500 + round(plan.scenario.duration_s * 1000)  # x_d(t) over [0, duration]
