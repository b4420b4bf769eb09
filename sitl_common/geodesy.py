"""The geodetic origin of local NED and the flat-earth conversion both processes use.

A local tangent plane on a spherical Earth: fine over the few kilometres a simulated flight
covers. Latitude and longitude in degrees, altitude above mean sea level (AMSL) in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6378137.0
DEFAULT_HOME = (47.397742, 8.545594, 488.0)  # lat [deg], lon [deg], alt AMSL [m]: PX4's SITL home


@dataclass(frozen=True)
class LocalTangentPlane:
    """NED offsets [m] from ``home`` = (lat [deg], lon [deg], alt AMSL [m]) to geodetic coordinates."""

    lat0_deg: float
    lon0_deg: float
    alt0_m: float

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
