"""The simulated battery (simulator/physics/battery.py), its SIM_BAT_* parameters in the session,
its BATTERY_STATUS values, and the battery failsafe's decisions (autopilot/vehicle/failsafes.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core import Autopilot
from autopilot.laws.types import VehicleState
from autopilot.param_table import make_param_store
from autopilot.vehicle.decisions import FlightState, Level
from autopilot.vehicle.failsafes import LAND, RTL, BatteryFailsafe, BatteryReport
from simulator.hil_values import battery_status_values
from simulator.physics.battery import (
    CELL_RESISTANCE_OHM,
    Battery,
    electrical_power_w,
    open_circuit_cell_v,
    rotor_shaft_power_w,
    wrench_shaft_power_w,
)
from simulator.physics.plant import Plant
from simulator.session import Session
from simulator.sim_params import ParamError, initial_values, make_store
from sitl_common.hil import LAYOUT_ROTOR_SPEEDS
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
HOVER = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)


def test_drain_is_the_integrated_power_over_the_terminal_voltage():
    bat = Battery(2.0, 6, 1.0)
    power_w, dt_s, n = 400.0, 0.004, 25_000  # 100 s at 400 W
    expected_as = 0.0
    for _ in range(n):
        i = bat.current_for(power_w)  # at the state of charge the interval starts with
        v = bat.terminal_v(i)
        assert v * i == pytest.approx(power_w, rel=1e-9)  # P = V I at the terminals
        expected_as += power_w / v * dt_s
        bat.drain(power_w, dt_s)
    r = bat.reading()
    assert r.consumed_ah * 3600.0 == pytest.approx(expected_as, rel=1e-9)
    assert r.energy_j == pytest.approx(power_w * n * dt_s, rel=1e-9)
    assert 1.0 - r.remaining == pytest.approx(r.consumed_ah / 2.0, rel=1e-9)
    # a mean current of 400 W / ~24 V: a physical magnitude, not only self-consistency
    assert 15.0 < expected_as / 100.0 < 18.5


def test_voltage_rises_with_charge_from_empty_to_full():
    socs = np.linspace(0.0, 1.0, 201)
    ocv = [open_circuit_cell_v(s) for s in socs]
    assert ocv[0] == pytest.approx(3.5) and ocv[-1] == pytest.approx(4.2)
    assert all(b > a for a, b in zip(ocv, ocv[1:]))
    loaded = []
    for s in socs:
        bat = Battery(5.0, 4, s)
        i = bat.current_for(300.0)
        loaded.append(bat.terminal_v(i))
        assert bat.terminal_v(i) == pytest.approx(4 * (open_circuit_cell_v(s) - CELL_RESISTANCE_OHM * i))
    assert all(b > a for a, b in zip(loaded, loaded[1:]))
    assert Battery(5.0, 4, 0.5).terminal_v(0.0) > Battery(5.0, 4, 0.5).terminal_v(50.0)  # sags under load


def test_an_empty_battery_stays_at_zero_and_overload_is_said():
    bat = Battery(0.001, 1, 0.01)
    for _ in range(100):
        bat.drain(50.0, 0.1)
    assert bat.soc == 0.0 and bat.reading().remaining == 0.0
    bat = Battery(1.0, 1, 1.0)
    bat.drain(1e6, 0.01)  # beyond V_oc^2 / 4R
    assert bat.reading().overloaded


@pytest.mark.parametrize(
    "cap, cells, soc", [(0.0, 6, 1.0), (-1.0, 6, 1.0), (math.nan, 6, 1.0), (1.0, 0, 1.0), (1.0, 15, 1.0),
                        (1.0, 2.5, 1.0), (1.0, 6, 1.5), (1.0, 6, -0.1)],
)  # fmt: skip
def test_bad_battery_parameters_are_refused(cap, cells, soc):
    with pytest.raises(ValueError):
        Battery(cap, cells, soc)


def test_rotor_power_is_drag_torque_times_speed():
    speeds = [HOVER, 0.9 * HOVER, 1.1 * HOVER, HOVER]
    torque = np.abs(VEHICLE.airframe.effectiveness()[3]) * np.square(speeds)  # eq. (7), per rotor
    assert rotor_shaft_power_w(speeds, VEHICLE.airframe.moment_coefficient) == pytest.approx(float(torque @ speeds))
    c_t, c_m = VEHICLE.airframe.thrust_coefficient, VEHICLE.airframe.moment_coefficient
    weight = VEHICLE.mass_kg * VEHICLE.gravity_m_s2
    assert wrench_shaft_power_w(weight, 4, c_t, c_m) == pytest.approx(rotor_shaft_power_w([HOVER] * 4, c_m))
    hover_w = electrical_power_w(rotor_shaft_power_w([HOVER] * 4, c_m))
    assert 300.0 < hover_w < 500.0  # the paper's 4 kg quadrotor hovering


def _session(**bat):
    plant = Plant(VEHICLE, rate_hz=1000.0)
    plant.reset((0.0, 0.0, -1.0))
    values = initial_values(VEHICLE)
    values.update(SIM_GROUND=0, **bat)
    return Session(plant, make_store(values), steps_per_exchange=4, physics_rate_hz=1000.0, max_speed_rad_s=1750.0)


def test_the_session_drains_by_the_rotors_and_never_changes_the_physics():
    on, off = _session(SIM_BAT_CAP_AH=1.0), _session(SIM_BAT_ENABLE=0)
    reports = 0
    for _ in range(500):  # 2 s at 250 Hz, hovering
        for s in (on, off):
            s.apply_actuators([HOVER] * 4, LAYOUT_ROTOR_SPEEDS)
            s.advance()
        reports += on.battery_due()
        assert not off.battery_due()
    np.testing.assert_array_equal(on.plant.state.position_ned_m, off.plant.state.position_ned_m)
    r = on.battery_reading()
    expected_ah = electrical_power_w(rotor_shaft_power_w([HOVER] * 4, VEHICLE.airframe.moment_coefficient)) * 2.0
    assert r.consumed_ah * 3600.0 == pytest.approx(expected_ah / r.voltage_v, rel=0.01)
    assert off.battery_reading().consumed_ah == 0.0
    assert reports == 5  # at once, then 2 Hz of simulated time: 0.5, 1.0, 1.5 and 2.0 s
    on.set_param("SIM_BAT_START", 0.3)
    assert on.battery.soc == 0.3 and on.battery.consumed_ah == 0.0
    on.set_param("SIM_BAT_CELLS", 3)
    assert on.battery_reading().voltage_v == pytest.approx(3 * open_circuit_cell_v(0.3), rel=1e-3)
    for name, bad in (("SIM_BAT_CELLS", 20), ("SIM_BAT_START", 1.5), ("SIM_BAT_CAP_AH", 0.0)):
        with pytest.raises(ParamError):
            on.set_param(name, bad)
    assert on.battery.cells == 3 and on.battery.soc == 0.3


def test_battery_status_values_say_the_pack_in_mavlink_units():
    bat = Battery(5.0, 12, 0.5)
    bat.drain(600.0, 10.0)
    r = bat.reading()
    (bid, _, _, _, voltages, current_ca, mah, hj, pct, left_s, _, ext) = battery_status_values(r)
    assert bid == 0 and len(voltages) == 10 and len(ext) == 4
    assert (sum(voltages) + sum(ext)) * 1e-3 == pytest.approx(r.voltage_v, abs=12e-3)  # 12 cells, ext for 11-12
    assert ext[2:] == [0, 0]
    assert (
        current_ca == round(r.current_a * 100) and mah == round(r.consumed_ah * 1000) and hj == round(r.energy_j / 100)
    )
    assert pct == round(r.remaining * 100) and left_s == pytest.approx(r.remaining * 5.0 * 3600 / r.current_a, abs=1)


# ------------------------------------------------------------------ the failsafe's decisions
def _report(remaining):
    return BatteryReport(22.0, 15.0, remaining, 1.0, 1e5, ())


def _run(fs, remainings, flying=True):
    return [(f.level, f.text, f.action) for r in remainings for f in fs.check(r, flying)]


def test_levels_are_said_once_and_critical_lands():
    fs = BatteryFailsafe({"COM_LOW_BAT_ACT": 2})
    assert _run(fs, [0.9, 0.5, float("nan")]) == []
    low = _run(fs, [0.14, 0.13, 0.12, 0.14])
    assert (
        [x[1] for x in low] == ["failsafe: battery low: 14 % remaining"]
        and low[0][0] is Level.WARNING
        and low[0][2] is None
    )
    crit = _run(fs, [0.07, 0.06])
    assert [x[2] for x in crit] == [None, LAND] and crit[0][1].startswith("failsafe: battery critical")
    emerg = _run(fs, [0.05, 0.0])
    assert [x[2] for x in emerg] == [None]  # said, but land was already asked for
    assert _run(fs, [0.9, 0.14]) == [(Level.WARNING, "failsafe: battery low: 14 % remaining", None)]  # a fresh battery


def test_actions_by_com_low_bat_act_and_only_in_flight():
    assert [x[2] for x in _run(BatteryFailsafe({"COM_LOW_BAT_ACT": 0}), [0.1, 0.06, 0.04])] == [None] * 3
    assert [x[2] for x in _run(BatteryFailsafe({"COM_LOW_BAT_ACT": 1}), [0.06, 0.04])] == [None, RTL, None]
    three = BatteryFailsafe({"COM_LOW_BAT_ACT": 3})
    assert [x[2] for x in _run(three, [0.06, 0.04])] == [None, RTL, None, LAND]
    ground = BatteryFailsafe({"COM_LOW_BAT_ACT": 2})
    assert [x[2] for x in _run(ground, [0.06], flying=False)] == [None]
    assert [x[2] for x in _run(ground, [0.06], flying=True)] == [LAND]  # critical found on the ground, then airborne
    jump = BatteryFailsafe({"COM_LOW_BAT_ACT": 2})
    assert [x[2] for x in _run(jump, [0.02])] == [None, LAND]  # straight to emergency
    assert BatteryFailsafe({"BAT_LOW_THR": 0.3}).check(0.25, False)[0].text.startswith("failsafe: battery low")


def test_the_core_lands_on_a_critical_battery():
    ap = Autopilot(VEHICLE, make_param_store(), warm_up=False)
    cmd = ap.commander
    cmd.set_sim_link(True)
    st = VehicleState(0.0, np.array([0.0, 0.0, -3.0]), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    ap.hil_sensor(0, st, 0.0)
    assert cmd.arm(0.0, 0.0, st).accepted and cmd.takeoff(0.0, st, 2.0).accepted
    cmd.pop_events()
    ap.on_battery(_report(0.5), 0.0)
    assert ap.battery.remaining == 0.5 and cmd.state is FlightState.TAKEOFF and not cmd.pop_events()
    ap.on_battery(_report(0.06), 0.0)
    texts = [t for _, t in cmd.pop_events()]
    assert cmd.state is FlightState.LAND
    assert texts[0].startswith("failsafe: battery critical") and "failsafe: battery: landing" in texts
    assert ap.fresh_battery() is ap.battery
    ap.now_s += 5.5  # no report for longer than BATTERY_STALE_S: no battery to report any more
    assert ap.fresh_battery() is None and ap.battery is not None
