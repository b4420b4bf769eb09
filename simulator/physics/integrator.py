"""The plant's compiled core: eq. (1) with all forces, fixed-step RK4, drift correction, ground.

One call of :func:`step` advances ``n`` steps of ``params[P_DT]`` over the flat arrays declared
in ``simulator.physics.layout``; :func:`evaluate_outputs` reports the telemetry quantities of
the current state. Both are the only entry points ``Plant`` uses, so a physics step costs one
compiled call, not one Python call per force.

Per step (commands held constant over it, zero-order hold):

1. actuator wrench (f, tau) at the RK4 stage times t, t + dt/2, t + dt: eq. (7) with the exact
   rotor lag and each rotor's thrust multiplier (failures; ``motors``), or the commanded ideal
   wrench;
2. contact modes, decided at the start of the step and held over its stages: tether engaged
   (on the sphere, ``tether``); resting on the ground (the free acceleration does
   not lift the vehicle: hold it, ``ground``); else classic RK4 on [x, v, q, omega] with the
   derivative below;
3. renormalise q (``rigid_body``), tether catch (``tether``), ground touch-down (``ground``);
4. rotor speeds to the end of the step, step counter + 1.

Derivative, eq. (1): ``m v' = m g e3 - f R e3 + f_a + F_t``, with f_a from eq. (4) on airspeed
(``aerodynamics``) and F_t from the selected tether model, which sees all the other forces.
"""

from __future__ import annotations

import math

import numpy as np

from simulator.physics.aerodynamics import drag_force, rotational_damping
from simulator.physics.ground import hold_on_ground, resolve_ground_contact, stays_on_ground
from simulator.physics.layout import (
    ACTUATOR_MOTORS,
    N_RIGID,
    O_ACCEL,
    O_SPECIFIC_FORCE,
    O_TAUT,
    O_TENSION,
    O_THRUST,
    O_TORQUE,
    P_ACTUATOR,
    P_DT,
    P_GRAVITY,
    P_MASS,
    P_MOTOR_TAU,
    P_WRENCH_CMD,
    S_OMEGA,
    S_ON_GROUND,
    S_POS,
    S_QUAT,
    S_STEPS,
    S_VEL,
    STATUS_NOT_FINITE,
    STATUS_OK,
)
from simulator.physics.motors import advance_rotor_speeds, lag_decay, rotor_momentum, rotor_wrench
from simulator.physics.rigid_body import (
    angular_acceleration,
    body_z_axis_ned,
    normalised_quaternion,
    quaternion_derivative,
    rotate_ned_to_body,
)
from simulator.physics.tether import catch_on_sphere, tether_engaged, tether_force
from sitl_common.jit import njit


