"""``sitl-gcs arm [--force]``: MAV_CMD_COMPONENT_ARM_DISARM param1 = 1 (``--force``: param2 =
21196, PX4's force, which skips the pre-arm checks). Prints the ACK result and the reason."""

from __future__ import annotations

import argparse

from gcs_tools.commands._actions import one_shot
from gcs_tools.commands._common import add_connect
from gcs_tools.link import mavlink2
from gcs_tools.link.transport import FORCE_ARM


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="force (PX4's 21196): skip the pre-arm checks")
    add_connect(p)


def send(link, args, say):
    params = (1, FORCE_ARM if args.force else 0)
    return "arm", link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, params, check=False)


run = one_shot("arm", send)

__all__ = ["add_arguments", "run", "send"]
