"""The flat float64 arrays the physics kernels work on, declared once.

Three arrays cross the Python/kernel boundary (``simulator.physics.integrator``):

``state`` (length :func:`state_size`), what the integrator advances:
    ==================== ===================================================================
    ``S_POS .. +3``      x, position of the centre of mass, NED [m]
    ``S_VEL .. +3``      v, velocity, NED [m/s]
    ``S_QUAT .. +4``     q, attitude body FRD -> NED, scalar first [w, x, y, z], unit norm
    ``S_OMEGA .. +3``    omega, angular velocity, body FRD [rad/s]
    ``S_STEPS``          number of steps since the last reset (float64, exact up to 2^53)
    ``S_ON_GROUND``      1.0 while resting on the ground plane, else 0.0
    ``S_MOTOR .. +n``    rotor speeds [rad/s], paper numbering (``sitl_common.airframe``)
    ==================== ===================================================================
    The first ``N_RIGID`` entries are the rigid-body state of eq. (1) that RK4 integrates.

``params`` (length :func:`param_size`), everything the derivative needs that is not state:
    vehicle (mass, inertia and its inverse, gravity), environment (drag, wind, tether, ground),
    actuator selection and the current commands. Written by ``Plant`` between steps.

``outputs`` (length ``N_OUTPUTS``), what an evaluation of the derivative at the current state
    reports for telemetry: IMU specific force, acceleration, applied wrench, tether tension.

The rotor effectiveness matrix of eq. (7) travels separately as a (4, n) array built by
``sitl_common.airframe.Airframe.effectiveness()``.
"""

from __future__ import annotations

# --- state -----------------------------------------------------------------------------------
S_POS = 0
S_VEL = 3
S_QUAT = 6
S_OMEGA = 10
N_RIGID = 13  # rigid-body block integrated by RK4: [x, v, q, omega]
S_STEPS = 13
S_ON_GROUND = 14
S_MOTOR = 15  # n rotor speeds follow


def state_size(n_motors: int) -> int:
    return S_MOTOR + n_motors


# --- parameters ------------------------------------------------------------------------------
P_DT = 0  # step [s]
P_MASS = 1  # m [kg]
P_GRAVITY = 2  # g [m/s^2], along +z NED
P_INERTIA = 3  # J, body FRD [kg m^2], 9 entries row major
P_INERTIA_INV = 12  # J^-1, 9 entries row major
P_DRAG_MU1 = 21  # eq. (4) [N s/m]
P_DRAG_MU2 = 22  # eq. (4) [N s^2/m^2]
P_WIND = 23  # wind velocity NED [m/s], 3 entries
P_TETHER_MODEL = 26  # one of TETHER_OFF, TETHER_CONSTRAINT, TETHER_PAPER
P_TETHER_LENGTH = 27  # l_t [m]
P_TETHER_STAB = 28  # Baumgarte rate of the constraint model [1/s]
P_GROUND_ENABLED = 29  # 1.0 / 0.0
P_GROUND_Z = 30  # z of the ground plane, NED [m] (above ground is z < P_GROUND_Z)
P_ACTUATOR = 31  # one of ACTUATOR_MOTORS, ACTUATOR_IDEAL_WRENCH
P_WRENCH_CMD = 32  # ideal actuator: [f (N, along -z body), tau_x, tau_y, tau_z (N m, FRD)]
P_MOTOR_TAU = 36  # rotor lag time constant [s]; 0 = ideal
MAX_ROTORS = 16  # rotors a vehicle may have (the multiplier block below is fixed)
P_MOTOR_MUL = 37  # MAX_ROTORS rotor thrust multipliers, 0..1, 1 = healthy (failed rotors: SIM_ENGINE_*, injection)
# centre of mass relative to the rotors' geometric centre, body FRD [m], 3 entries (SIM_COM_OFS_*)
P_COM_OFS = P_MOTOR_MUL + MAX_ROTORS
# rotational aerodynamic damping, body FRD [N m s/rad], 3 entries: tau_d = -diag(c) omega (SIM_ROT_DAMP_*; 0 = off)
P_ROT_DAMP = P_COM_OFS + 3
P_ROTOR_INERTIA = P_ROT_DAMP + 3  # I_P, each rotor's inertia about its axis [kg m^2] (SIM_ROTOR_J; 0 = off)
P_MOTOR_CMD = P_ROTOR_INERTIA + 1  # n clipped rotor speed commands [rad/s] follow


def param_size(n_motors: int) -> int:
    return P_MOTOR_CMD + n_motors


# Codes stored in params (floats compare exactly for small integers).
TETHER_OFF = 0.0
TETHER_CONSTRAINT = 1.0
TETHER_PAPER = 2.0
TETHER_MODELS = {"off": TETHER_OFF, "constraint": TETHER_CONSTRAINT, "paper": TETHER_PAPER}

ACTUATOR_MOTORS = 0.0
ACTUATOR_IDEAL_WRENCH = 1.0
ACTUATORS = {"motors": ACTUATOR_MOTORS, "ideal-wrench": ACTUATOR_IDEAL_WRENCH}

# --- outputs ---------------------------------------------------------------------------------
O_SPECIFIC_FORCE = 0  # R^T (a - g e3), body FRD [m/s^2], 3 entries (what an IMU measures)
O_ACCEL = 3  # a, NED [m/s^2], 3 entries
O_THRUST = 6  # f applied [N]
O_TORQUE = 7  # tau applied, body FRD [N m], 3 entries
O_TENSION = 10  # tether force magnitude along -x/|x| [N] (paper model: may be negative)
O_TAUT = 11  # 1.0 when the tether applies a force
N_OUTPUTS = 12

# Kernel status codes.
STATUS_OK = 0
STATUS_NOT_FINITE = 1
