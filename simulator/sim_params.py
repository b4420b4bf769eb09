"""The simulator's own parameters (``SIM_*``): the table, initial values, and how each maps onto the Plant.

Pure: no sockets, no clocks. ``simulator.mavlink.link`` serves the table over the MAVLink parameter
protocol (component 25, every value as ``MAV_PARAM_TYPE_REAL32``); ``simulator.session`` validates
and applies changes, including the scenario's timed events, which are expressed as the same
parameter changes so that reading a parameter always tells what the physics uses.

The table order below is the MAVLink ``param_index`` order and the index that
``MAV_CMD_USER_1`` (schedule a change at simulated time T) takes as param1:

=====  ================  ========  =========================================================
index  name              unit      Plant call
=====  ================  ========  =========================================================
0      SIM_MASS          kg        ``set_mass(m)`` (inertia unchanged)
1      SIM_DRAG_MU1      N s/m     ``set_drag(mu1, mu2)`` (eq. (4))
2      SIM_DRAG_MU2      N s2/m2   ``set_drag(mu1, mu2)``
3      SIM_TETHER        -         ``set_tether(model, length)``: 0 off, 1 constraint, 2 paper (eq. 6)
4      SIM_TETHER_LEN    m         ``set_tether(model, length)``
5-7    SIM_WIND_N/E/D    m/s       ``set_wind([n, e, d])`` (NED)
8      SIM_SPEED         x         none: the loop's real-time factor cap, 0 = as fast as possible
9      SIM_GROUND        -         ``set_ground(bool, 0.0)`` (ground plane at z_ned = 0)
10     SIM_BAT_ENABLE    -         none: the simulated battery (``physics.battery``) on / off
11     SIM_BAT_CAP_AH    Ah        none: its capacity (the state of charge, a fraction, stays)
12     SIM_BAT_CELLS     -         none: its cells in series (4.2 V full, 3.5 V empty each)
13     SIM_BAT_START     -         none: its state of charge at the start (0..1); set later: a
                                   battery at that charge from then on
14-32  SIM_GYR_* .. SIM_SENS_SEED  the sensors (``simulator.sensors.params``: IMU, compass,
                                   barometer, GPS; ideal by default): none, they never act on
                                   the plant
33     SIM_WIND_TURB     m/s       none here: ``simulator.disturbances`` (Dryden intensity)
34     SIM_WIND_TURB_L   m         Dryden length scale
35     SIM_WIND_SEED     -         turbulence seed
36     SIM_ENGINE_FAIL   -         ``set_thrust_multipliers``: failed motors, bitmask (bit 0 = 1)
37     SIM_ENGINE_MUL    -         their thrust multiplier 0..1 (0 = off)
38-40  SIM_COM_OFS_X/Y/Z m         ``set_com_offset([x, y, z])``: centre of mass from the rotors'
                                   geometric centre, body FRD (the controllers are not told)
41-42  SIM_ROT_DAMP_XY/Z N m s/rad ``set_rotational_damping([xy, xy, z])`` (0 = off)
43     SIM_ROTOR_J       kg m2     ``set_rotor_inertia(I_P)``: gyroscopic, reaction torques (0 = off)
44     SIM_MOTOR_TAU     s         ``set_motor_time_constant(tau)`` (initially the vehicle file's)
=====  ================  ========  =========================================================

The battery never changes the physics (thrust does not depend on its voltage); the simulator
reports it to the autopilot as BATTERY_STATUS at ``BATTERY_REPORT_HZ`` of simulated time.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import replace

from simulator.disturbances import DISTURBANCE_PARAMS
from simulator.sensors.params import SENSOR_PARAM_NAMES, SENSOR_PARAMS
from sitl_common.params import ParamError, ParamSpec, ParamStore

TETHER_MODELS = {0: "off", 1: "constraint", 2: "paper"}
TETHER_CODES = {model: code for code, model in TETHER_MODELS.items()}

SIM_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SIM_MASS", 4.0, 0.01, 1000.0, "kg", "True vehicle mass in the physics (the autopilot is not told)."),
    ParamSpec("SIM_DRAG_MU1", 0.0, 0.0, 1000.0, "N s/m", "Linear drag coefficient mu1 of eq. (4)."),
    ParamSpec("SIM_DRAG_MU2", 0.0, 0.0, 1000.0, "N s^2/m^2", "Quadratic drag coefficient mu2 of eq. (4)."),
    ParamSpec("SIM_TETHER", 0, 0, 2, "", "Tether model.", type="int", values=dict(TETHER_MODELS)),
    ParamSpec("SIM_TETHER_LEN", 2.0, 0.01, 10000.0, "m", "Tether length l_t."),
    ParamSpec("SIM_WIND_N", 0.0, -100.0, 100.0, "m/s", "Wind velocity, north component."),
    ParamSpec("SIM_WIND_E", 0.0, -100.0, 100.0, "m/s", "Wind velocity, east component."),
    ParamSpec("SIM_WIND_D", 0.0, -100.0, 100.0, "m/s", "Wind velocity, down component."),
    ParamSpec("SIM_SPEED", 0.0, 0.0, 10000.0, "", "Cap on simulated/real time; 0 = as fast as possible."),
    ParamSpec("SIM_GROUND", 1, 0, 1, "", "Ground plane at z_ned = 0.", type="int", values={0: "off", 1: "on"}),
    ParamSpec(
        "SIM_BAT_ENABLE",
        1,
        0,
        1,
        "",
        "Simulated battery, drained by the rotors' power and reported as BATTERY_STATUS; it never changes the physics.",
        type="int",
        values={0: "off", 1: "on"},
    ),
    ParamSpec("SIM_BAT_CAP_AH", 10.0, 0.001, 1000.0, "Ah", "Simulated battery capacity."),
    ParamSpec(
        "SIM_BAT_CELLS", 6, 1, 14, "", "Simulated battery cells in series (4.2 V full, 3.5 V empty).", type="int"
    ),
    ParamSpec(
        "SIM_BAT_START",
        1.0,
        0.0,
        1.0,
        "",
        "Simulated battery state of charge at the start (fraction); a change later is a battery at that charge.",
    ),
    *SENSOR_PARAMS,
) + DISTURBANCE_PARAMS  # turbulence and failed motors (simulator.disturbances)
# after everything else, so that the MAVLink indices above stay as they were
COM_NAMES = ("SIM_COM_OFS_X", "SIM_COM_OFS_Y", "SIM_COM_OFS_Z")
SIM_PARAMS += tuple(
    ParamSpec(name, 0.0, -0.3, 0.3, "m", f"Centre-of-mass offset from the rotors' geometric centre, body {axis} (FRD).")
    for name, axis in zip(COM_NAMES, "xyz")
)
# Rotor-loss physics (issue 20), each 0 = off by default so that every older run is unchanged;
# the values docs/rotor-loss.md derives for the paper's vehicle are in its scenarios.
ROTOR_PHYSICS_NAMES = ("SIM_ROT_DAMP_XY", "SIM_ROT_DAMP_Z", "SIM_ROTOR_J", "SIM_MOTOR_TAU")
SIM_PARAMS += (
    ParamSpec("SIM_ROT_DAMP_XY", 0.0, 0.0, 10.0, "N m s/rad", "Rotational aerodynamic damping about body x and y."),
    ParamSpec("SIM_ROT_DAMP_Z", 0.0, 0.0, 10.0, "N m s/rad", "Rotational aerodynamic damping about body z (yaw)."),
    ParamSpec("SIM_ROTOR_J", 0.0, 0.0, 0.1, "kg m^2", "Each rotor's inertia: gyroscopic, reaction torques."),
    ParamSpec("SIM_MOTOR_TAU", 0.0, 0.0, 1.0, "s", "Rotor first-order lag time constant (0 = ideal rotors)."),
)
BATTERY_NAMES = ("SIM_BAT_ENABLE", "SIM_BAT_CAP_AH", "SIM_BAT_CELLS", "SIM_BAT_START")
BATTERY_REPORT_HZ = 2.0  # BATTERY_STATUS to the autopilot per simulated second
SIM_PARAM_NAMES: tuple[str, ...] = tuple(s.name for s in SIM_PARAMS)
# Scenario events that are not parameter changes, scheduled beside them (``Session.schedule``):
# a failure as MAV_CMD_INJECT_FAILURE (value (unit, type, instance)) and a gust (value a
# ``simulator.physics.turbulence.Gust`` whose t0_s is replaced by the event's time).
FAILURE_EVENT = "@failure"
GUST_EVENT = "@gust"


def initial_values(vehicle, scenario=None, speed: float = 0.0) -> dict[str, float]:
    """SIM_* values for a run: the vehicle's mass and tether length, the scenario's environment
    (:func:`scenario_values`).

    Without a scenario: no drag, no tether, no wind, ground on. ``speed`` 0 = as fast as possible.
    """
    values = {
        "SIM_MASS": vehicle.mass_kg,
        "SIM_TETHER_LEN": vehicle.tether_length_m,
        "SIM_SPEED": speed,
        "SIM_BAT_ENABLE": 1,
        "SIM_BAT_CAP_AH": 10.0,
        "SIM_BAT_CELLS": 6,
        "SIM_BAT_START": 1.0,
        **{spec.name: spec.default for spec in SENSOR_PARAMS},
        # the rotor-loss physics: off, the vehicle's motor lag (scenario events set them, issue 20)
        "SIM_ROT_DAMP_XY": 0.0,
        "SIM_ROT_DAMP_Z": 0.0,
        "SIM_ROTOR_J": 0.0,
        "SIM_MOTOR_TAU": vehicle.motor.time_constant_s,
        **scenario_values(scenario),
    }
    return values


def scenario_values(scenario=None) -> dict[str, float]:
    """The SIM_* values of a scenario's environment: THE scenario -> SIM_* mapping, used by the
    simulator at a run's start and by a ground tool that sets an attached simulator over MAVLink.

    Every environment parameter gets a value (drag, tether, wind, ground, centre of mass,
    turbulence: the scenario's, or none), so that setting them all leaves nothing of an earlier
    run; the sensors only as the scenario's ``sensors:`` give them; the tether's length only with a
    tether (else the vehicle's stays). Without a scenario: no drag, tether, wind or turbulence, ground on.
    """
    values: dict[str, float] = {
        "SIM_DRAG_MU1": 0.0,
        "SIM_DRAG_MU2": 0.0,
        "SIM_TETHER": 0,
        "SIM_WIND_N": 0.0,
        "SIM_WIND_E": 0.0,
        "SIM_WIND_D": 0.0,
        "SIM_GROUND": 1,
        **dict.fromkeys(COM_NAMES, 0.0),
        "SIM_WIND_TURB": 0.0,
    }
    if scenario is None:
        return values
    env = scenario.environment
    if env.drag is not None:
        values["SIM_DRAG_MU1"], values["SIM_DRAG_MU2"] = env.drag
    if env.tether is not None:
        values["SIM_TETHER"] = TETHER_CODES[env.tether.model]
        values["SIM_TETHER_LEN"] = env.tether.length_m
    values["SIM_WIND_N"], values["SIM_WIND_E"], values["SIM_WIND_D"] = (float(w) for w in env.wind_ned_m_s)
    values["SIM_GROUND"] = 1 if env.ground else 0
    values.update(getattr(scenario, "sensors", ()))  # (SIM_* name, value) pairs
    com = getattr(env, "com_offset_frd_m", None)
    if com is not None:
        values.update(zip(COM_NAMES, (float(c) for c in com)))
    turb = getattr(env, "turbulence", None)
    if turb is not None:
        values["SIM_WIND_TURB"], values["SIM_WIND_TURB_L"] = turb.intensity_m_s, turb.length_scale_m
        values["SIM_WIND_SEED"] = turb.seed
    return values


def make_store(values: dict[str, float]) -> ParamStore:
    """A ParamStore over SIM_PARAMS whose defaults are ``values``; ParamError names a bad one."""
    specs = []
    for spec in SIM_PARAMS:
        v = spec.validate(values.get(spec.name, spec.default))
        # The run's starting value is the default a ground station shows and resets to; the
        # static default in SIM_PARAMS only has to lie within [min, max].
        specs.append(replace(spec, default=v))
    return ParamStore(specs)


def event_changes(event) -> list[tuple[str, float]]:
    """A scenario Event as (SIM_* name, value) pairs, in table order."""
    changes: list[tuple[str, float]] = []
    if event.mass_kg is not None:
        changes.append(("SIM_MASS", event.mass_kg))
    if event.drag is not None:
        changes += [("SIM_DRAG_MU1", event.drag[0]), ("SIM_DRAG_MU2", event.drag[1])]
    if event.tether is not None:
        if event.tether == "off":
            changes.append(("SIM_TETHER", 0))
        else:
            changes += [("SIM_TETHER", TETHER_CODES[event.tether.model]), ("SIM_TETHER_LEN", event.tether.length_m)]
    if event.wind_ned_m_s is not None:
        changes += [(f"SIM_WIND_{c}", float(w)) for c, w in zip("NED", event.wind_ned_m_s)]
    changes += list(getattr(event, "set", None) or ())
    if getattr(event, "gust", None) is not None:
        changes.append((GUST_EVENT, event.gust))
    if getattr(event, "failure", None) is not None:
        changes.append((FAILURE_EVENT, event.failure))
    return changes


def scheduled_changes(scenario, t0_s: float = 0.0) -> list[tuple[float, str, object]]:
    """The scenario's events as (simulated time [s], SIM_* name or FAILURE_EVENT / GUST_EVENT,
    value), its t = 0 at ``t0_s``: the schedule the session runs and an attached tool sends."""
    return [(t0_s + ev.t_s, name, value) for ev in scenario.events for name, value in event_changes(ev)]


def apply_to_plant(plant, store: ParamStore, names: Iterable[str] = SIM_PARAM_NAMES) -> None:
    """Push the current values of ``names`` into the Plant (the Plant applies them at its next step)."""
    names = set(names)
    if "SIM_MASS" in names:
        plant.set_mass(float(store["SIM_MASS"]))
    if names & {"SIM_DRAG_MU1", "SIM_DRAG_MU2"}:
        plant.set_drag(float(store["SIM_DRAG_MU1"]), float(store["SIM_DRAG_MU2"]))
    if names & {"SIM_TETHER", "SIM_TETHER_LEN"}:
        plant.set_tether(TETHER_MODELS[int(store["SIM_TETHER"])], float(store["SIM_TETHER_LEN"]))
    if names & {"SIM_WIND_N", "SIM_WIND_E", "SIM_WIND_D"}:
        plant.set_wind([float(store["SIM_WIND_N"]), float(store["SIM_WIND_E"]), float(store["SIM_WIND_D"])])
    if "SIM_GROUND" in names:
        plant.set_ground(bool(store["SIM_GROUND"]), 0.0)
    if names & set(COM_NAMES):
        plant.set_com_offset([float(store[n]) for n in COM_NAMES])
    if names & {"SIM_ROT_DAMP_XY", "SIM_ROT_DAMP_Z"}:
        xy = float(store["SIM_ROT_DAMP_XY"])
        plant.set_rotational_damping([xy, xy, float(store["SIM_ROT_DAMP_Z"])])
    if "SIM_ROTOR_J" in names:
        plant.set_rotor_inertia(float(store["SIM_ROTOR_J"]))
    if "SIM_MOTOR_TAU" in names:
        plant.set_motor_time_constant(float(store["SIM_MOTOR_TAU"]))


def speed_factor(store: ParamStore) -> float:
    """SIM_SPEED as a real-time factor cap; math.inf for 0 (as fast as possible)."""
    s = float(store["SIM_SPEED"])
    return math.inf if s <= 0.0 else s


__all__ = [
    "ParamError",
    "SIM_PARAMS",
    "SIM_PARAM_NAMES",
    "TETHER_MODELS",
    "TETHER_CODES",
    "initial_values",
    "scenario_values",
    "scheduled_changes",
    "make_store",
    "event_changes",
    "apply_to_plant",
    "speed_factor",
    "BATTERY_NAMES",
    "BATTERY_REPORT_HZ",
    "SENSOR_PARAM_NAMES",
    "FAILURE_EVENT",
    "GUST_EVENT",
    "COM_NAMES",
]
