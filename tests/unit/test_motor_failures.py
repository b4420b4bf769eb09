"""Failed rotors and injected failures in the simulator, by their physics: a rotor that is off
makes zero thrust at its commanded speed (the truth the plant reports), SIM_ENGINE_MUL scales
exactly that rotor's thrust and drag torque, OK restores it; combinations that are not
implemented are UNSUPPORTED and change nothing; garbage from the network is DENIED and changes
nothing; the scenario keys ``set``, ``failure`` and ``gust`` land at their time and reject bad
values naming the key."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from simulator.failure_command import inject_failure
from simulator.physics.plant import Plant
from simulator.scenario import ScenarioError, load_scenario
from simulator.session import create_session
from simulator.sim_params import ParamError
from sitl_common import failures as F
from sitl_common.vehicle_config import load_vehicle

pytestmark = pytest.mark.unit

VEHICLE = load_vehicle()
HOVER = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)
C_T = VEHICLE.airframe.thrust_coefficient


def hovering():
    """A session at the paper vehicle's hover speed, airborne (no ground)."""
    s = create_session(VEHICLE, None, rate_hz=250.0, physics_rate_hz=1000.0)
    s.set_param("SIM_GROUND", 0)
    s.plant.reset((0.0, 0.0, -5.0), motor_speeds_rad_s=[HOVER] * 4)
    s.plant.command_motors([HOVER] * 4)
    return s


def test_motor_off_makes_zero_thrust_and_the_rest_is_unchanged():
    s = hovering()
    healthy = s.plant.state
    res = s.inject_failure(F.UNIT_MOTOR, F.TYPE_OFF, 1)
    assert res.accepted and res.text == "failure injected: motor 1 off"
    thrusts = s.plant.rotor_thrusts_n()
    assert thrusts[0] == 0.0 and thrusts[1:] == pytest.approx([C_T * HOVER**2] * 3, rel=1e-12)
    st = s.plant.state
    assert st.thrust_n == pytest.approx(0.75 * healthy.thrust_n, rel=1e-12)
    assert abs(st.torque_frd_nm[1]) > 0.1  # motor 1 is the front rotor: its loss pitches the nose down
    s.advance()
    assert s.plant.state.velocity_ned_m_s[2] > 0.0  # three rotors at hover speed: it sinks
    assert s.messages[-1] == "failure injected: motor 1 off"
    assert s.disturbances.injections == [(0.0, "motor 1 off")]
    assert s.inject_failure(F.UNIT_MOTOR, F.TYPE_OK, 1).accepted
    assert s.plant.rotor_thrusts_n()[0] == pytest.approx(C_T * s.plant.state.motor_speeds_rad_s[0] ** 2, rel=1e-12)


@pytest.mark.parametrize("ftype, k", [(F.TYPE_WRONG, 0.7), (F.TYPE_SLOW, 0.5)])
def test_wrong_and_slow_reduce_thrust(ftype, k):
    s = hovering()
    assert s.inject_failure(F.UNIT_MOTOR, ftype, 0).accepted  # instance 0: all motors
    assert s.plant.rotor_thrusts_n() == pytest.approx([k * C_T * HOVER**2] * 4, rel=1e-12)


def test_sim_engine_mul_scales_the_failed_motors_only():
    s = hovering()
    tau0 = s.plant.state.torque_frd_nm.copy()
    s.set_param("SIM_ENGINE_MUL", 0.7)
    assert s.plant.rotor_thrusts_n() == pytest.approx([C_T * HOVER**2] * 4)  # no motor in the mask yet
    s.set_param("SIM_ENGINE_FAIL", 0b0101)  # motors 1 and 3 (front and back, both counter-clockwise)
    t = s.plant.rotor_thrusts_n()
    assert t[0] == pytest.approx(0.7 * C_T * HOVER**2, rel=1e-12) and t[2] == pytest.approx(t[0], rel=1e-12)
    assert t[1] == t[3] == pytest.approx(C_T * HOVER**2, rel=1e-12)
    # the counter-clockwise pair lost 30 % of its drag torque: a yaw torque appears
    assert abs(s.plant.state.torque_frd_nm[2] - tau0[2]) > 1e-3
    s.set_param("SIM_ENGINE_MUL", 0.0)  # ArduPilot's default: the mask alone kills them
    assert s.plant.rotor_thrusts_n()[0] == 0.0
    with pytest.raises(ParamError, match="beyond the vehicle's 4"):
        s.set_param("SIM_ENGINE_FAIL", 16)
    assert s.params["SIM_ENGINE_FAIL"] == 0b0101  # unchanged


