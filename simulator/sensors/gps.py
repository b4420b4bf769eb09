"""The GPS receiver: position and velocity NED with white noise, and the fix's description.
Pure; the noise from the caller's numpy ``Generator``. The latency is the suite's delay line
(:mod:`simulator.sensors.suite`): this model sees the truth as old as the receiver reports it.

A fix is a :class:`GpsFix` in local NED; the suite publishes it as a :class:`GpsReading`
(geodetic, through the session's tangent plane ``sitl_common.geodesy``), which
:mod:`simulator.hil_values` packs as HIL_GPS in PX4's units.
"""

from __future__ import annotations

from typing import NamedTuple

GPS_WRONG_NORTH_M = 20.0  # FAILURE_TYPE_WRONG: every fix 20 m north of the truth (a glitch that stays)
GARBAGE_RADIUS_M = 1000.0  # garbage: positions uniform in +-1 km around home, velocities in +-50 m/s
GARBAGE_SPEED_M_S = 50.0
FIX_3D = 3
MIN_ACCURACY_M = 0.01  # eph / epv never claim better than 1 cm (0 would read as "exact")


class GpsFix(NamedTuple):
    """One fix: position NED [m] and velocity NED [m/s] (measured), the accuracy it claims
    (eph, epv: 1-sigma horizontal and vertical [m]), fix type (3 = 3D) and satellites."""

    north_m: float
    east_m: float
    down_m: float
    vn_m_s: float
    ve_m_s: float
    vd_m_s: float
    eph_m: float
    epv_m: float
    fix_type: int
    satellites: int


class GpsReading(NamedTuple):
    """A fix as published: latitude, longitude [deg], altitude AMSL [m], velocity NED [m/s],
    accuracy (1-sigma horizontal, vertical [m]), fix type, satellites."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    vn_m_s: float
    ve_m_s: float
    vd_m_s: float
    eph_m: float
    epv_m: float
    fix_type: int
    satellites: int


def geodetic(fix: GpsFix, ltp) -> GpsReading:
    """``fix`` on the tangent plane ``ltp`` (:class:`sitl_common.geodesy.LocalTangentPlane`)."""
    lat, lon, alt = ltp.to_geodetic(fix.north_m, fix.east_m, fix.down_m)
    return GpsReading(lat, lon, alt, *fix[3:])


class GpsReceiver:
    def __init__(self):
        self.noise_h_m = self.noise_v_m = self.vel_noise_m_s = 0.0
        self.satellites = 10

    def configure(self, noise_h_m: float, noise_v_m: float, vel_noise_m_s: float, satellites: int) -> None:
        self.noise_h_m, self.noise_v_m = float(noise_h_m), float(noise_v_m)
        self.vel_noise_m_s, self.satellites = float(vel_noise_m_s), int(satellites)

    def _fix(self, p, v) -> GpsFix:
        eph, epv = max(self.noise_h_m, MIN_ACCURACY_M), max(self.noise_v_m, MIN_ACCURACY_M)
        return GpsFix(p[0], p[1], p[2], v[0], v[1], v[2], eph, epv, FIX_3D, self.satellites)

    def measure(self, truth, dt_s: float, rng) -> GpsFix:
        """``truth`` = (n, e, d [m], vn, ve, vd [m/s])."""
        p, v = truth[0:3], truth[3:6]
        sh, sv, sw = self.noise_h_m, self.noise_v_m, self.vel_noise_m_s
        if sh or sv or sw:
            n = rng.standard_normal(6).tolist()
            p = (p[0] + sh * n[0], p[1] + sh * n[1], p[2] + sv * n[2])
            v = (v[0] + sw * n[3], v[1] + sw * n[4], v[2] + sw * n[5])
        return self._fix(p, v)

    def garbage(self, rng) -> GpsFix:
        p = rng.uniform(-GARBAGE_RADIUS_M, GARBAGE_RADIUS_M, 3).tolist()
        v = rng.uniform(-GARBAGE_SPEED_M_S, GARBAGE_SPEED_M_S, 3).tolist()
        return self._fix(p, v)

    @staticmethod
    def wrong(fix: GpsFix) -> GpsFix:
        return fix._replace(north_m=fix.north_m + GPS_WRONG_NORTH_M)
