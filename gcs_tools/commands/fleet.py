"""``sitl-gcs fleet N``: start N simulator + autopilot pairs and show one status line per vehicle.

Instance i is system i + 1 on the ports of ``-i i`` (simulator 4560 + i, GCS link 18570 + i,
API link 14580 + i -> 14540 + i), and every autopilot sends to the ground-station port 14550:
QGroundControl, or ``mavproxy.py --master udpin:0.0.0.0:14550``, sees the whole fleet, and
``sitl-gcs COMMAND -i i`` (or ``--connect udpin:127.0.0.1:14550 --sysid i+1``) flies one of
them. The lines (system, mode, armed, position [m, local NED], battery, link) are refreshed in
place on a terminal, printed once per second otherwise. Ctrl-C or SIGTERM stops every process
(SIGTERM, then SIGKILL after 5 s) and exits 0. See :mod:`gcs_tools.fleet`.
"""

from __future__ import annotations

import argparse
import math
import signal
import time
from pathlib import Path
from typing import TextIO

from gcs_tools.commands._common import (
    EXIT_FAILED,
    EXIT_OK,
    UsageError,
    add_signing_key,
    guarded,
    int_in,
    nonneg_float,
    positive_float,
    signing_key_of,
)
from gcs_tools.fleet import GCS_PORT, MAX_VEHICLES, Fleet, FleetMonitor, describe_ports

_count = int_in(1, MAX_VEHICLES, "the fleet size")
_port = int_in(1, 65535, "a UDP port")


def add_arguments(p: argparse.ArgumentParser) -> None:
    from autopilot.laws.controllers.registry import CONTROLLER_NAMES

    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    p.add_argument("n", type=_count, metavar="N", help=f"number of vehicles (1..{MAX_VEHICLES})")
    p.add_argument("--scenario", metavar="NAME|FILE", help="every simulator's --scenario (default: landed)")
    p.add_argument("--speed", default=None, metavar="X|max", help="every simulator's --speed (default 1: real time)")
    p.add_argument("--controller", choices=CONTROLLER_NAMES, default=None, help="every autopilot's --controller")
    p.add_argument(
        "--spacing",
        type=nonneg_float,
        default=3.0,
        metavar="M",
        help="instance i's home is i x M m east of the first (default 3; 0: all at one place)",
    )
    p.add_argument(
        "--gcs-port",
        type=_port,
        default=GCS_PORT,
        metavar="PORT",
        help=f"the ground-station port every autopilot sends to (default {GCS_PORT})",
    )
    p.add_argument("--gcs-host", default=None, metavar="IPV4", help="every autopilot's --gcs-host")
    p.add_argument(
        "--free-ports",
        action="store_true",
        help="ephemeral ports for each pair instead of 4560 + i, 18570 + i, ... (the ground-station port stays)",
    )
    p.add_argument(
        "--log-dir", type=Path, default=None, metavar="DIR", help="logs and .tlogs (default logs/fleet-<time>)"
    )
    p.add_argument(
        "--duration", type=positive_float, default=None, metavar="S", help="stop after S wall seconds (default: never)"
    )
    p.add_argument("--refresh", type=positive_float, default=2.0, metavar="HZ", help="terminal refresh rate (2)")
    add_signing_key(p, argparse.SUPPRESS)


def _speed_arg(text: str | None) -> str | None:
    if text is None or text.strip().lower() == "max":
        return text
    try:
        v = float(text)
    except ValueError:
        raise UsageError(f"--speed {text!r}: a number > 0 or 'max'") from None
    if not (math.isfinite(v) and v > 0):
        raise UsageError(f"--speed {text!r}: a number > 0 or 'max'")
    return text


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        key = signing_key_of(args)
        log_dir = args.log_dir or Path("logs") / time.strftime("fleet-%Y%m%d-%H%M%S")
        fleet = Fleet(
            args.n,
            log_dir,
            scenario=args.scenario,
            speed=_speed_arg(args.speed),
            controller=args.controller,
            gcs_port=args.gcs_port,
            gcs_host=args.gcs_host,
            free_ports=args.free_ports,
            spacing_m=args.spacing,
            signing_key_file=getattr(args, "signing_key", None),
        )
        monitor = None
        try:
            for v in fleet.start():
                err.write(f"fleet: {describe_ports(v)}; pids sim {v.procs.sim.pid} autopilot {v.procs.autopilot.pid}\n")
            err.write(
                f"fleet: {args.n} vehicles sending to ground-station port {args.gcs_port} "
                f"(mavproxy.py --master udpin:0.0.0.0:{args.gcs_port}); Ctrl-C stops them all\n"
            )
            err.flush()
            monitor = FleetMonitor(fleet.vehicles, signing_key=key)
            _show(monitor, fleet, args, out)
        except KeyboardInterrupt:
            pass
        finally:
            # a second Ctrl-C / SIGTERM must not cut the clean-up short: the children get theirs from us
            old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
            try:
                if monitor is not None:
                    monitor.close()
                codes = fleet.stop()
            finally:
                for s, h in old.items():
                    signal.signal(s, h)
        # 0: a clean exit; -SIGTERM: ours arrived before the child had its handler (still starting)
        bad = {s: c for s, c in codes.items() if any(v not in (0, None, -signal.SIGTERM) for v in c.values())}
        err.write(
            "fleet: stopped "
            + ", ".join(f"system {s}: {' '.join(f'{k} {v}' for k, v in c.items())}" for s, c in codes.items())
            + "\n"
        )
        return EXIT_FAILED if bad else EXIT_OK

    return guarded("fleet", body, out, err)


def _show(monitor: FleetMonitor, fleet: Fleet, args, out: TextIO) -> None:
    """The status lines until ``--duration`` (or an interrupt)."""
    tty = hasattr(out, "isatty") and out.isatty()
    period = 1.0 / args.refresh if tty else 1.0
    end = math.inf if args.duration is None else monitor.clock() + args.duration
    shown = 0
    while monitor.clock() < end:
        monitor.pump(min(period, max(0.0, end - monitor.clock())))
        lines = monitor.lines(fleet.exited())
        if tty:  # back to the first line of the block, each line cleared and rewritten
            out.write((f"\x1b[{shown}F" if shown else "") + "".join(f"\x1b[2K{line}\n" for line in lines))
            shown = len(lines)
        else:
            out.write("".join(line + "\n" for line in lines))
        out.flush()


__all__ = ["add_arguments", "run"]