def test_failure_injection_combines_with_the_mask():
    s = hovering()
    s.set_param("SIM_ENGINE_MUL", 0.5)
    s.set_param("SIM_ENGINE_FAIL", 1)
    s.inject_failure(F.UNIT_MOTOR, F.TYPE_WRONG, 1)
    assert s.plant.thrust_multipliers.tolist() == pytest.approx([0.35, 1.0, 1.0, 1.0])


@pytest.mark.parametrize(
    "unit, ftype, instance, result, detail",
    [
        (F.UNIT_MOTOR, 2, 1, F.RESULT_UNSUPPORTED, F.DETAIL_TYPE_UNSUPPORTED),  # stuck
        (F.UNIT_MOTOR, 7, 0, F.RESULT_UNSUPPORTED, F.DETAIL_TYPE_UNSUPPORTED),  # intermittent
        (0, 1, 2, F.RESULT_UNSUPPORTED, F.DETAIL_TYPE_UNSUPPORTED),  # a second gyro: one of each here
        (4, 1, 2, F.RESULT_UNSUPPORTED, F.DETAIL_TYPE_UNSUPPORTED),  # a second gps
        (105, 1, 0, F.RESULT_UNSUPPORTED, F.DETAIL_UNIT_UNSUPPORTED),  # PX4's MAVLINK_SIGNAL
        (F.UNIT_MOTOR, 1, 5, F.RESULT_DENIED, F.DETAIL_NO_INSTANCE),  # a fifth motor
    ],
)
def test_not_implemented_is_unsupported_and_changes_nothing(unit, ftype, instance, result, detail):
    s = hovering()
    res = s.inject_failure(unit, ftype, instance)
    assert (res.result, res.detail) == (result, detail) and res.text
    assert s.plant.thrust_multipliers.tolist() == [1.0] * 4 and s.disturbances.injections == []


def test_sensor_units_go_to_the_sensor_suite_when_there_is_one():
    class Suite:
        calls = []

        def inject(self, unit, ftype, instance):
            self.calls.append((unit, ftype, instance))
            return None if ftype == F.TYPE_OFF else "only off"

    s = hovering()
    s.sensors = Suite()
    assert s.inject_failure(4, F.TYPE_OFF, 1).accepted
    res = s.inject_failure(4, 2, 1)
    assert res.result == F.RESULT_UNSUPPORTED and "only off" in res.text
    assert Suite.calls == [(4, 1, 1), (4, 2, 1)]


def test_ideal_wrench_has_no_motors_to_fail():
    s = create_session(VEHICLE, load_scenario("paper-3-ideal"))
    assert s.inject_failure(F.UNIT_MOTOR, F.TYPE_OFF, 1).result == F.RESULT_UNSUPPORTED
    with pytest.raises(ParamError, match="no rotors"):
        s.set_param("SIM_ENGINE_FAIL", 1)


@pytest.mark.parametrize(
    "params, words",
    [
        ([None, 1.0, 1.0], "unit (param1) missing"),
        ([101.0, math.inf, 1.0], "out of range"),
        ([101.0, 1.0, -math.inf], "out of range"),
        ([101.5, 1.0, 1.0], "must be an integer"),
        ([101.0, 8.0, 1.0], "must be in 0..7"),
        ([101.0, 1.0, 256.0], "must be in 0..255"),
        ([-1.0, 1.0, 1.0], "must be in 0..255"),
        ([1e12, 1.0, 1.0], "out of range"),
    ],
)
def test_garbage_from_the_network_is_denied_and_changes_nothing(params, words):
    s = hovering()
    result, detail, reason = inject_failure(params + [None] * 4, s)
    assert (result, detail) == (F.RESULT_DENIED, F.DETAIL_BAD_PARAMS) and words in reason
    assert s.plant.thrust_multipliers.tolist() == [1.0] * 4


def test_failure_request_parsing():
    assert F.parse_request(101.0, 1.0, None) == (101, 1, 0)  # NaN instance: all
    assert F.describe(101, 1, 1) == "motor 1 off" and F.describe(4, 0, 0) == "gps all ok"


