"""Attitude and rate offboard on the vehicle's side: a decoded target
(:class:`AttitudeSetpoint`; SET_ATTITUDE_TARGET is decoded by :mod:`autopilot.mavlink.attitude_target`)
-> the inner loop's target. Pure: no sockets, no clocks.

Thrust in newtons: PX4 flies the normalised thrust open loop, with hover near MPC_THR_HOVER on a
tuned vehicle. Here the same number is mapped linearly so that ``MPC_THR_HOVER`` lifts the
controller's assumed weight: ``f = thrust / MPC_THR_HOVER * CTRL_MASS * g``, then allocation clips
it to what the rotors give (a choice: the issue and PX4 leave the scale to the vehicle). The
default 0.6 is where PX4's simulated multicopters hover and what MAVSDK's offboard_attitude
example calls "Hover at 60% thrust" (PX4's own MPC_THR_HOVER default is 0.5; with it that example
climbed to 64 m, with 0.6 it stays within a few metres).

Entry and stream loss are those of position offboard (:mod:`autopilot.vehicle.offboard`): the
stream's freshness is kept by :meth:`OffboardInput.note_attitude`, whose source then reads
'attitude'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.laws.inner_loop import InnerTarget
from sitl_common.params import ParamSpec
from sitl_common.rotation import quat_to_rotation

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "MPC_THR_HOVER",
        0.6,
        0.1,
        0.9,
        "",
        "Attitude/rate offboard: the normalised SET_ATTITUDE_TARGET thrust that lifts CTRL_MASS (linear scale).",
    ),
)

MAX_RATE_RAD_S = 50.0  # the body rates a rate target may ask for [rad/s]


@dataclass(frozen=True)
class AttitudeSetpoint:
    """A decoded target: exactly one of ``q_wxyz`` (body FRD -> NED, unit norm) /
    ``omega_frd_rad_s`` [rad/s, FRD]; ``thrust`` in [0, 1] (normalised)."""

    q_wxyz: np.ndarray | None
    omega_frd_rad_s: np.ndarray | None
    thrust: float


def inner_target(sp: AttitudeSetpoint, hover_thrust: float, mass_kg: float, gravity_m_s2: float) -> InnerTarget:
    """The inner loop's target [N, rad/s, R] for ``sp`` (the linear thrust scale of the module
    docstring: ``hover_thrust`` lifts ``mass_kg``)."""
    thrust_n = sp.thrust / float(hover_thrust) * float(mass_kg) * float(gravity_m_s2)
    R_d = None if sp.q_wxyz is None else quat_to_rotation(sp.q_wxyz)
    return InnerTarget(R_d, sp.omega_frd_rad_s, thrust_n)
