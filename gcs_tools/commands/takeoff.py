"""``sitl-gcs takeoff ALT``: arm when disarmed, then MAV_CMD_NAV_TAKEOFF to ALT [m] above the
vehicle (param7, as MAVSDK sends it to a non-PX4 autopilot); the autopilot holds there after."""

from __future__ import annotations

import argparse
import math

from gcs_tools.commands._actions import one_shot, result_name
from gcs_tools.commands._common import add_connect, positive_float
from gcs_tools.link import mavlink2


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("altitude", type=positive_float, metavar="ALT", help="altitude above the vehicle [m]")
    add_connect(p)


def send(link, args, say):
    from gcs_tools.commands._flight import heartbeat_state

    armed, _ = heartbeat_state(link)
    if not armed:
        say("arming")
        result = link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0), check=False)
        if result != mavlink2.MAV_RESULT_ACCEPTED:
            return f"takeoff {args.altitude:g} m: arm {result_name(result)}", result
    params = (0, 0, 0, math.nan, math.nan, math.nan, args.altitude)
    return f"takeoff {args.altitude:g} m", link.command_long(mavlink2.MAV_CMD_NAV_TAKEOFF, params, check=False)


run = one_shot("takeoff", send)

__all__ = ["add_arguments", "run", "send"]
