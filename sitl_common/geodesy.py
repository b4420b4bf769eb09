"""The geodetic origin of local NED and the flat-earth conversion both processes use.

A local tangent plane on a spherical Earth: fine over the few kilometres a simulated flight
covers. Latitude and longitude in degrees, altitude above mean sea level (AMSL) in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

EARTH_RADIUS_M = 6378137.0
DEFAULT_HOME = (47.397742, 8.545594, 488.0)  # lat [deg], lon [deg], alt AMSL [m]: PX4's SITL home


@dataclass(frozen=True)
class LocalTangentPlane:
    """NED offsets [m] from ``home`` = (lat [deg], lon [deg], alt AMSL [m]) to geodetic coordinates."""

    lat0_deg: float
    lon0_deg: float
    alt0_m: float
    _m_per_rad_lon: float = field(init=False, repr=False, compare=False)  # set in __post_init__

    @classmethod
    def at(cls, home=DEFAULT_HOME) -> LocalTangentPlane:
        lat, lon, alt = (float(h) for h in home)
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt)):
            raise ValueError(f"home {home!r} is not (lat in [-90, 90], lon in [-180, 180], finite alt)")
        return cls(lat, lon, alt)

    def __post_init__(self):
        object.__setattr__(self, "_m_per_rad_lon", EARTH_RADIUS_M * math.cos(math.radians(self.lat0_deg)))

    def to_geodetic(self, north_m: float, east_m: float, down_m: float) -> tuple[float, float, float]:
        """(lat [deg], lon [deg], alt AMSL [m]) of the NED point."""
        return (
            self.lat0_deg + math.degrees(north_m / EARTH_RADIUS_M),
            self.lon0_deg + math.degrees(east_m / self._m_per_rad_lon),
            self.alt0_m - down_m,
        )

    def to_ned(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> tuple[float, float, float]:
        """(north [m], east [m], down [m]) of a geodetic point: the inverse of :meth:`to_geodetic`."""
        return (
            math.radians(lat_deg - self.lat0_deg) * EARTH_RADIUS_M,
            math.radians(lon_deg - self.lon0_deg) * self._m_per_rad_lon,
            self.alt0_m - alt_amsl_m,
        )


# Earth's field as a centred tilted dipole (IGRF-13, epoch 2020): the geomagnetic north pole and
# the mean equatorial field at the surface. Intensity and inclination within a few percent of the
# World Magnetic Model at mid latitudes; the declination is the dipole's, which differs from the
# WMM's by up to ~20 deg (Zurich: -14 deg against +3 deg), so an autopilot that looks up the real
# declination (PX4's EKF2_DECL_TYPE) must be given this one instead (EKF2_MAG_DECL).
GEOMAGNETIC_POLE_DEG = (80.65, -72.68)  # lat, lon
DIPOLE_EQUATOR_GAUSS = 0.298


def earth_field_ned_gauss(lat_deg: float, lon_deg: float) -> tuple[float, float, float]:
    """The dipole's magnetic field at (lat, lon) on the surface, NED [gauss]."""
    phi, lam = math.radians(lat_deg), math.radians(lon_deg)
    phi_p, lam_p = (math.radians(a) for a in GEOMAGNETIC_POLE_DEG)
    sin_m = math.sin(phi) * math.sin(phi_p) + math.cos(phi) * math.cos(phi_p) * math.cos(lam - lam_p)
    sin_m = max(-1.0, min(1.0, sin_m))
    horizontal = DIPOLE_EQUATOR_GAUSS * math.sqrt(1.0 - sin_m * sin_m)
    down = 2.0 * DIPOLE_EQUATOR_GAUSS * sin_m
    # the horizontal field points along the great circle towards the geomagnetic north pole
    d_lam = lam_p - lam
    declination = math.atan2(
        math.sin(d_lam) * math.cos(phi_p),
        math.cos(phi) * math.sin(phi_p) - math.sin(phi) * math.cos(phi_p) * math.cos(d_lam),
    )
    return (horizontal * math.cos(declination), horizontal * math.sin(declination), down)
