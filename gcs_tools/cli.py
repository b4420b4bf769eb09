"""``sitl-gcs``: ground-station tools.

Commands (one sub-parser each):

- ``scenario NAME|FILE --in-process [--controller C] [--rate HZ] [--physics-rate HZ]
  [--param NAME=VALUE ...] [--report DIR]``: fly one scenario in this process and write its
  report (without ``--report`` the claims and key metrics are printed).
- ``scenario --all --in-process --report DIR``: every paper scenario (and paper-1-free, paper-3-ideal) with
  every controller; one report per run in ``DIR/<scenario>/<controller>/`` and the comparison
  ``DIR/summary.md`` + ``DIR/comparison.json`` (the paper's own comparisons included).
- ``scenario NAME|FILE --controller paper,lee,pid|all --report DIR`` (or ``NAME|FILE --all``): one
  scenario with each controller, one comparison table and the signals overlaid
  (:mod:`gcs_tools.commands.scenario_compare`).
- ``scenario NAME|FILE|--all [--speed X|max] [--attach]`` without ``--in-process``: the same
  through the real ``sitl-sim`` and ``sitl-autopilot`` processes over MAVLink
  (:mod:`gcs_tools.commands.scenario_mavlink`).
- ``circle``, ``inject``, ``telemetry``, ``record``, ``plot``, ``arm``, ``disarm``, ``takeoff``,
  ``land``, ``rtl``, ``mode``, ``goto``, ``param``, ``resume``: MAVLink tools against a running
  autopilot (:mod:`gcs_tools.commands`); by default they join its GCS link as peers (UDP
  18570 + ``-i N``), so several run at once beside QGroundControl and MAVProxy; each talks to the
  vehicle whose heartbeat it hears (``--sysid N`` to pick one where several are heard).
- ``view [-i N | --fleet N] [--port P]``: a live web page of the vehicle(s) on 127.0.0.1, buttons
  behind the printed token; ``compare RUN... --out FILE.html``: runs side by side in one
  self-contained HTML file (:mod:`gcs_tools.view`, docs/view.md).
- ``fleet N``: N simulator + autopilot pairs (systems 1..N, the ground-station port 14550 shared),
  one status line per vehicle, all stopped on Ctrl-C (:mod:`gcs_tools.commands.fleet`).

Progress goes to stderr, one line per run. Errors print one line
``sitl-gcs COMMAND: error: ...`` (``sitl-gcs: error: ...`` before a command is known) and exit
non-zero (2: bad arguments or configuration, 1: a run failed), never a traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from gcs_tools.commands._common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    UsageError,
    add_signing_key,
    failure,
    parse_params,
    positive_float,
)
from gcs_tools.commands.scenario_compare import controller_list, fly_controllers, fly_runs
from gcs_tools.commands.scenario_mavlink import scenario_controllers

PROG = "sitl-gcs"


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of exiting, so ``main`` returns a status (testable)."""

    def error(self, message: str):  # noqa: D401 - argparse's hook
        sub = self.prog[len(PROG) :].strip()  # 'inject' for the subcommand's parser
        exc = UsageError(message)
        exc.command = sub  # main prints 'sitl-gcs inject: error: ...', as the commands do
        raise exc


# --- scenario ----------------------------------------------------------------------------------


def _add_scenario(sub) -> None:
    p = sub.add_parser(
        "scenario",
        help="fly a scenario through the MAVLink processes, or --in-process",
        description="Fly a scenario and write its report.",
    )
    p.add_argument("name", nargs="?", metavar="NAME|FILE", help="scenario name (config/scenarios) or YAML file")
    p.add_argument("--all", action="store_true", help="every paper scenario with every controller")
    p.add_argument("--in-process", action="store_true", help="plant and flight stack in this process (no UDP)")
    p.add_argument(
        "--controller",
        type=controller_list,
        default=None,
        metavar="C[,C...]|all",
        help=f"controller(s): one or more of {', '.join(CONTROLLER_NAMES)} separated by commas, or all "
        "(default: paper; with --all: every controller); several fly one after the other into one comparison "
        "(needs --report DIR)",
    )
    p.add_argument("--rate", type=positive_float, default=250.0, metavar="HZ", help="control rate [Hz] (250)")
    p.add_argument(
        "--physics-rate",
        type=positive_float,
        default=1000.0,
        metavar="HZ",
        help="physics (RK4) rate [Hz], a multiple of --rate (1000)",
    )
    p.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE", help="autopilot parameter override (repeatable)"
    )
    p.add_argument(
        "--duration", type=positive_float, default=None, metavar="S", help="override the scenario's duration [s]"
    )
    p.add_argument("--report", type=Path, default=None, metavar="DIR", help="write the report here")
    p.add_argument("--csv", action="store_true", help="also write the run log as CSV")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    from gcs_tools.commands.scenario_mavlink import add_mavlink_arguments

    add_mavlink_arguments(p)
    p.set_defaults(func=cmd_scenario)


