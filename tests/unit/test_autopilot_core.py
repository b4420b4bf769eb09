"""The autopilot core's clock and control stepping (autopilot.core), and the helpers that need no
sockets (PX4 parameter encoding, geodesy, the tlog): in-process, no network."""

import math
import os
import struct

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.core import Autopilot  # noqa: E402
from autopilot.laws.types import VehicleState  # noqa: E402
from autopilot.mavlink.tlog import TlogWriter  # noqa: E402
from autopilot.param_table import make_param_store  # noqa: E402
from autopilot.vehicle.decisions import FlightState  # noqa: E402
from sitl_common.geodesy import LocalTangentPlane  # noqa: E402
from sitl_common.hil import FLAG_IDEAL_WRENCH, FLAG_LOCKSTEP, FLAG_ROTOR_SPEEDS  # noqa: E402
from sitl_common.px4 import encode_param_value, param_set_candidates  # noqa: E402
from sitl_common.vehicle_config import load_vehicle  # noqa: E402


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture
def ap(vehicle):
    a = Autopilot(vehicle, make_param_store(), rate_hz=250.0)
    a.commander.set_sim_link(True)
    return a


def ground(t_us):
    return VehicleState(t_us * 1e-6, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))


def test_lockstep_steps_once_per_period_and_holds_in_between(ap):
    results = [ap.hil_sensor(k * 1000, ground(k * 1000), 0.0) for k in range(40)]  # 1 kHz sensors
    assert results.count("step") == 10 and results.count("held") == 30
    assert results[0] == "step" and results[4] == "step" and results[1:4] == ["held"] * 3
    assert ap.now_s == pytest.approx(0.039) and ap.stats["overruns"] == 0
    ap.hil_sensor(39_000, ground(39_000), 0.0)  # a re-sent state (same time): held, no step
    assert ap.stats["steps"] == 10


def test_skipped_periods_count_as_overruns(ap):
    ap.hil_sensor(0, ground(0), 0.0)
    ap.hil_sensor(12_000, ground(12_000), 0.0)  # 3 periods later: 2 control periods never ran
    assert ap.stats["overruns"] == 2


def test_disarmed_sends_zero_and_flying_sends_motor_speeds(ap, vehicle):
    ap.hil_sensor(0, ground(0), 0.0)
    assert ap.controls == (0.0,) * 16 and not ap.commander.armed
    assert ap.actuator_flags == FLAG_LOCKSTEP | FLAG_ROTOR_SPEEDS  # rotor speeds in rad/s
    assert ap.commander.arm(0.0, 0.0, ground(0)).accepted
    assert ap.commander.takeoff(0.0, ground(0), 2.0).accepted
    ap.hil_sensor(4000, ground(4000), 0.0)
    assert ap.commander.armed
    w = np.array(ap.controls[:4])
    assert np.all((w > 0) & (w <= vehicle.motor.max_speed_rad_s)) and ap.controls[4:] == (0.0,) * 12
    # asked to climb from rest: more than hover thrust
    hover = vehicle.airframe.hover_speed_rad_s(ap.params["CTRL_MASS"], vehicle.gravity_m_s2)
    assert np.mean(w) > hover
    assert ap.command is not None and ap.command.control.v_desired_ned_m_s[2] < 0


FREE_FALL = (0.0, 0.0, 0.0)  # IMU specific force [m/s^2 FRD] with nothing holding the vehicle up


def test_arming_while_time_stands_still_answers_that_time_with_the_armed_command(ap, vehicle):
    """The simulator is paused at t = 0 (it re-sends the same HIL_SENSOR) while the ground station
    arms: the reply to t = 0 after arming must already be the flying command (here: hold in the
    air, at rest, so the weight of the assumed mass), not the disarmed zeros held for a period."""
    assert ap.hil_sensor(0, ground(0), 0.0, FREE_FALL) == "step"
    assert ap.controls == (0.0,) * 16
    assert ap.hil_sensor(0, ground(0), 0.0, FREE_FALL) == "held"  # re-sent, nothing changed
    assert ap.commander.arm(0.0, 0.0, ground(0)).accepted
    assert ap.commander.state is FlightState.HOLD  # airborne by the IMU, v = 0
    assert ap.hil_sensor(0, ground(0), 0.0, FREE_FALL) == "step"
    assert ap.commander.armed and ap.stats["steps"] == 2 and ap.stats["mode_steps"] == 1
    hover = vehicle.airframe.hover_speed_rad_s(ap.params["CTRL_MASS"], vehicle.gravity_m_s2)
    speeds = np.array(ap.controls[:4])
    np.testing.assert_allclose(speeds, hover, rtol=1e-6)
    assert ap.hil_sensor(0, ground(0), 0.0, FREE_FALL) == "held"  # once per change
    assert ap.hil_sensor(4000, ground(4000), 0.0, FREE_FALL) == "step"  # the step grid did not move


