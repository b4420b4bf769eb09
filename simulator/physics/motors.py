"""Rotors: speed limits, first-order lag, and the body wrench of eq. (7).

Commands are clipped to [min, max] rotor speed (``VehicleConfig.motor``) before they reach the
kernel. Each rotor speed follows a first-order lag ``w' = (c - w) / tau`` towards its clipped
command c. The command is held over a step (zero-order hold), so the lag is solved exactly:
``w(t0 + h) = c + (w(t0) - c) exp(-h / tau)`` at every RK4 stage time. That is exact for any
tau (no stiffness limit when tau < dt) and gives exactly 63.2 % of a step after tau.
tau = 0 means ideal rotors: the speed equals the clipped command.

The wrench is eq. (7), ``[f, tau_x, tau_y, tau_z] = B [k_1 w_1^2 ... k_n w_n^2]``, with B from
``sitl_common.airframe.Airframe.effectiveness()`` (the one place the geometry is declared) and
k_i the rotor's thrust multiplier (1 healthy; a failed rotor, ``SIM_ENGINE_FAIL`` /
``SIM_ENGINE_MUL`` or MAV_CMD_INJECT_FAILURE, makes k_i times its thrust and drag torque: a
damaged or stopped propeller at the commanded speed). k_i = 1 multiplies exactly, so healthy
rotors give the same numbers as before the multipliers existed.
Centre-of-mass offset ``r_c`` (``layout.P_COM_OFS``, body FRD, from the rotors' geometric
centre, the point eq. (7)'s arms are measured from): the rotor forces ``-T_i e3`` act at ``p_i``,
so about the centre of mass the torque is ``sum (p_i - r_c) x (-T_i e3) = tau_(7) + f (r_c x e3)
= tau_(7) + f [r_y, -r_x, 0]`` (a forward CoM, ``r_x > 0``, pitches the nose down). ``r_z``
makes no torque (the thrusts are parallel to e3). The rotors' drag torques are free moments,
unchanged; the inertia stays the vehicle file's, about the centre of mass. A zero offset adds
exactly zero.
f >= 0 always: real rotors cannot push (see the ideal-wrench actuator in ``plant`` for the
idealised alternative).

Rotor inertia I_P (``layout.P_ROTOR_INERTIA``, ``SIM_ROTOR_J``; 0 = off, the default, and
then nothing below is evaluated). Rotor i spins about ``a_i = -s_i e3`` (s_i = +1 counter-clockwise
seen from above, the sign of eq. (7)'s yaw row), so the rotors' angular momentum relative to the
body is ``h = h_z e3`` with ``h_z = -I_P sum s_i w_i``. Two torques follow (Mueller & D'Andrea,
ICRA 2014, eq. (3); Sun et al., T-RO 2021, eq. (2)):

- gyroscopic: ``-omega x h = (-omega_y h_z, omega_x h_z, 0)``, added by the integrator's
  derivative at each stage's omega (``rotor_momentum`` returns h_z);
- reaction: the motor torque that accelerates rotor i, ``I_P w_i'``, pushes the body the other
  way: ``+s_i I_P w_i' e3``, with ``w_i' = (c_i - w_i) / tau`` from the first-order lag (ideal
  rotors, tau = 0, change speed in no time: no finite reaction torque is modelled then).

A lost propeller (multiplier 0) carries no inertia either: its terms are left out.
"""

from __future__ import annotations

import math

import numpy as np

from simulator.physics.layout import P_COM_OFS, P_MOTOR_CMD, P_MOTOR_MUL, P_MOTOR_TAU, P_ROTOR_INERTIA, S_MOTOR
from sitl_common.jit import njit


@njit
def lag_decay(h_s, time_constant_s):
    """exp(-h/tau): the fraction of the speed error left after h seconds (0 for ideal rotors)."""
    if time_constant_s <= 0.0:
        return 0.0
    return math.exp(-h_s / time_constant_s)


@njit
def lagged_speed(speed0_rad_s, command_rad_s, decay):
    """Rotor speed after a hold interval whose lag decay factor is ``decay``."""
    return command_rad_s + (speed0_rad_s - command_rad_s) * decay


