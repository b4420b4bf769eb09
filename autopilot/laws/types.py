"""Records the autopilot's pure code passes around. Field names carry frame and unit.

Frames: inertial NED, body FRD; ``q_wxyz`` is the scalar-first unit quaternion of the rotation
body -> NED (MAVLink's convention), ``R`` the matching rotation matrix (v_ned = R v_frd).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple, cast

import numpy as np

from sitl_common.rotation import quat_to_rotation


@dataclass(frozen=True)
class VehicleState:
    """What the controller knows about the vehicle at time ``t_s`` (ground truth in SITL).

    The laws trust it: whoever builds one from outside data checks that data first (the HIL
    adapter, ``autopilot.mavlink.hil``, drops non-finite states), so no layer below checks again.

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
    # (3, 3) body -> NED; None (not given) is derived from q_wxyz in __post_init__, so a state always has one
    R: np.ndarray = field(default=cast(np.ndarray, None), repr=False)

    @classmethod
    def of_arrays(cls, t_s: float, position_ned_m, velocity_ned_m_s, q_wxyz, omega_frd_rad_s, R) -> VehicleState:
        """A state of float64 arrays built by the caller (the HIL adapter, once per exchange):
        no conversion, no copy."""
        st = object.__new__(cls)
        for name, value in (("t_s", t_s), ("position_ned_m", position_ned_m), ("velocity_ned_m_s", velocity_ned_m_s),
                            ("q_wxyz", q_wxyz), ("omega_frd_rad_s", omega_frd_rad_s), ("R", R)):  # fmt: skip
            object.__setattr__(st, name, value)
        return st

    def __post_init__(self):
        # float64 arrays for the compiled laws (a no-op for the HIL adapter's arrays)
        for name in ("position_ned_m", "velocity_ned_m_s", "q_wxyz", "omega_frd_rad_s"):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float64))
        if self.R is None:
            object.__setattr__(self, "R", quat_to_rotation(self.q_wxyz))


class OutputKind(str, Enum):
    """What the autopilot drives: rotor speeds through eq. (8), or an idealised wrench."""

    MOTORS = "motors"
    IDEAL_WRENCH = "ideal-wrench"


class ControlOutput(NamedTuple):
    """The wrench a controller asks for, plus internals worth plotting (an immutable record,
    built every control period: a NamedTuple, cheaper to build than a frozen dataclass).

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


class ActuatorCommand(NamedTuple):
    """What leaves the autopilot each control period (an immutable record).

    ``motor_speeds_rad_s`` (shape (n,)) when ``kind`` is MOTORS; ``thrust_n`` and
    ``torque_frd_nm`` are always the wrench actually realised (after allocation and
    saturation for MOTORS, as commanded for IDEAL_WRENCH).
    """

    kind: OutputKind
    thrust_n: float
    torque_frd_nm: np.ndarray
    motor_speeds_rad_s: np.ndarray | None
    control: ControlOutput