def test_a_mode_change_between_grid_steps_steps_at_once_and_keeps_the_grid(ap):
    ap.hil_sensor(0, ground(0), 0.0)
    ap.commander.arm(0.0, 0.0, ground(0))
    assert ap.commander.state is FlightState.ARMED  # no IMU data: speed alone, on the ground
    assert ap.hil_sensor(1000, ground(1000), 0.0) == "step"  # ARMED since the last step
    assert ap.commander.takeoff(0.0015, ground(1000), 2.0).accepted
    results = [ap.hil_sensor(k * 1000, ground(k * 1000), 0.0) for k in range(2, 9)]
    assert results == ["step", "held", "step", "held", "held", "held", "step"]
    assert ap.controls[0] > 0


def test_ideal_wrench_layout(vehicle):
    ap = Autopilot(vehicle, make_param_store(), output_kind="ideal-wrench")
    ap.commander.set_sim_link(True)
    ap.commander.arm(0.0, 0.0, ground(0))
    ap.commander.takeoff(0.0, ground(0), 2.0)
    ap.hil_sensor(0, ground(0), 0.0)
    assert ap.actuator_flags == FLAG_LOCKSTEP | FLAG_IDEAL_WRENCH
    weight = ap.params["CTRL_MASS"] * vehicle.gravity_m_s2
    assert ap.controls[0] > 0.5 * weight  # thrust [N] in controls[0]


def test_time_going_backwards_resets_cleanly(ap):
    ap.hil_sensor(0, ground(0), 0.0)
    ap.commander.arm(0.0, 0.0, ground(0))
    ap.hil_sensor(400_000, ground(400_000), 0.0)
    assert ap.hil_sensor(4000, ground(4000), 0.0) == "reset"
    assert ap.commander.state is FlightState.DISARMED and ap.now_s == pytest.approx(0.004)
    assert ap.stats["clock_resets"] == 1
    assert ap.hil_sensor(8000, ground(8000), 0.0) == "step"  # steps resume on the new clock


def test_parameter_changes_reach_the_controller(ap):
    ctrl = ap.stack.controller
    assert ap.set_param("PAP_KV", 2.0) is None and ctrl.k_v == 2.0
    assert ap.set_param("CTRL_MASS", 5.0) is None and ap.stack.controller.model.mass_kg == 5.0
    assert "outside" in ap.set_param("PAP_KV", 1e6) and ap.params["PAP_KV"] == 2.0
    assert ap.set_param("CTRL_TYPE", 2) is None and ap.stack.controller.name == "lee"  # rebuilt: not flying
    ap.commander.arm(0.0, 0.0, ground(0))
    ap.commander.takeoff(0.0, ground(0), 2.0)
    assert "not flying" in ap.set_param("CTRL_TYPE", 0) and ap.params["CTRL_TYPE"] == 2


def test_preflight_storage(tmp_path, vehicle):
    save = tmp_path / "saved.yaml"
    ap = Autopilot(vehicle, make_param_store(), save_file=str(save), params_file=str(save), warm_up=False)
    ap.set_param("PAP_KV", 2.5)
    assert ap.storage(1).accepted and "PAP_KV: 2.5" in save.read_text()
    ap.set_param("PAP_KV", 1.0)
    assert ap.storage(0).accepted and ap.params["PAP_KV"] == 2.5 and ap.stack.controller.k_v == 2.5
    assert ap.storage(2).accepted and ap.params["PAP_KV"] == ap.params.spec("PAP_KV").default
    assert not Autopilot(vehicle, make_param_store(), warm_up=False).storage(1).accepted  # no file given


def test_int_params_are_encoded_bytewise_like_px4():
    raw = encode_param_value(3, True)
    assert struct.pack("<f", raw) == struct.pack("<i", 3)
    assert param_set_candidates(raw, mavlink2.MAV_PARAM_TYPE_INT32)[0] == 3
    assert param_set_candidates(2.0, mavlink2.MAV_PARAM_TYPE_REAL32) == [2.0]
    assert encode_param_value(1.5, False) == 1.5


def test_ned_to_geodetic_small_offsets():
    lat, lon, alt = LocalTangentPlane.at((47.0, 8.0, 500.0)).to_geodetic(111.32, 0.0, -10.0)
    assert lat == pytest.approx(47.0 + 111.32 / 6378137.0 * 180 / math.pi)
    assert lon == 8.0 and alt == 510.0
    _, lon, _ = LocalTangentPlane.at((60.0, 8.0, 0.0)).to_geodetic(0.0, 100.0, 0.0)
    assert (lon - 8.0) * math.pi / 180 * 6378137.0 * 0.5 == pytest.approx(100.0, rel=1e-9)


def test_tlog_is_readable_by_mavutil(tmp_path):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    path = tmp_path / "x.tlog"
    w = TlogWriter(path)
    for k in range(3):
        w.write(1_700_000_000_000_000 + k * 1000, mav.heartbeat_encode(2, 12, 0, 0, 3).pack(mav))
    w.write(1_700_000_000_010_000, mav.statustext_encode(6, b"hello").pack(mav))
    w.close()
    assert path.stat().st_size == 4 * 8 + 3 * 21 + len(mav.statustext_encode(6, b"hello").pack(mav))
    log = mavutil.mavlink_connection(str(path))
    types = []
    while (m := log.recv_match()) is not None:
        types.append(m.get_type())
    assert types == ["HEARTBEAT"] * 3 + ["STATUSTEXT"]
    assert log.timestamp == pytest.approx(1_700_000_000.01)
