"""The magnetometer: the Earth's field at the home position (NED), rotated into body FRD, plus
white noise. Pure; the noise from the caller's numpy ``Generator``. Units: gauss."""

from __future__ import annotations

from sitl_common.geodesy import earth_field_ned_gauss
from sitl_common.rotation import ned_to_frd

MAG_FULL_SCALE_GAUSS = 4.0  # garbage is drawn from +-4 gauss (a common compass range)


class Magnetometer:
    """Reads ``R^T B_ned + n``, B_ned the dipole field at ``home`` (:func:`earth_field_ned_gauss`),
    n white with the standard deviation ``noise_gauss`` per sample."""

    def __init__(self, home):
        self.field_ned_gauss = earth_field_ned_gauss(float(home[0]), float(home[1]))
        self.noise_gauss = 0.0

    def configure(self, noise_gauss: float) -> None:
        self.noise_gauss = float(noise_gauss)

    def measure(self, q_wxyz, dt_s: float, rng) -> tuple:
        b = ned_to_frd(q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3], *self.field_ned_gauss)
        if self.noise_gauss == 0.0:
            return b
        n = rng.standard_normal(3).tolist()
        s = self.noise_gauss
        return (b[0] + s * n[0], b[1] + s * n[1], b[2] + s * n[2])

    def garbage(self, rng) -> tuple:
        return tuple(rng.uniform(-MAG_FULL_SCALE_GAUSS, MAG_FULL_SCALE_GAUSS, 3).tolist())

    @staticmethod
    def wrong(value) -> tuple:
        """FAILURE_TYPE_WRONG: the compass turned 180 deg about its z axis (heading off by 180 deg)."""
        return (-value[0], -value[1], value[2])
