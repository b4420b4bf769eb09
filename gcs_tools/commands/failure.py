"""``sitl-gcs failure UNIT TYPE [-n INSTANCE] [--sim]``: MAV_CMD_INJECT_FAILURE (420, PX4's
meaning) to the autopilot, which relays it to the simulator (answer: IN_PROGRESS, then the
simulator's ACCEPTED, DENIED or UNSUPPORTED, FAILED when it does not answer); ``--sim`` sends it
to the simulator component (25) directly. UNIT: gyro, accel, mag, baro, gps, motor; TYPE: ok
(clear), off, stuck, garbage, wrong, slow, delayed, intermittent; ``-n`` 1-based instance (motor
number), 0 = all. What the simulator implements: motor off / wrong (70 % thrust) / slow (50 %) /
ok; sensor units when it has a sensor suite. E.g. ``sitl-gcs failure motor off -n 1``.
Prints the ACK result and the reason."""

from __future__ import annotations

import argparse

from gcs_tools.commands._actions import one_shot
from gcs_tools.commands._common import add_connect, int_in
from sitl_common.failures import MAV_CMD_INJECT_FAILURE, TYPE_NAMES, UNIT_NAMES, describe

_instance = int_in(0, 255, "the instance")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("unit", choices=tuple(UNIT_NAMES), help="the part (PX4's FAILURE_UNIT)")
    p.add_argument("type", choices=tuple(TYPE_NAMES), help="what happens to it (PX4's FAILURE_TYPE); ok clears it")
    p.add_argument(
        "-n", "--number", dest="part", type=_instance, default=0, help="1-based instance (motor number); 0 = all"
    )
    p.add_argument("--sim", action="store_true", help="to the simulator (component 25) directly")
    add_connect(p)


def send(link, args, say):
    unit, ftype = UNIT_NAMES[args.unit], TYPE_NAMES[args.type]
    target = link.simulator if args.sim else link.autopilot  # of the vehicle found (--sysid)
    result = link.command_long(MAV_CMD_INJECT_FAILURE, (unit, ftype, args.part), target=target, check=False)
    return f"failure {describe(unit, ftype, args.part)}", result


run = one_shot("failure", send)

__all__ = ["add_arguments", "run", "send"]