def _progress_line(err: TextIO, label: str, log, wall_s: float) -> None:
    sim = log.duration_s
    ratio = f"{sim / wall_s:.1f}x" if wall_s > 0 else "-"
    status = f", DIVERGED at t = {log.metadata.get('diverge_t_s'):.2f} s" if log.diverged else ""
    err.write(f"{label}: {sim:.2f} s simulated in {wall_s:.2f} s wall (sim/wall {ratio}){status}\n")
    err.flush()


def _run_one(scenario, controller: str, args, params, err: TextIO, label: str):
    from gcs_tools.metrics import check_complete
    from gcs_tools.runners.inprocess import run_scenario

    t0 = time.perf_counter()
    log = run_scenario(
        scenario, controller, control_rate_hz=args.rate, physics_rate_hz=args.physics_rate, params=params
    )
    wall = time.perf_counter() - t0
    _progress_line(err, label, log, wall)
    check_complete(log, scenario)  # a truncated log is a failed run, never metrics
    return log, wall


def cmd_scenario(args, out: TextIO, err: TextIO) -> int:
    if not args.in_process:
        from gcs_tools.commands.scenario_mavlink import run

        return run(args, out, err)
    if not args.all and not args.name:
        raise UsageError("give NAME|FILE or --all")
    params = parse_params(args.param)
    if args.all and not args.name:
        if args.report is None:
            raise UsageError("--all needs --report DIR")
        return _run_all(args, params, out, err)

    from gcs_tools.report import brief_lines, write_report
    from gcs_tools.runners.mavlink import load

    scenario = load(args.name, args.duration)
    controllers = scenario_controllers(args)
    if len(controllers) > 1 and args.report is None:
        raise UsageError("several controllers (--all or --controller a,b,...) need --report DIR")
    if len(controllers) > 1:
        fly = _fly_and_report(args, params, err)
        return fly_controllers(scenario, controllers, args.report, fly, out, err, plots=not args.no_plots)
    controller = controllers[0]
    log, _ = _run_one(scenario, controller, args, params, err, f"{scenario.name} / {controller}")
    if args.report is not None:
        paths = write_report(log, scenario, args.report, plots=not args.no_plots, csv=args.csv)
        out.write(f"report: {paths['summary']}\n")
    out.writelines(line + "\n" for line in brief_lines(log, scenario))
    return EXIT_OK


def _run_all(args, params, out: TextIO, err: TextIO) -> int:
    """--all in process: every scenario with every controller (or ``--controller``'s)."""
    from gcs_tools.runners.mavlink import ALL_SCENARIOS, load

    scenarios = [load(name, args.duration) for name in ALL_SCENARIOS]
    runs = [(sc, c) for sc in scenarios for c in (args.controller or CONTROLLER_NAMES)]
    return fly_runs(runs, args.report, _fly_and_report(args, params, err), out, err, plots=not args.no_plots,
                    diverged_fails=False)  # fmt: skip


def _fly_and_report(args, params, err: TextIO):
    """``fly`` for :func:`gcs_tools.commands.scenario_compare.fly_runs`: one run in process, its report."""
    from gcs_tools.report import write_report

    def fly(scenario, controller, sub, label):
        log, _ = _run_one(scenario, controller, args, params, err, label)
        write_report(log, scenario, sub, plots=not args.no_plots, csv=args.csv)
        return log

    return fly


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description="Ground-station tools of difftraj-sitl.")
    add_signing_key(parser)  # also before the command: sitl-gcs --signing-key FILE COMMAND ...
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_scenario(sub)
    from gcs_tools.commands import register

    register(sub)
    return parser


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``sitl-gcs``; returns the exit status."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    parser = build_parser()
    args = None
    try:
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help / --version
            return int(exc.code or 0)
        if getattr(args, "func", None) is None:
            parser.print_usage(err)
            raise UsageError("a COMMAND is required")
        return args.func(args, out, err)
    except KeyboardInterrupt:
        err.write(f"{PROG}: interrupted\n")
        return EXIT_INTERRUPTED
    except Exception as exc:  # never a traceback: one line naming what was wrong
        text, code = failure(exc)
        command = getattr(exc, "command", "") or getattr(args, "command", "") or ""
        err.write(f"{PROG} {command}: error: {text}\n" if command else f"{PROG}: error: {text}\n")
        return code
