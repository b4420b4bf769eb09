"""``sitl-gcs resume``: let simulated time run again (MAV_CMD_DO_PAUSE_CONTINUE param1 = 1 to the
simulator, system 1 component 25, routed by the autopilot), whoever paused it."""

from __future__ import annotations

import argparse

from gcs_tools.commands._actions import one_shot
from gcs_tools.commands._common import add_connect
from gcs_tools.link import mavlink2


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_connect(p)


def send(link, args, say):
    result = link.pause_simulator(False, check=False)  # to this vehicle's simulator
    return "resume (simulated time runs)" if result == mavlink2.MAV_RESULT_ACCEPTED else "resume", result


run = one_shot("resume", send)

__all__ = ["add_arguments", "run", "send"]
