"""Optional flat ground at z_ned = z_ground (NED: above ground is z < z_ground).

The model is a sticky, perfectly inelastic contact of the centre of mass with the plane (no
legs, no tipping, no bounce, infinite friction). It is meant to give sessions a place to sit
before take-off and after landing, not to study landing dynamics:

- touch-down: when a step ends with z > z_ground, z is clamped to z_ground and velocity and
  angular velocity are zeroed (the vehicle lands and stops, whatever its horizontal speed);
  the vehicle is then *on ground*.
- resting: at the start of every step on ground the free acceleration a (all forces except the
  ground reaction) is evaluated; while a_z >= 0 (net force pushes into the plane) the vehicle is
  held: position and attitude fixed, v = 0, omega = 0, no sliding or spinning however the net
  force is inclined or the torque commanded. Its acceleration is zero, so the IMU reads the
  ground reaction, R^T (-g e3).
- lift-off: as soon as a_z < 0 (e.g. thrust above weight when level) the step is integrated
  normally and the vehicle is airborne.
"""

from __future__ import annotations

from simulator.physics.layout import (
    P_GROUND_ENABLED,
    P_GROUND_Z,
    S_OMEGA,
    S_ON_GROUND,
    S_POS,
    S_VEL,
)
from sitl_common.jit import njit


@njit
def hold_on_ground(state, params):
    """Pin the vehicle to the plane: z = z_ground, v = 0, omega = 0, on-ground flag set."""
    state[S_POS + 2] = params[P_GROUND_Z]
    for i in range(3):
        state[S_VEL + i] = 0.0
        state[S_OMEGA + i] = 0.0
    state[S_ON_GROUND] = 1.0


@njit
def stays_on_ground(state, params, free_accel_z):
    """True when the vehicle rests on the ground and the net free force does not lift it."""
    return params[P_GROUND_ENABLED] != 0.0 and state[S_ON_GROUND] != 0.0 and free_accel_z >= 0.0


@njit
def resolve_ground_contact(state, params):
    """After a step: land (clamp and stop) when below the plane, else mark airborne."""
    if params[P_GROUND_ENABLED] != 0.0 and state[S_POS + 2] > params[P_GROUND_Z]:
        hold_on_ground(state, params)
    else:
        state[S_ON_GROUND] = 0.0
