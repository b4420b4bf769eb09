"""``sitl-gcs goto N E D``: fly to a local NED point [m] and hold there: MAV_CMD_DO_REPOSITION in
PX4's form, COMMAND_INT in MAV_FRAME_GLOBAL (x, y = latitude, longitude [degE7], z = altitude
AMSL [m]; param1 = -1 default speed, param2 = 1 switch mode, param4 = NaN keep the heading). The
point is converted to latitude / longitude through the vehicle's HOME_POSITION (its local
position and geodetic coordinates give the local NED origin; :mod:`sitl_common.geodesy`).
Then (unless ``--no-wait``) it watches the flight until the vehicle is within 0.5 m of the point
and slower than 0.5 m/s, and exits 1 with the reason when it crashed, flipped, was disarmed, or is
not there within distance / 0.5 m/s + 20 s of simulated time."""

from __future__ import annotations

import argparse
import math

from gcs_tools.commands._actions import add_no_wait, one_shot
from gcs_tools.commands._common import add_connect, finite_float
from gcs_tools.link import LinkError, mavlink2
from sitl_common.geodesy import EARTH_RADIUS_M, LocalTangentPlane


def origin_of(home) -> LocalTangentPlane:
    """The local NED origin from a HOME_POSITION (lat/lon [degE7], altitude [mm] AMSL, x y z [m])."""
    lat_h, lon_h, alt_h = home.latitude * 1e-7, home.longitude * 1e-7, home.altitude * 1e-3
    lat0 = lat_h - math.degrees(home.x / EARTH_RADIUS_M)
    lon0 = lon_h - math.degrees(home.y / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return LocalTangentPlane.at((lat0, lon0, alt_h + home.z))


def home_position(link, timeout_s: float = 3.0):
    def is_home(m):
        return m.get_type() == "HOME_POSITION" and (m.get_srcSystem(), m.get_srcComponent()) == link.autopilot

    home = link.get("HOME_POSITION", link.autopilot)
    if home is not None:
        return home
    try:
        link.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, (mavlink2.MAVLINK_MSG_ID_HOME_POSITION,), check=False)
        return link.get("HOME_POSITION", link.autopilot) or link.wait_for(is_home, timeout_s, "HOME_POSITION")
    except LinkError:
        raise LinkError("no HOME_POSITION from the autopilot: cannot convert N E D to latitude / longitude") from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("north", type=finite_float, metavar="N", help="north of the local origin [m]")
    p.add_argument("east", type=finite_float, metavar="E", help="east [m]")
    p.add_argument("down", type=finite_float, metavar="D", help="down [m] (negative: above the origin)")
    add_no_wait(p)
    add_connect(p)


def send(link, args, say):
    lat, lon, alt = origin_of(home_position(link)).to_geodetic(args.north, args.east, args.down)
    label = (
        f"goto N E D [{args.north:+.2f} {args.east:+.2f} {args.down:+.2f}] m "
        f"(lat {lat:.7f} deg, lon {lon:.7f} deg, {alt:.2f} m AMSL)"
    )
    result = link.command_int(
        mavlink2.MAV_CMD_DO_REPOSITION,
        mavlink2.MAV_FRAME_GLOBAL,
        (-1, mavlink2.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan),
        round(lat * 1e7),
        round(lon * 1e7),
        alt,
        check=False,
    )
    return label, result


ARRIVED_M = 0.5  # within this of the point ...
STILL_M_S = 0.5  # ... and slower than this: there


def follow(link, args, say, out):
    """Watch the flight to the point (module docstring)."""
    from gcs_tools.link.watch import VehicleWatch, local_position, wait_until

    watch = VehicleWatch(link, f"goto [{args.north:+.2f} {args.east:+.2f} {args.down:+.2f}]")
    target = (args.north, args.east, args.down)
    lp = local_position(link)
    dist = 0.0 if lp is None else math.dist((lp.x, lp.y, lp.z), target)

    def there(lp):
        return math.dist((lp.x, lp.y, lp.z), target) < ARRIVED_M and math.hypot(lp.vx, lp.vy, lp.vz) < STILL_M_S

    lp = wait_until(watch, there, dist / 0.5 + 20.0, "the flight to the point")
    out.write(f"goto: there, at N E D [{lp.x:+.2f} {lp.y:+.2f} {lp.z:+.2f}] m\n")


run = one_shot("goto", send, follow)

__all__ = ["add_arguments", "run", "send", "origin_of", "follow"]
