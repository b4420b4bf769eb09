"""``sitl-gcs rtl``: MAV_CMD_NAV_RETURN_TO_LAUNCH (PX4: climb to the return altitude, fly home,
land). Prints the ACK result as it comes: an autopilot without RTL answers UNSUPPORTED."""

from __future__ import annotations

import argparse

from gcs_tools.commands._actions import one_shot
from gcs_tools.commands._common import add_connect
from gcs_tools.link import mavlink2


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_connect(p)


def send(link, args, say):
    return "rtl", link.command_long(mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, (), check=False)


run = one_shot("rtl", send)

__all__ = ["add_arguments", "run", "send"]
