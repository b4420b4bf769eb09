"""Orbit mode (MAV_CMD_DO_ORBIT, PX4's Orbit): a horizontal circle flown by the selected
controller as a circle trajectory, so each law (``paper``, ``paper-adaptive``, ``lee``, ``pid``)
flies the orbit with its own law: the orbit's geometry here, the mode in
:mod:`autopilot.vehicle.modes.orbit` (state ORBIT, reported as PX4's POSCTL.ORBIT). Pure: no
sockets, no clocks.

The command (MAVLink common.xml; NaN = unset):

* radius [m]: its sign is the direction, > 0 clockwise seen from above (north -> east), < 0
  counter-clockwise; |r| in [:data:`MIN_RADIUS_M`, :data:`MAX_RADIUS_M`]. Unset: the current
  orbit's, else :data:`DEFAULT_RADIUS_M`.
* tangential velocity [m/s]: |v| at most MPC_XY_VEL_MAX (a negative one reverses the direction,
  as PX4's FlightTaskOrbit does); unset: the current orbit's, else :data:`DEFAULT_SPEED_M_S`. The
  speed is lowered so that the centripetal acceleration v^2 / |r| stays within MPC_ACC_HOR (said
  in a NOTICE), as PX4 limits it.
* yaw behaviour (ORBIT_YAW_BEHAVIOUR): 0 front to the centre (default, PX4's MC_ORBIT_YAW_MOD),
  1 hold the heading at the start, 2 uncontrolled (no RC here: the heading at the start is kept),
  3 front tangent to the circle, 4 RC controlled (no RC: as 1); other values DENIED.
* centre: latitude/longitude (unset: the current orbit's centre, else the vehicle's position) and
  altitude (unset: the current orbit's, else the vehicle's), within the go-to's limits (10 km
  from home, 0.5 to 1000 m above it).

The path: when the vehicle is farther than :data:`ON_CIRCLE_M` from the circle (radially or in
height), a straight leg (the navigator's limits) to the nearest point of the circle, then the
circle from there; else the circle from the vehicle's own phase. Along the circle the speed
ramps from the vehicle's tangential speed (0 after a leg) to v at :data:`RAMP_ACCEL_M_S2`,
then stays. The circle is built :data:`CHUNK_S` at a time and extended, continuously in phase and
speed, :data:`RENEW_BEFORE_S` before its end: an orbit lasts until another mode is asked for.
A new DO_ORBIT while orbiting changes the orbit from where the vehicle is (PX4: "changeable
while orbiting").

Circle kinematics (phase theta from north towards east, dir = +-1, arc length s(t)):
``x = c + |r| [cos, sin, 0]``, ``v = s' T``, ``a = s'' T - s'^2/|r| N``,
``j = -(s'^3/|r|^2) T - 3 s' s''/|r| N`` with ``N = [cos, sin, 0]``, ``T = dir [-sin, cos, 0]``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from autopilot.vehicle.legs import straight_leg
from sitl_common.rotation import yaw_of

MIN_RADIUS_M = 1.0
MAX_RADIUS_M = 1000.0
DEFAULT_RADIUS_M = 5.0
DEFAULT_SPEED_M_S = 1.0
ON_CIRCLE_M = 0.5
RAMP_ACCEL_M_S2 = 1.0
CHUNK_S = 60.0
RENEW_BEFORE_S = 10.0
SAMPLE_S = 0.02
MAX_FROM_HOME_M = 10_000.0
MIN_ALT_M, MAX_ALT_M = 0.5, 1000.0
YAW_FRONT_TO_CENTRE, YAW_HOLD_INITIAL, YAW_UNCONTROLLED, YAW_TANGENT, YAW_RC = 0, 1, 2, 3, 4


class OrbitSpec(NamedTuple):
    """An orbit: centre [m, NED], signed radius [m] (> 0 clockwise), speed [m/s] > 0, yaw behaviour,
    and the heading [rad] kept by behaviours 1, 2 and 4."""

    centre_ned_m: np.ndarray
    radius_m: float
    speed_m_s: float
    yaw_behaviour: int
    yaw_hold_rad: float


def circle_samples(spec: OrbitSpec, t0_s: float, theta0: float, speed0_m_s: float, duration_s: float):
    """Arrays (t, pos, vel, acc, jerk, yaw) of the circle from phase ``theta0`` [rad] at ``t0_s``
    with tangential speed ``speed0_m_s`` ramping to ``spec.speed_m_s`` (module docstring)."""
    r = abs(spec.radius_m)
    direction = 1.0 if spec.radius_m > 0 else -1.0
    n = max(2, int(math.ceil(duration_s / SAMPLE_S)) + 1)
    tau = np.linspace(0.0, duration_s, n)
    v1 = spec.speed_m_s
    acc_s = math.copysign(RAMP_ACCEL_M_S2, v1 - speed0_m_s)
    t_ramp = abs(v1 - speed0_m_s) / RAMP_ACCEL_M_S2
    ramp = tau < t_ramp
    sd = np.where(ramp, speed0_m_s + acc_s * tau, v1)
    sdd = np.where(ramp, acc_s, 0.0)
    s = np.where(
        ramp,
        speed0_m_s * tau + 0.5 * acc_s * tau**2,
        speed0_m_s * t_ramp + 0.5 * acc_s * t_ramp**2 + v1 * (tau - t_ramp),
    )
    theta = theta0 + direction * s / r
    cs, sn, z = np.cos(theta), np.sin(theta), np.zeros(n)
    N = np.stack([cs, sn, z], axis=1)
    T = direction * np.stack([-sn, cs, z], axis=1)
    pos = spec.centre_ned_m + r * N
    vel = sd[:, None] * T
    acc = sdd[:, None] * T - (sd**2 / r)[:, None] * N
    jerk = -(sd**3 / r**2)[:, None] * T - (3.0 * sd * sdd / r)[:, None] * N
    if spec.yaw_behaviour == YAW_FRONT_TO_CENTRE:
        yaw = theta + math.pi
    elif spec.yaw_behaviour == YAW_TANGENT:
        yaw = theta + direction * 0.5 * math.pi
    else:
        yaw = np.full(n, spec.yaw_hold_rad)
    return t0_s + tau, pos, vel, acc, jerk, np.arctan2(np.sin(yaw), np.cos(yaw))


def phase_of(spec: OrbitSpec, position_ned_m) -> float:
    """The phase [rad] of the circle point nearest ``position_ned_m`` (0 at the centre itself)."""
    d = np.asarray(position_ned_m, dtype=float)[:2] - spec.centre_ned_m[:2]
    return math.atan2(d[1], d[0]) if math.hypot(*d) > 1e-6 else 0.0


def orbit_path(spec: OrbitSpec, now_s: float, v: VehicleState, limits) -> Trajectory:
    """The orbit's path from the vehicle at ``now_s``: the approach leg if needed, then the circle."""
    theta = phase_of(spec, v.position_ned_m)
    r = abs(spec.radius_m)
    c = spec.centre_ned_m
    on_circle = np.array([c[0] + r * math.cos(theta), c[1] + r * math.sin(theta), c[2]])
    p = np.asarray(v.position_ned_m, dtype=float)
    if float(np.linalg.norm(p - on_circle)) <= ON_CIRCLE_M:
        direction = 1.0 if spec.radius_m > 0 else -1.0
        tangent = direction * np.array([-math.sin(theta), math.cos(theta), 0.0])
        speed0 = max(0.0, float(np.dot(v.velocity_ned_m_s, tangent)))
        return Trajectory.from_arrays(*circle_samples(spec, now_s, theta, min(speed0, spec.speed_m_s * 2), CHUNK_S))
    t, pos, vel, acc, jerk, yaw = circle_samples(spec, 0.0, theta, 0.0, CHUNK_S)
    leg = straight_leg(p, on_circle, limits, now_s, yaw_of(v.q_wxyz), float(yaw[0]), v.velocity_ned_m_s)
    t1 = leg.t_end_s
    cat = lambda a, b: np.concatenate([a, b[1:]])  # noqa: E731 (the circle's first sample is the leg's end)
    return Trajectory.from_arrays(
        cat(leg.t_s, t1 + t), cat(leg.position_ned_m, pos), cat(leg.velocity_ned_m_s, vel),
        cat(leg.acceleration_ned_m_s2, acc), cat(leg.jerk_ned_m_s3, jerk), cat(leg.yaw_rad, yaw),
    )  # fmt: skip
