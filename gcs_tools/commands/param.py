"""``sitl-gcs param get NAME | set NAME VALUE | list [--sim]``: the parameter protocol.

``SIM_*`` names are the simulator's (system 1, component 25, routed by the autopilot), the
rest the autopilot's; integers travel bytewise (PX4's convention). ``set`` prints the value in
force afterwards and, when the vehicle refuses, its reason (exit 1). ``list`` prints every
parameter of the autopilot (``--sim``: of the simulator), one ``NAME = value`` per line.
"""

from __future__ import annotations

import argparse
import math
from typing import TextIO

from gcs_tools.commands._common import EXIT_FAILED, EXIT_OK, add_connect, finite_float, guarded, open_link
from gcs_tools.link import LinkError, decode_param

LIST_QUIET_S = 1.0  # a list is complete once all came, or nothing new came for this long


def target_of(name: str, link) -> tuple[int, int]:
    """The component that owns ``name`` on ``link``'s vehicle (SIM_*: the simulator)."""
    return link.simulator if name.upper().startswith("SIM_") else link.autopilot


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    sub = p.add_subparsers(dest="action", metavar="ACTION", parser_class=type(p))
    sub.required = True
    q = sub.add_parser("get", help="print one parameter")
    q.add_argument("name", metavar="NAME")
    add_connect(q)
    q = sub.add_parser("set", help="set one parameter; prints the value in force")
    q.add_argument("name", metavar="NAME")
    q.add_argument("value", type=finite_float, metavar="VALUE")
    add_connect(q)
    q = sub.add_parser("list", help="every parameter, NAME = value per line")
    q.add_argument("--sim", action="store_true", help="the simulator's SIM_* parameters instead")
    add_connect(q)


def _fmt(value: float) -> str:
    return f"{int(value)}" if float(value).is_integer() and abs(value) < 2**31 else f"{value:.7g}"


def param_list(link, target: tuple[int, int], timeout_s: float = 10.0) -> dict[str, float]:
    """{name: value} of every parameter of ``target`` (PARAM_REQUEST_LIST; missing indices asked
    again by index once). LinkError when nothing answers."""
    got: dict[int, tuple[str, float]] = {}
    count = None

    def take(m) -> None:
        nonlocal count
        if m.get_type() == "PARAM_VALUE" and (m.get_srcSystem(), m.get_srcComponent()) == target:
            count = int(m.param_count)
            got[int(m.param_index)] = (str(m.param_id).rstrip("\x00"), decode_param(m.param_value, m.param_type))

    link.handlers.append(take)
    try:
        link._send(link.mav.param_request_list_encode(target[0], target[1]))
        deadline = link.clock() + timeout_s
        last_n, quiet_since = -1, link.clock()
        asked_missing = False
        while link.clock() < deadline and (count is None or len(got) < count):
            link.pump(0.05)
            if len(got) != last_n:
                last_n, quiet_since = len(got), link.clock()
            elif link.clock() - quiet_since > LIST_QUIET_S:
                if count is None or asked_missing:
                    break
                asked_missing = True
                for i in set(range(count)) - set(got):
                    link._send(link.mav.param_request_read_encode(target[0], target[1], b"", i))
                quiet_since = link.clock()
    finally:
        link.handlers.remove(take)
    if not got:
        raise LinkError(f"no PARAM_VALUE from {target[0]}/{target[1]} (is it running?)")
    if count is not None and len(got) < count:
        raise LinkError(f"parameter list of {target[0]}/{target[1]}: {len(got)} of {count} came")
    return {name: value for _, (name, value) in sorted(got.items())}


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        with open_link(args, "param", err) as link:
            if args.action == "list":
                values = param_list(link, link.simulator if args.sim else link.autopilot)
                out.writelines(f"{name} = {_fmt(v)}\n" for name, v in values.items())
                return EXIT_OK
            name = args.name.upper()
            target = target_of(name, link)
            if args.action == "get":
                out.write(f"{name} = {_fmt(link.param_get(name, target=target))}\n")
                return EXIT_OK
            try:
                got = link.param_set(
                    name, args.value, target=target, is_int=False if target == link.simulator else None
                )
            except LinkError as exc:  # refused (the vehicle's reason) or no answer
                out.write(f"{exc}\n")
                return EXIT_FAILED
            out.write(f"{name} = {_fmt(got)}\n")
            return EXIT_OK if math.isclose(got, args.value, rel_tol=1e-6, abs_tol=1e-9) else EXIT_FAILED

    return guarded("param", body, out, err)


__all__ = ["add_arguments", "run", "param_list", "target_of"]
