"""The environment's tasks as scenario data (the scenario file format, docs/scenarios.md) and
their default randomisation in the sweep file's ``random:`` grammar (docs/sweeps.md): each key
is a scenario key set to the drawn value (absolute, not an offset), ``params.NAME`` an autopilot
parameter."""

from __future__ import annotations

# A mass event at t = 0 makes the true mass a key (``events[0].mass_kg``): the autopilot keeps
# assuming CTRL_MASS = 4 kg.
HOVER = {
    "name": "gym-hover",
    "duration_s": 10.0,
    "initial": {"position_ned": [0.0, 0.0, -2.0], "velocity_ned": [0.0, 0.0, 0.0]},
    "trajectory": {"type": "hold", "position_ned": [0.0, 0.0, -2.0], "yaw_rad": 0.0},
    "environment": {"ground": False, "drag": {"mu1": 0.172, "mu2": 0.0025}, "wind_ned": [0.0, 0.0, 0.0]},
    "actuator": "motors",
    "events": [{"t_s": 0.0, "mass_kg": 4.0}],
}

CIRCLE = {
    "name": "gym-circle",
    "duration_s": 20.0,
    "initial": {"position_ned": [2.0, 0.0, -2.0], "velocity_ned": [0.0, 0.0, 0.0]},
    "trajectory": {
        "type": "circle",
        "radius_m": 2.0,
        "omega_rad_s": 0.5,
        "center_ned": [0.0, 0.0, -2.0],
        "yaw_rad": 0.0,
    },
    "environment": {"ground": False, "drag": {"mu1": 0.172, "mu2": 0.0025}, "wind_ned": [0.0, 0.0, 0.0]},
    "actuator": "motors",
    "events": [{"t_s": 0.0, "mass_kg": 4.0}],
}

TASKS = {"hover": HOVER, "circle": CIRCLE}

_START_AND_AIR = {
    "initial.velocity_ned[0]": {"uniform": [-0.3, 0.3]},
    "initial.velocity_ned[1]": {"uniform": [-0.3, 0.3]},
    "environment.wind_ned[0]": {"uniform": [-2.0, 2.0]},
    "environment.wind_ned[1]": {"uniform": [-2.0, 2.0]},
    "events[0].mass_kg": {"uniform": [3.6, 4.4]},
}
# Each task's reset(seed) draws: a start within 0.5 m of x_d(0) at up to 0.3 m/s, a steady
# horizontal wind up to 2 m/s a component, a true mass of 3.6-4.4 kg.
RANDOMIZE = {
    "hover": {
        "initial.position_ned[0]": {"uniform": [-0.5, 0.5]},
        "initial.position_ned[1]": {"uniform": [-0.5, 0.5]},
        "initial.position_ned[2]": {"uniform": [-2.5, -1.5]},
        **_START_AND_AIR,
    },
    "circle": {
        "initial.position_ned[0]": {"uniform": [1.5, 2.5]},
        "initial.position_ned[1]": {"uniform": [-0.5, 0.5]},
        "initial.position_ned[2]": {"uniform": [-2.5, -1.5]},
        **_START_AND_AIR,
    },
}
