"""The core with EST_TYPE: switching only while disarmed (PARAM_SET and a parameter reload),
the estimate reset by a clock reset and by a numerical failure; EST_TYPE 0 untouched."""

from __future__ import annotations

import math

import numpy as np
import yaml

from autopilot.core import Autopilot
from autopilot.laws.types import VehicleState
from autopilot.param_table import make_param_store
from autopilot.vehicle.decisions import Outcome
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()


def _ap(**params):
    ap = Autopilot(VEHICLE, make_param_store(params), rate_hz=250.0, warm_up=False)
    ap.commander.set_sim_link(True)
    return ap


def test_reload_that_would_switch_est_type_while_armed_is_refused(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump({"EST_TYPE": 1}))
    ap = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, warm_up=False, params_file=str(f))
    ap.commander.set_sim_link(True)
    st = VehicleState(0.0, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))
    ap.hil_sensor(0, st, 0.0)
    assert ap.commander.arm(0.0, 0.0, st).accepted
    d = ap.storage(0)
    assert d.outcome is Outcome.FAILED and "EST_TYPE changes only when disarmed" in d.reason
    assert ap.params["EST_TYPE"] == 0 and not ap.estimating
    ap.commander.disarm(0.0, st, force=True)
    assert ap.storage(0).accepted and ap.estimating
    assert ap.storage(0).accepted and ap.estimating  # the same value again: the estimate is kept


def test_clock_reset_and_non_finite_estimate_restart_the_estimator():
    ap = _ap(EST_TYPE=1)
    est = ap.estimator
    sample = (1000, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0, 0.21, 0.0, 0.42, 1013.0, 0.0, 0.0, 15.0, 0x1FFF, 0)
    sensors = type("S", (), {"sensor_values": sample, "pop_gps": lambda self: ()})()
    ap.hil_sensor(1000, None, 0.0, None, sensors)
    assert est.aligned and ap.state is not None
    ap.clock_reset(0.0)
    assert not est.aligned
    ap.hil_sensor(2000, None, 0.0, None, sensors)
    assert est.aligned
    est.ekf.x[0] = math.nan  # a numerical failure
    assert est.state(0.002) is None and not est.aligned and est.counts["resets"] == 1
