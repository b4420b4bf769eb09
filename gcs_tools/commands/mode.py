"""``sitl-gcs mode NAME``: MAV_CMD_DO_SET_MODE with PX4's main / sub mode (base mode: custom mode
enabled), as QGroundControl sends it. Names (case-insensitive) are PX4's: offboard, hold (or
loiter), land, takeoff, rtl (or return), mission, position (posctl), altitude (altctl),
manual, stabilized, acro; the ACK says which ones the autopilot flies."""

from __future__ import annotations

import argparse

from gcs_tools.commands._actions import one_shot
from gcs_tools.commands._common import UsageError, add_connect
from gcs_tools.link import mavlink2
from sitl_common import px4

MODES = {
    "offboard": (px4.PX4_MAIN_OFFBOARD, 0),
    "hold": (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LOITER),
    "loiter": (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LOITER),
    "land": (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LAND),
    "takeoff": (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_TAKEOFF),
    "rtl": (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_RTL),
    "return": (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_RTL),
    "mission": (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_MISSION),
    "position": (px4.PX4_MAIN_POSCTL, 0),
    "posctl": (px4.PX4_MAIN_POSCTL, 0),
    "altitude": (px4.PX4_MAIN_ALTCTL, 0),
    "altctl": (px4.PX4_MAIN_ALTCTL, 0),
    "manual": (px4.PX4_MAIN_MANUAL, 0),
    "stabilized": (px4.PX4_MAIN_STABILIZED, 0),
    "acro": (px4.PX4_MAIN_ACRO, 0),
}


def mode_of(name: str) -> tuple[int, int]:
    """(main, sub) of a PX4 mode name; UsageError listing the names otherwise."""
    key = name.strip().lower().removeprefix("auto.")
    if key not in MODES:
        raise UsageError(f"unknown mode {name!r}: one of {', '.join(MODES)}")
    return MODES[key]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", metavar="NAME", help="PX4 mode: " + ", ".join(MODES))
    add_connect(p)


def send(link, args, say):
    main, sub = mode_of(args.name)
    params = (mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
    label = f"mode {px4.mode_name(px4.custom_mode(main, sub))}"
    return label, link.command_long(mavlink2.MAV_CMD_DO_SET_MODE, params, check=False)


run = one_shot("mode", send)

__all__ = ["add_arguments", "run", "send", "mode_of", "MODES"]
