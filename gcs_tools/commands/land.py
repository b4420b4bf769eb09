"""``sitl-gcs land``: MAV_CMD_NAV_LAND where the vehicle is (it disarms on the ground)."""

from __future__ import annotations

import argparse
import math

from gcs_tools.commands._actions import one_shot
from gcs_tools.commands._common import add_connect
from gcs_tools.link import mavlink2


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_connect(p)


def send(link, args, say):
    params = (0, 0, 0, math.nan, math.nan, math.nan, math.nan)
    return "land", link.command_long(mavlink2.MAV_CMD_NAV_LAND, params, check=False)


run = one_shot("land", send)

__all__ = ["add_arguments", "run", "send"]