@njit
def derivative(y, f, tx, ty, tz, h_z, tether_on, params, dy):
    """Eq. (1): writes dy = d/dt [x, v, q, omega] for the rigid-body block y (N_RIGID entries).

    f: thrust [N] along -z body; (tx, ty, tz): torque, body FRD [N m]; h_z: the rotors' angular
    momentum along body z [N m s] (``motors.rotor_momentum``; 0 without rotor inertia); tether_on: the
    constraint rope is engaged over this step (decided at its start, see ``tether``). Adds the
    rotational aerodynamic damping ``-diag(c) omega`` (``aerodynamics.rotational_damping``) and the
    rotors' gyroscopic torque ``-omega x h_z e3`` at y's omega.
    Returns (tether tension [N], taut 1.0/0.0) at y.
    """
    px = y[S_POS + 0]
    py = y[S_POS + 1]
    pz = y[S_POS + 2]
    vx = y[S_VEL + 0]
    vy = y[S_VEL + 1]
    vz = y[S_VEL + 2]
    wx = y[S_OMEGA + 0]
    wy = y[S_OMEGA + 1]
    wz = y[S_OMEGA + 2]
    # R from the normalised stage quaternion: forces never see a non-orthonormal R.
    qw, qx, qy, qz = normalised_quaternion(y[S_QUAT + 0], y[S_QUAT + 1], y[S_QUAT + 2], y[S_QUAT + 3])
    m = params[P_MASS]

    # gravity + thrust, the bracket of eq. (6): m g e3 - f R e3
    bx, by, bz = body_z_axis_ned(qw, qx, qy, qz)
    gx = -f * bx
    gy = -f * by
    gz = m * params[P_GRAVITY] - f * bz
    # + drag, eq. (4)
    ax, ay, az = drag_force(vx, vy, vz, params)
    fx = gx + ax
    fy = gy + ay
    fz = gz + az
    # + tether, eq. (5)-(6) or the constraint model, which needs all of the above
    tfx, tfy, tfz, tension, taut = tether_force(px, py, pz, vx, vy, vz, fx, fy, fz, gx, gy, gz, tether_on, params)

    dy[S_POS + 0] = vx
    dy[S_POS + 1] = vy
    dy[S_POS + 2] = vz
    dy[S_VEL + 0] = (fx + tfx) / m
    dy[S_VEL + 1] = (fy + tfy) / m
    dy[S_VEL + 2] = (fz + tfz) / m
    # q' is linear in q: the raw stage quaternion keeps RK4 consistent (norm fixed after the step)
    dqw, dqx, dqy, dqz = quaternion_derivative(y[S_QUAT + 0], y[S_QUAT + 1], y[S_QUAT + 2], y[S_QUAT + 3], wx, wy, wz)
    dy[S_QUAT + 0] = dqw
    dy[S_QUAT + 1] = dqx
    dy[S_QUAT + 2] = dqy
    dy[S_QUAT + 3] = dqz
    dtx, dty, dtz = rotational_damping(wx, wy, wz, params)
    dwx, dwy, dwz = angular_acceleration(wx, wy, wz, tx + dtx - wy * h_z, ty + dty + wx * h_z, tz + dtz, params)
    dy[S_OMEGA + 0] = dwx
    dy[S_OMEGA + 1] = dwy
    dy[S_OMEGA + 2] = dwz
    return tension, taut


@njit
def actuator_wrench(effectiveness, state, params, decay):
    """(f, tau_x, tau_y, tau_z) applied ``decay`` into the hold interval (rotors or ideal)."""
    if params[P_ACTUATOR] == ACTUATOR_MOTORS:
        return rotor_wrench(effectiveness, state, params, decay)
    return params[P_WRENCH_CMD + 0], params[P_WRENCH_CMD + 1], params[P_WRENCH_CMD + 2], params[P_WRENCH_CMD + 3]


@njit
def rotor_terms(effectiveness, state, params, decay):
    """(h_z, r_z) of ``motors.rotor_momentum`` while the rotors act, else (0, 0)."""
    if params[P_ACTUATOR] == ACTUATOR_MOTORS:
        return rotor_momentum(effectiveness, state, params, decay)
    return 0.0, 0.0


@njit
def renormalise_attitude(state):
    qw, qx, qy, qz = normalised_quaternion(state[S_QUAT + 0], state[S_QUAT + 1], state[S_QUAT + 2], state[S_QUAT + 3])
    state[S_QUAT + 0] = qw
    state[S_QUAT + 1] = qx
    state[S_QUAT + 2] = qy
    state[S_QUAT + 3] = qz


