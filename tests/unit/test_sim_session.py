"""Pure parts of sitl-sim: SIM_* table, Session (timed changes, actuators, sensors), loops with a fake clock."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator.loop import LoopStats, run_lockstep, run_realtime
from simulator.physics.plant import Plant
from simulator.scenario import load_scenario
from simulator.sensors import SENSOR_PARAM_NAMES
from simulator.session import Session, create_session, isa_pressure_hpa
from simulator.sim_params import (
    SIM_PARAM_NAMES,
    SIM_PARAMS,
    ParamError,
    event_changes,
    initial_values,
    make_store,
)
from sitl_common.hil import LAYOUT_IDEAL_WRENCH, LAYOUT_NORMALISED, ActuatorReply
from sitl_common.rotation import ned_to_frd, quat_to_rotation
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
HOVER = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)


def airborne_session(changes=(), actuator="motors", rate=250.0):
    plant = Plant(VEHICLE, rate_hz=1000.0)
    plant.reset((0.0, 0.0, -1.0))
    values = initial_values(VEHICLE)
    values["SIM_GROUND"] = 0
    return Session(
        plant,
        make_store(values),
        steps_per_exchange=int(1000 / rate),
        physics_rate_hz=1000.0,
        actuator=actuator,
        n_motors=4,
        max_speed_rad_s=VEHICLE.motor.max_speed_rad_s,
        changes=changes,
    )


def test_table_is_complete_and_ordered():
    assert SIM_PARAM_NAMES == (
        "SIM_MASS",
        "SIM_DRAG_MU1",
        "SIM_DRAG_MU2",
        "SIM_TETHER",
        "SIM_TETHER_LEN",
        "SIM_WIND_N",
        "SIM_WIND_E",
        "SIM_WIND_D",
        "SIM_SPEED",
        "SIM_GROUND",
        "SIM_BAT_ENABLE",
        "SIM_BAT_CAP_AH",
        "SIM_BAT_CELLS",
        "SIM_BAT_START",
        *SENSOR_PARAM_NAMES,  # simulator.sensors.params, after the plant's (indices unchanged)
        "SIM_WIND_TURB",
        "SIM_WIND_TURB_L",
        "SIM_WIND_SEED",
        "SIM_ENGINE_FAIL",
        "SIM_ENGINE_MUL",
        "SIM_COM_OFS_X",
        "SIM_COM_OFS_Y",
        "SIM_COM_OFS_Z",
        "SIM_ROT_DAMP_XY",
        "SIM_ROT_DAMP_Z",
        "SIM_ROTOR_J",
        "SIM_MOTOR_TAU",
    )
    assert all(s.min < s.max and s.unit is not None for s in SIM_PARAMS)


def test_initial_values_and_events_from_scenario():
    sc = load_scenario("paper-2c")
    v = initial_values(VEHICLE, sc)
    assert (v["SIM_TETHER"], v["SIM_TETHER_LEN"], v["SIM_GROUND"]) == (1, 2.0, 0)
    assert (v["SIM_DRAG_MU1"], v["SIM_DRAG_MU2"]) == (0.0, 0.0)
    assert event_changes(sc.events[0]) == [("SIM_MASS", 6.0)]
    none = initial_values(VEHICLE)
    assert none["SIM_GROUND"] == 1 and none["SIM_TETHER"] == 0 and none["SIM_MASS"] == VEHICLE.mass_kg


def test_change_lands_on_the_physics_step_between_exchanges():
    s = airborne_session(changes=[(0.202, "SIM_MASS", 6.0)])
    ref = Plant(VEHICLE, rate_hz=1000.0)
    ref.reset((0.0, 0.0, -1.0))
    ref.command_motors([HOVER] * 4)
    s.apply_actuators([HOVER / VEHICLE.motor.max_speed_rad_s] * 4, False)
    ref.command_motors(s.plant._params[-4:])  # the very speeds the session commanded
    while s.t_s < 0.3 - 1e-12:
        s.advance()
    ref.step(202)
    ref.set_mass(6.0)
    ref.step(98)
    assert s.step_index == 300 and s.plant.state.mass_kg == 6.0
    np.testing.assert_array_equal(s.plant.state.velocity_ned_m_s, ref.state.velocity_ned_m_s)
    # Hover thrust of 4 kg on 6 kg from 0.202 s: v_z = g (1 - 4/6) 0.098 s.
    assert s.plant.state.velocity_ned_m_s[2] == pytest.approx(VEHICLE.gravity_m_s2 / 3 * 0.098, rel=1e-9)


def test_schedule_validation_and_float32_times():
    s = airborne_session()
    for _ in range(10):
        s.advance()
    assert s.schedule("SIM_MASS", 5.0, float(np.float32(0.1))) == 100  # 0.10000000149 s -> step 100
    with pytest.raises(ParamError, match="past"):
        s.schedule("SIM_MASS", 5.0, 0.01)
    with pytest.raises(ParamError, match="SIM_MASS"):
        s.schedule("SIM_MASS", -1.0, 0.2)
    with pytest.raises(ParamError):
        s.schedule("SIM_NOPE", 1.0, 0.2)
    s.schedule("SIM_WIND_N", 3.0, math.nan)  # NaN = now
    assert s.params["SIM_WIND_N"] == 3.0 and s.plant.wind_ned_m_s[0] == 3.0
    assert s.pending_changes == 1


def test_plant_refusal_rolls_back():
    s = airborne_session()
    s.set_param("SIM_TETHER_LEN", 0.5)
    with pytest.raises(ParamError, match="refused"):
        s.set_param("SIM_TETHER", 1)  # |x| = 1 m > 0.5 m: a constraint tether cannot start taut
    assert s.params["SIM_TETHER"] == 0 and s.plant.tether_model == "off"


def test_layout_mismatch_zero_thrust_reported_once():
    s = airborne_session()
    assert s.apply_actuators([0.5] * 16, layout=LAYOUT_IDEAL_WRENCH) is not None
    assert s.apply_actuators([0.5] * 16, layout=LAYOUT_IDEAL_WRENCH) is None
    assert list(s.plant._params[-4:]) == [0.0] * 4
    assert s.apply_actuators([math.nan] * 16, layout=LAYOUT_NORMALISED) is None  # same episode
    assert s.apply_actuators([0.5] * 16, layout=LAYOUT_NORMALISED) is None
    assert s.apply_actuators([0.5] * 16, layout=LAYOUT_IDEAL_WRENCH) is not None  # a new episode
    w = airborne_session(actuator="ideal-wrench")
    assert w.apply_actuators([40.0, 0.1, 0.0, 0.0] + [0.0] * 12, layout=LAYOUT_IDEAL_WRENCH) is None


def test_measure_frames_and_sensors():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.standard_normal(4)
        q /= np.linalg.norm(q)
        u = rng.standard_normal(3)
        np.testing.assert_allclose(ned_to_frd(*q, *u), quat_to_rotation(q).T @ u, atol=1e-12)
    assert isa_pressure_hpa(0.0) == pytest.approx(1013.25)
    assert isa_pressure_hpa(1000.0) == pytest.approx(898.7, abs=0.1)  # ISA table
    s = create_session(VEHICLE, home=(47.0, 8.0, 500.0))
    m = s.measure()
    assert m.time_usec == 0 and m.alt_m == 500.0 and (m.lat_deg, m.lon_deg) == (47.0, 8.0)
    assert m.accel_frd_m_s2[2] == pytest.approx(-VEHICLE.gravity_m_s2)  # resting on the ground


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def monotonic(self):
        return self.t


class FakeLink:
    """Answers each new state after 100 us of fake wall time, optionally ignoring the first sends."""

    def __init__(self, clock, ignore_first=0):
        self.clock, self.ignore = clock, ignore_first
        self.sent: list[int] = []
        self.batteries: list[tuple[int, float]] = []  # (time_usec of the state, remaining)
        self.unanswered = None

    def send_heartbeat(self, now, paused=False):
        pass

    def release_stale_pause(self, now):
        pass

    def send_state(self, meas, to_clients=False):
        self.sent.append(meas.time_usec)
        if self.ignore > 0:
            self.ignore -= 1
        else:
            self.unanswered = meas.time_usec

    def send_truth(self, t_ms, pairs):
        pass

    def send_battery(self, reading):
        self.batteries.append((self.sent[-1], reading.remaining))

    def send_statustext(self, text, severity=None, to=None):
        pass

    def receive(self, timeout, now):
        if self.unanswered is not None:
            self.clock.t += 100e-6
            t, self.unanswered = self.unanswered, None
            return [ActuatorReply(t, [HOVER / VEHICLE.motor.max_speed_rad_s] * 4 + [0.0] * 12, 128, 1)]
        self.clock.t += timeout
        return []


@pytest.mark.parametrize("speed", [0.0, 1.0, 4.0])
def test_lockstep_speed_cap_and_resend(speed):
    clock = FakeClock()
    s = create_session(VEHICLE, speed=speed)
    link = FakeLink(clock, ignore_first=3)
    stats = run_lockstep(link, s, clock, lambda: s.t_s >= 0.5)
    assert isinstance(stats, LoopStats) and stats.exchanges == 125 and stats.resends == 3
    assert link.sent[:4] == [0, 0, 0, 0] and link.sent[4] == 4000
    assert [t for t, _ in link.batteries] == [0]  # 2 Hz of simulated time: not per exchange nor per re-send
    if speed == 0.0:
        assert stats.wall_s < 0.2  # only the fake reply latency and the ignored sends
    else:
        assert 0.5 / speed - 0.01 <= stats.wall_s <= 0.5 / speed + 0.05


def test_realtime_steps_from_the_wall_clock():
    clock = FakeClock()
    s = create_session(VEHICLE, speed=2.0)
    link = FakeLink(clock)
    stats = run_realtime(link, s, clock, lambda: clock.t >= 0.5)
    assert stats.sim_s == pytest.approx(1.0, abs=0.01)  # speed 2: 1 s of simulated time in 0.5 s
