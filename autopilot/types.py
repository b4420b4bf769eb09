"""Records the autopilot's pure code passes around. Field names carry frame and unit.

Frames: inertial NED, body FRD; ``q_wxyz`` is the scalar-first unit quaternion of the rotation
body -> NED (MAVLink's convention), ``R`` the matching rotation matrix (v_ned = R v_frd).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np


def quat_to_rotation(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix body -> NED of a scalar-first unit quaternion (normalised here)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class VehicleState:
    """What the controller knows about the vehicle at time ``t_s`` (ground truth in SITL).

    Attributes:
        t_s: time [s] (simulated time in lockstep).
        position_ned_m: x, position of the centre of mass in NED [m], shape (3,).
        velocity_ned_m_s: v, velocity in NED [m/s], shape (3,).
        q_wxyz: attitude, body FRD -> NED, scalar first, shape (4,).
        omega_frd_rad_s: angular velocity in body FRD [rad/s], shape (3,).
    """

    t_s: float
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    q_wxyz: np.ndarray
    omega_frd_rad_s: np.ndarray
    R: np.ndarray = field(default=None, repr=False)  # derived from q_wxyz when not given

    def __post_init__(self):
        if self.R is None:
            object.__setattr__(self, "R", quat_to_rotation(self.q_wxyz))


class OutputKind(str, Enum):
    """What the autopilot drives: rotor speeds through eq. (8), or an idealised wrench."""

    MOTORS = "motors"
    IDEAL_WRENCH = "ideal-wrench"


@dataclass(frozen=True)
class ControlOutput:
    """The wrench a controller asks for, plus internals worth plotting.

    Attributes:
        thrust_n: collective thrust f [N], along -z_body; may be negative only for the
            ideal-wrench actuator (allocation clips it at zero for rotors).
        torque_frd_nm: tau in body FRD [N m], shape (3,).
        R_desired: R_d, desired attitude body -> NED, shape (3, 3).
        att_err_rad: angle of R^T R_d [rad], in [0, pi].
        v_desired_ned_m_s: the differential trajectory's v_1 (eq. 9), or the baseline's
            velocity reference [m/s], shape (3,).
        x_ref_ned_m: the reference point the law tracks now (x_d(t_1) for the paper's law,
            x_d(t) for the time-indexed baselines) [m], shape (3,).
        t1_s: trajectory time of the reference point [s].
    """

    thrust_n: float
    torque_frd_nm: np.ndarray
    R_desired: np.ndarray
    att_err_rad: float
    v_desired_ned_m_s: np.ndarray
    x_ref_ned_m: np.ndarray
    t1_s: float


@dataclass(frozen=True)
class ActuatorCommand:
    """What leaves the autopilot each control period.

    ``motor_speeds_rad_s`` (shape (n,)) when ``kind`` is MOTORS; ``thrust_n`` and
    ``torque_frd_nm`` are always the wrench actually realised (after allocation and
    saturation for MOTORS, as commanded for IDEAL_WRENCH).
    """

    kind: OutputKind
    thrust_n: float
    torque_frd_nm: np.ndarray
    motor_speeds_rad_s: np.ndarray | None
    control: ControlOutput