@njit
def step(state, params, effectiveness, n_steps):
    """Advance ``state`` (in place) by ``n_steps`` RK4 steps of params[P_DT] seconds.

    Returns STATUS_OK, or STATUS_NOT_FINITE when the rigid-body state stopped being finite
    (the steps are still taken; the caller reports it).
    """
    dt = params[P_DT]
    half = 0.5 * dt
    tau_motor = params[P_MOTOR_TAU]
    # lag decay factors at the stage times 0, dt/2, dt (all 0 for ideal rotors: speed = command)
    decay_start = lag_decay(0.0, tau_motor)
    decay_half = lag_decay(half, tau_motor)
    decay_end = lag_decay(dt, tau_motor)
    k1 = np.empty(N_RIGID)
    k2 = np.empty(N_RIGID)
    k3 = np.empty(N_RIGID)
    k4 = np.empty(N_RIGID)
    y = np.empty(N_RIGID)
    for _ in range(n_steps):
        f0, tx0, ty0, tz0 = actuator_wrench(effectiveness, state, params, decay_start)
        fh, txh, tyh, tzh = actuator_wrench(effectiveness, state, params, decay_half)
        f1, tx1, ty1, tz1 = actuator_wrench(effectiveness, state, params, decay_end)
        h0, r0 = rotor_terms(effectiveness, state, params, decay_start)
        hh, rh = rotor_terms(effectiveness, state, params, decay_half)
        h1, r1 = rotor_terms(effectiveness, state, params, decay_end)
        tz0 += r0
        tzh += rh
        tz1 += r1

        # contact modes (rope taut, resting on ground) are decided here and held over the stages
        tether_on = tether_engaged(state[S_POS + 0], state[S_POS + 1], state[S_POS + 2], params)
        derivative(state, f0, tx0, ty0, tz0, h0, tether_on, params, k1)
        if stays_on_ground(state, params, k1[S_VEL + 2]):
            hold_on_ground(state, params)
        else:
            state[S_ON_GROUND] = 0.0
            for i in range(N_RIGID):
                y[i] = state[i] + half * k1[i]
            derivative(y, fh, txh, tyh, tzh, hh, tether_on, params, k2)
            for i in range(N_RIGID):
                y[i] = state[i] + half * k2[i]
            derivative(y, fh, txh, tyh, tzh, hh, tether_on, params, k3)
            for i in range(N_RIGID):
                y[i] = state[i] + dt * k3[i]
            derivative(y, f1, tx1, ty1, tz1, h1, tether_on, params, k4)
            for i in range(N_RIGID):
                state[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            renormalise_attitude(state)
            catch_on_sphere(state, params)
            resolve_ground_contact(state, params)
        advance_rotor_speeds(state, params, decay_end)
        state[S_STEPS] += 1.0

    for i in range(N_RIGID):
        if not math.isfinite(state[i]):
            return STATUS_NOT_FINITE
    return STATUS_OK


@njit
def evaluate_outputs(state, params, effectiveness, out):
    """Telemetry at the current state and stored rotor speeds, written into ``out`` (O_* layout).

    Acceleration is zero while the vehicle is held on the ground, so the specific force
    R^T (a - g e3) is then the ground reaction an IMU would measure.
    """
    f, tx, ty, tz = actuator_wrench(effectiveness, state, params, 1.0)  # decay 1: stored speeds
    h_z, r_z = rotor_terms(effectiveness, state, params, 1.0)
    tz += r_z
    dy = np.empty(N_RIGID)
    tether_on = tether_engaged(state[S_POS + 0], state[S_POS + 1], state[S_POS + 2], params)
    tension, taut = derivative(state, f, tx, ty, tz, h_z, tether_on, params, dy)
    ax = dy[S_VEL + 0]
    ay = dy[S_VEL + 1]
    az = dy[S_VEL + 2]
    if stays_on_ground(state, params, az):
        ax = 0.0
        ay = 0.0
        az = 0.0
    qw, qx, qy, qz = normalised_quaternion(state[S_QUAT + 0], state[S_QUAT + 1], state[S_QUAT + 2], state[S_QUAT + 3])
    sx, sy, sz = rotate_ned_to_body(qw, qx, qy, qz, ax, ay, az - params[P_GRAVITY])
    out[O_SPECIFIC_FORCE + 0] = sx
    out[O_SPECIFIC_FORCE + 1] = sy
    out[O_SPECIFIC_FORCE + 2] = sz
    out[O_ACCEL + 0] = ax
    out[O_ACCEL + 1] = ay
    out[O_ACCEL + 2] = az
    out[O_THRUST] = f
    out[O_TORQUE + 0] = tx
    out[O_TORQUE + 1] = ty
    out[O_TORQUE + 2] = tz
    out[O_TENSION] = tension
    out[O_TAUT] = taut