# --- scenario events -----------------------------------------------------------------------------
BASE = {
    "duration_s": 10.0,
    "initial": {"position_ned": [0, 0, -2]},
    "trajectory": {"type": "hold", "position_ned": [0, 0, -2]},
}


def _load(tmp_path, events, **extra):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**BASE, **extra, "events": events}))
    return load_scenario(path)


def test_set_failure_and_gust_events_land_at_their_time(tmp_path):
    sc = _load(
        tmp_path,
        [
            {"t_s": 0.1, "set": {"SIM_ENGINE_FAIL": 1, "SIM_ENGINE_MUL": 0.7}},
            {"t_s": 0.2, "failure": {"unit": "motor", "type": "off", "instance": 2}},
            {"t_s": 0.3, "gust": {"amplitude_ned": [2.0, 0.0, 0.0], "duration_s": 0.4}},
        ],
    )
    s = create_session(VEHICLE, sc)
    mul = []
    wind = []
    for _ in range(200):  # 0.8 s
        s.advance()
        mul.append(s.plant.thrust_multipliers.tolist())
        wind.append(s.plant.wind_ned_m_s[0])
    t = (np.arange(200) + 1) * 0.004
    assert mul[int(0.1 / 0.004) - 2] == [1.0] * 4 and mul[int(0.1 / 0.004)] == [0.7, 1.0, 1.0, 1.0]
    assert mul[int(0.2 / 0.004) + 1] == [0.7, 0.0, 1.0, 1.0]
    w = np.array(wind)
    assert np.all(w[t < 0.3] == 0.0) and np.all(w[t > 0.71] == 0.0)
    assert w.max() == pytest.approx(2.0, abs=0.01) and abs(t[np.argmax(w)] - 0.5) < 0.01
    assert s.disturbances.injections == [
        (0.1, "SIM_ENGINE_FAIL 1 x0"),
        (0.1, "SIM_ENGINE_FAIL 1 x0.7"),
        (0.2, "motor 2 off"),
    ]
    assert "failure injected: motor 2 off" in s.messages  # for the operator, as a STATUSTEXT


@pytest.mark.parametrize(
    "event, words",
    [
        ({"t_s": 1.0, "set": {"SIM_NOPE": 1}}, "events[0].set.SIM_NOPE: not a simulator parameter"),
        ({"t_s": 1.0, "set": {"SIM_ENGINE_MUL": 1.5}}, "events[0].set.SIM_ENGINE_MUL"),
        ({"t_s": 1.0, "set": {}}, "events[0].set: must name at least one"),
        ({"t_s": 1.0, "failure": {"unit": "wing", "type": "off"}}, "events[0].failure.unit"),
        ({"t_s": 1.0, "failure": {"unit": "motor", "type": "broken"}}, "events[0].failure.type"),
        ({"t_s": 1.0, "failure": {"unit": "motor", "type": "off", "instance": 1.5}}, "failure.instance: must be an"),
        ({"t_s": 1.0, "gust": {"amplitude_ned": [1, 0], "duration_s": 1}}, "events[0].gust.amplitude_ned"),
        ({"t_s": 1.0, "gust": {"amplitude_ned": [1, 0, 0], "duration_s": 0}}, "events[0].gust.duration_s"),
    ],
)
def test_bad_event_keys_are_named(tmp_path, event, words):
    with pytest.raises(ScenarioError, match=None) as err:
        _load(tmp_path, [event])
    assert words in str(err.value), str(err.value)


def test_turbulence_key_sets_the_parameters(tmp_path):
    sc = _load(tmp_path, [], environment={"turbulence": {"intensity_m_s": 1.0, "length_scale_m": 20.0, "seed": 3}})
    s = create_session(VEHICLE, sc)
    assert (s.params["SIM_WIND_TURB"], s.params["SIM_WIND_TURB_L"], s.params["SIM_WIND_SEED"]) == (1.0, 20.0, 3)
    with pytest.raises(ScenarioError, match="environment.turbulence.seed: must be an integer"):
        _load(tmp_path, [], environment={"turbulence": {"intensity_m_s": 1.0, "seed": 0.5}})


def test_plant_refuses_multipliers_outside_0_1():
    p = Plant(VEHICLE)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        p.set_thrust_multipliers([1.0, 1.0, 1.2, 1.0])
    assert p.thrust_multipliers.tolist() == [1.0] * 4
