"""``sitl-gcs inject``: change the simulator's physics through the autopilot (SIM_* parameters).

- ``inject mass KG``, ``inject drag MU1 MU2``, ``inject tether off|constraint|paper [--length L]``,
  ``inject wind N E D``: PARAM_SET on the simulator (system 1, component 25, routed by the
  autopilot); the simulator echoes the value now in force, a refusal comes back with its reason.
- ``--at T``: schedule the change at simulated time T [s] instead (the simulator's
  MAV_CMD_USER_1 = 31010: param1 = SIM_* index, param2 = value, param3 = T; the change lands at the
  first physics step boundary with t >= T; DENIED with a reason when T is in the past).
"""

from __future__ import annotations

import argparse
from typing import TextIO

from gcs_tools.commands._common import (
    EXIT_OK,
    UsageError,
    add_connect,
    finite_float,
    guarded,
    nonneg_float,
    open_link,
    positive_float,
)

TETHER_MODELS = ("off", "constraint", "paper")


def changes(args) -> list[tuple[str, float]]:
    """The (SIM_* name, value) pairs an ``inject`` asks for, in the order they must apply."""
    from simulator.sim_params import TETHER_CODES

    what = args.what
    if what == "mass":
        return [("SIM_MASS", args.mass_kg)]
    if what == "drag":
        return [("SIM_DRAG_MU1", args.mu1), ("SIM_DRAG_MU2", args.mu2)]
    if what == "wind":
        return [("SIM_WIND_N", args.north), ("SIM_WIND_E", args.east), ("SIM_WIND_D", args.down)]
    if what == "tether":
        out = []
        if args.model != "off" and args.length is not None:
            out.append(("SIM_TETHER_LEN", args.length))
        elif args.model == "off" and args.length is not None:
            raise UsageError("tether off takes no --length")
        out.append(("SIM_TETHER", TETHER_CODES[args.model]))
        return out
    raise UsageError(f"unknown disturbance {what!r}")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    sub = p.add_subparsers(dest="what", metavar="WHAT", parser_class=type(p))
    sub.required = True

    def common(q):
        q.add_argument(
            "--at",
            type=nonneg_float,
            default=None,
            metavar="T",
            help="apply at simulated time T [s], which must still be to come (default: now)",
        )
        add_connect(q)

    q = sub.add_parser("mass", help="true vehicle mass [kg] (the controller is not told)")
    q.add_argument("mass_kg", type=positive_float, metavar="KG", help="mass [kg], > 0")
    common(q)
    q = sub.add_parser("drag", help="drag coefficients of eq. (4): mu1 [N s/m], mu2 [N s^2/m^2]")
    q.add_argument("mu1", type=nonneg_float, metavar="MU1", help="linear drag coefficient [N s/m], >= 0")
    q.add_argument("mu2", type=nonneg_float, metavar="MU2", help="quadratic drag coefficient [N s^2/m^2], >= 0")
    common(q)
    q = sub.add_parser("tether", help="tether model off|constraint|paper (eq. 5-6)")
    q.add_argument("model", choices=TETHER_MODELS, help="off, constraint (exact, default model) or paper (eq. 6)")
    q.add_argument("--length", type=positive_float, default=None, metavar="L", help="tether length [m]")
    common(q)
    q = sub.add_parser("wind", help="wind velocity NED [m/s]")
    q.add_argument("north", type=finite_float, metavar="N", help="wind towards north [m/s]")
    q.add_argument("east", type=finite_float, metavar="E", help="wind towards east [m/s]")
    q.add_argument("down", type=finite_float, metavar="D", help="wind downwards [m/s]")
    common(q)


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from simulator.sim_params import SIM_PARAM_NAMES

        pairs = changes(args)
        with open_link(args, "inject", err) as link:
            if args.at is None:
                # Several parameters: a refusal restores the ones already set (nothing changes).
                old = {name: link.param_get(name, target=link.simulator) for name, _ in pairs}
                done = []
                try:
                    for name, value in pairs:
                        done.append((name, link.param_set(name, value, target=link.simulator, is_int=False)))
                except Exception:
                    for name, _ in reversed(done):
                        link.param_set(name, old[name], target=link.simulator, is_int=False)
                    raise
                for name, got in done:
                    out.write(f"{name} = {got:g}\n")
                return EXIT_OK
            for name, value in pairs:
                link.schedule_sim_change(SIM_PARAM_NAMES.index(name), value, args.at)
                out.write(f"{name} = {value:g} scheduled at t = {args.at:g} s\n")
        return EXIT_OK

    return guarded("inject", body, out, err)


__all__ = ["add_arguments", "run", "changes"]
