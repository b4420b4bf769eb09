"""Rotor geometry and the effectiveness matrix of eq. (7), declared once for the whole project.

The simulator uses it to turn motor speeds into a body wrench; the autopilot's allocation
(eq. (8)) inverts the same matrix. Nothing else in the project writes the matrix down.

Motor numbering follows the paper's '+' frame and eq. (7) (body FRD, seen from above):

====== ========== =========== ======================== ===========================
motor  position   azimuth     spin (seen from above)   yaw torque on body (FRD z)
====== ========== =========== ======================== ===========================
1      front      0 deg       counter-clockwise        +c_M w1^2
2      right      90 deg      clockwise                -c_M w2^2
3      back       180 deg     counter-clockwise        +c_M w3^2
4      left       270 deg     clockwise                -c_M w4^2
====== ========== =========== ======================== ===========================

Azimuth is measured from body x (forward) towards body y (right). A rotor at r_i = d[cos a, sin a, 0]
pushing with thrust T_i along -z_body produces torque r_i x (0, 0, -T_i) = (-r_y T_i, r_x T_i, 0),
which reproduces rows 2-3 of eq. (7). A rotor spinning counter-clockwise seen from above drags
the body clockwise seen from above, which is a positive torque about the FRD z axis (down).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SPIN_CCW = +1  # counter-clockwise seen from above: reaction torque +z (FRD)
SPIN_CW = -1


@dataclass(frozen=True)
class Airframe:
    """Rotor geometry of a flat multirotor.

    Attributes:
        arm_length_m: d, distance from the centre of mass to each rotor axis [m].
        thrust_coefficient: c_T, thrust per squared rotor speed [N/(rad/s)^2].
        moment_coefficient: c_M, drag torque per squared rotor speed [N m/(rad/s)^2].
        motor_azimuth_deg: azimuth of each rotor from body x towards body y [deg].
        spin: +1 (counter-clockwise from above) or -1 (clockwise) per rotor.
    """

    arm_length_m: float
    thrust_coefficient: float
    moment_coefficient: float
    motor_azimuth_deg: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)
    spin: tuple[int, ...] = (SPIN_CCW, SPIN_CW, SPIN_CCW, SPIN_CW)

    @property
    def n_motors(self) -> int:
        return len(self.motor_azimuth_deg)

    def motor_positions_frd_m(self) -> np.ndarray:
        """Rotor hub positions in body FRD [m], shape (n, 3)."""
        az = np.radians(np.asarray(self.motor_azimuth_deg, dtype=float))
        d = self.arm_length_m
        return np.stack([d * np.cos(az), d * np.sin(az), np.zeros_like(az)], axis=1)

    def effectiveness(self) -> np.ndarray:
        """Eq. (7): [f, tau_x, tau_y, tau_z]^T = B [w_1^2 ... w_n^2]^T, shape (4, n).

        f is the collective thrust magnitude [N] (acting along -z_body), tau in body FRD [N m].
        Entries smaller than 1e-12 relative to c_T d are snapped to zero so that the '+'
        layout gives exactly the zeros printed in eq. (7).
        """
        r = self.motor_positions_frd_m()
        c_t, c_m = self.thrust_coefficient, self.moment_coefficient
        b = np.empty((4, self.n_motors))
        b[0, :] = c_t
        b[1, :] = -r[:, 1] * c_t
        b[2, :] = r[:, 0] * c_t
        b[3, :] = np.asarray(self.spin, dtype=float) * c_m
        tiny = 1e-12 * c_t * max(self.arm_length_m, 1e-9)
        b[np.abs(b) < tiny] = 0.0
        return b

    def allocation(self) -> np.ndarray:
        """Eq. (8): the inverse (pseudo-inverse for n != 4) of :meth:`effectiveness`, shape (n, 4)."""
        return np.linalg.pinv(self.effectiveness())

    def hover_speed_rad_s(self, mass_kg: float, gravity_m_s2: float) -> float:
        """Equal rotor speed [rad/s] whose thrust balances the weight m g."""
        return math.sqrt(mass_kg * gravity_m_s2 / (self.n_motors * self.thrust_coefficient))