@njit
def rotor_wrench(effectiveness, state, params, decay):
    """Eq. (7) at the rotor speeds reached ``decay`` into the current hold interval.

    Speeds start at ``state[S_MOTOR:]`` and move towards ``params[P_MOTOR_CMD:]``; each
    rotor's w^2 is scaled by its thrust multiplier (``layout.P_MOTOR_MUL``); the torque is taken
    about the centre of mass (``layout.P_COM_OFS``).
    Returns (f [N], tau_x, tau_y, tau_z [N m], body FRD).
    """
    f = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    for i in range(effectiveness.shape[1]):
        w = lagged_speed(state[S_MOTOR + i], params[P_MOTOR_CMD + i], decay)
        w2 = w * w * params[P_MOTOR_MUL + i]
        f += effectiveness[0, i] * w2
        tx += effectiveness[1, i] * w2
        ty += effectiveness[2, i] * w2
        tz += effectiveness[3, i] * w2
    # about the centre of mass, r_c from the geometric centre (module docstring)
    tx += f * params[P_COM_OFS + 1]
    ty -= f * params[P_COM_OFS]
    return f, tx, ty, tz


@njit
def rotor_momentum(effectiveness, state, params, decay):
    """The rotors' angular momentum and reaction torque ``decay`` into the hold interval.

    Returns (h_z [N m s], the rotors' angular momentum relative to the body along body z;
    r_z [N m], the reaction torque of their angular accelerations on the body, body z). Both 0
    when ``params[P_ROTOR_INERTIA]`` is 0 (module docstring).
    """
    inertia = params[P_ROTOR_INERTIA]
    if inertia == 0.0:
        return 0.0, 0.0
    tau = params[P_MOTOR_TAU]
    h_z = 0.0
    r_z = 0.0
    for i in range(effectiveness.shape[1]):
        if params[P_MOTOR_MUL + i] == 0.0:
            continue  # a lost propeller: no inertia left
        spin = 1.0 if effectiveness[3, i] > 0.0 else -1.0
        command = params[P_MOTOR_CMD + i]
        w = lagged_speed(state[S_MOTOR + i], command, decay)
        h_z -= spin * inertia * w
        if tau > 0.0:
            r_z += spin * inertia * (command - w) / tau
    return h_z, r_z


@njit
def advance_rotor_speeds(state, params, decay):
    """Move the stored rotor speeds to the end of the hold interval (in place)."""
    n = state.shape[0] - S_MOTOR
    for i in range(n):
        state[S_MOTOR + i] = lagged_speed(state[S_MOTOR + i], params[P_MOTOR_CMD + i], decay)


def clip_speed_commands(speeds_rad_s, n_motors: int, min_rad_s: float, max_rad_s: float) -> list:
    """Validate and clip rotor speed commands [rad/s] (Python side, not a kernel).

    Returns the clipped commands as a list of n_motors floats (written into the parameter
    array by the caller). Plain floats: this runs once per exchange, and numpy's clip and
    isfinite cost more than the whole RK4 step on four values.
    Raises ValueError naming the problem for a wrong length or a non-finite entry.
    """
    if isinstance(speeds_rad_s, (list, tuple)):
        try:
            cmd = [float(v) for v in speeds_rad_s]
        except (TypeError, ValueError):  # nested or non-numeric: let numpy name the problem
            cmd = None
    else:
        cmd = None
    if cmd is None:
        cmd = np.asarray(speeds_rad_s, dtype=np.float64).reshape(-1).tolist()
    if len(cmd) != n_motors:
        raise ValueError(f"motor speed command needs {n_motors} entries, got {len(cmd)}")
    total = sum(cmd)
    if total - total != 0.0 and not all(map(math.isfinite, cmd)):  # one check; a NaN/inf fails it
        raise ValueError(f"motor speed command must be finite, got {cmd}")
    return [min_rad_s if v < min_rad_s else max_rad_s if v > max_rad_s else v for v in cmd]
