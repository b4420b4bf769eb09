"""``sitl-gcs takeoff ALT``: arm when disarmed, then MAV_CMD_NAV_TAKEOFF to ALT [m] above the
vehicle (param7, as MAVSDK sends it to a non-PX4 autopilot); the autopilot holds there after.
Then (unless ``--no-wait``) it watches the climb until the vehicle holds at the altitude, and exits
1 with the reason when it crashed, flipped, was disarmed, or is not there within the climb's time
(ALT / 0.2 m/s, the slowest NAV_TKO_SPEED, + 10 s of simulated time)."""

from __future__ import annotations

import argparse
import math

from gcs_tools.commands._actions import add_no_wait, one_shot
from gcs_tools.commands._common import add_connect, positive_float
from gcs_tools.link import LinkError, mavlink2


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("altitude", type=positive_float, metavar="ALT", help="altitude above the vehicle [m]")
    add_no_wait(p)
    add_connect(p)


def send(link, args, say):
    from gcs_tools.link.flight import heartbeat_state

    armed, _ = heartbeat_state(link)
    if not armed:
        say("arming")
        result = link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0), check=False)
        if result != mavlink2.MAV_RESULT_ACCEPTED:
            return f"takeoff {args.altitude:g} m: arm", result
    from gcs_tools.link.watch import VehicleWatch, local_position

    lp = local_position(link)
    if lp is None:  # a fresh link: the position before the climb, for the target's height
        try:
            lp = link.wait_for(lambda m: m.get_type() == "LOCAL_POSITION_NED", 3.0, "LOCAL_POSITION_NED")
        except LinkError:
            lp = None
    args._target_z = None if lp is None else lp.z - args.altitude
    args._watch = VehicleWatch(link, f"takeoff {args.altitude:g} m")
    params = (0, 0, 0, math.nan, math.nan, math.nan, args.altitude)
    return f"takeoff {args.altitude:g} m", link.command_long(mavlink2.MAV_CMD_NAV_TAKEOFF, params, check=False)


ARRIVED_M = 0.5  # within this of the target altitude, holding: there


def follow(link, args, say, out):
    """Watch the climb (module docstring)."""
    from gcs_tools.link.flight import heartbeat_state
    from gcs_tools.link.watch import local_position, wait_until

    watch = args._watch
    target = args._target_z
    if target is None:  # no position before the command: the first one after it
        link.pump(0.2)
        lp = local_position(link)
        target = None if lp is None else lp.z - args.altitude

    def there(lp):
        armed, mode = heartbeat_state(link)
        return armed and mode == "HOLD" and target is not None and abs(lp.z - target) < ARRIVED_M

    lp = wait_until(watch, there, args.altitude / 0.2 + 10.0, "the climb")
    out.write(f"takeoff {args.altitude:g} m: holding at N E D [{lp.x:+.2f} {lp.y:+.2f} {lp.z:+.2f}] m\n")


run = one_shot("takeoff", send, follow)

__all__ = ["add_arguments", "run", "send", "follow"]
