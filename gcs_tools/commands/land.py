"""``sitl-gcs land``: MAV_CMD_NAV_LAND where the vehicle is (it disarms on the ground). Then
(unless ``--no-wait``) it watches the descent until the vehicle landed and disarmed, and exits 1
with the reason when it crashed, flipped, was disarmed by a failsafe, or is not down within the
descent's time (height / :data:`SLOWEST_DESCENT_M_S` + :data:`LAND_MARGIN_S` of simulated time)."""

from __future__ import annotations

import argparse
import math

from gcs_tools.commands._actions import add_no_wait, one_shot
from gcs_tools.commands._common import add_connect
from gcs_tools.link import mavlink2

SLOWEST_DESCENT_M_S = 0.2  # below PX4's MPC_LAND_SPEED default (0.7 m/s): a budget, not a claim
LAND_MARGIN_S = 20.0  # touchdown, COM_DISARM_LAND and the text after it [s]


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_no_wait(p)
    add_connect(p)


def send(link, args, say):
    from gcs_tools.link.watch import VehicleWatch

    args._watch = VehicleWatch(link, "land")
    params = (0, 0, 0, math.nan, math.nan, math.nan, math.nan)
    return "land", link.command_long(mavlink2.MAV_CMD_NAV_LAND, params, check=False)


def follow(link, args, say, out):
    """Watch the descent (module docstring): done when disarmed after the autopilot said landed."""
    from gcs_tools.link.watch import local_position, wait_until

    watch = args._watch
    lp = local_position(link)
    height_m = 0.0 if lp is None else max(0.0, -float(lp.z))

    def down(lp) -> bool:
        if watch.armed() is False:
            if "landed" in watch.texts(5):
                return True
            watch.fail("the vehicle disarmed before touching down" + (f" ({watch.texts()})" if watch.texts() else ""))
        return False

    budget = height_m / SLOWEST_DESCENT_M_S + LAND_MARGIN_S
    lp = wait_until(watch, down, budget, "the landing", expect_armed=False)
    out.write(f"land: landed and disarmed at N E D [{lp.x:+.2f} {lp.y:+.2f} {lp.z:+.2f}] m\n")


run = one_shot("land", send, follow)

__all__ = ["add_arguments", "run", "send", "follow"]
