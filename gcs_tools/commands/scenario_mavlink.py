"""``sitl-gcs scenario NAME|FILE``: fly a scenario through the real processes over MAVLink (the
runner: :mod:`gcs_tools.runners.mavlink`; this module is its command line).

Without ``--attach`` the runner starts ``sitl-sim`` and ``sitl-autopilot`` itself; with
``--attach`` it uses the running processes at ``--connect URL`` (their SIM_* environment set to
the scenario's, its events scheduled, flown from the vehicle's current state). ``--all``: every
scenario with every controller; with a NAME|FILE, or ``--controller a,b,c`` / ``all``: that
scenario with each (:mod:`gcs_tools.commands.scenario_compare`). ``run_one``, ``load`` and
``ALL_SCENARIOS`` are the runner's, importable from here as before.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from gcs_tools.commands._common import (
    EXIT_FAILED,
    EXIT_OK,
    UsageError,
    add_connect,
    connect_url,
    guarded,
    parse_params,
    positive_float,
)
from gcs_tools.runners.mavlink import ALL_SCENARIOS, load, run_one


def _speed(text: str) -> str:
    if text.strip().lower() == "max":
        return "max"
    v = positive_float(text)
    return f"{v:g}"


# --- the command -------------------------------------------------------------------------------


def add_mavlink_arguments(p: argparse.ArgumentParser) -> None:
    """Only the options the in-process ``scenario`` parser of ``gcs_tools.cli`` lacks."""
    p.add_argument(
        "--speed",
        type=_speed,
        default="max",
        metavar="X|max",
        help="MAVLink runs: simulator real-time factor cap (default max)",
    )
    p.add_argument(
        "--attach",
        action="store_true",
        help="MAVLink runs: use the processes already running at --connect instead of starting them",
    )
    add_connect(p)


def scenario_controllers(args) -> tuple[str, ...]:
    """The controllers a scenario run flies: ``--controller`` (a tuple), every one for ``--all``
    with a NAME|FILE (the one scenario with every controller), else paper."""
    if args.controller:
        return args.controller
    return CONTROLLER_NAMES if args.all and args.name else ("paper",)


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        if not args.all and not args.name:
            raise UsageError("give NAME|FILE or --all")
        controllers = scenario_controllers(args)
        if args.all and not args.name and args.report is None:
            raise UsageError("--all needs --report DIR")
        if len(controllers) > 1 and args.report is None:
            raise UsageError("several controllers (--all or --controller a,b,...) need --report DIR")
        if (args.all or len(controllers) > 1) and args.attach:
            raise UsageError("--all and several controllers start their own processes; they cannot --attach")
        params = parse_params(args.param)
        attach = connect_url(args) if args.attach else None

        def progress(label):
            def say(text):
                err.write(f"{label}: {text}\n")
                err.flush()

            return say

        if args.name and len(controllers) > 1:
            scenario = load(args.name, args.duration)
            return _run_all(args, params, out, err, progress, (scenario,), controllers, diverged_fails=True)
        if not args.all:
            from gcs_tools.report import brief_lines

            scenario = load(args.name, args.duration)
            controller = controllers[0]
            log, paths = run_one(
                scenario,
                controller,
                report_dir=args.report,
                rate_hz=args.rate,
                speed=args.speed,
                params=params,
                attach_url=attach,
                plots=not args.no_plots,
                progress=progress(f"{scenario.name} / {controller}"),
                signing_key_file=getattr(args, "signing_key", None),
                attach_sysid=getattr(args, "sysid", None),
            )
            rtf = {"realtime_factor": log.metadata.get("realtime_factor")}
            out.writelines(line + "\n" for line in brief_lines(log, scenario, extra=rtf))
            if paths:
                out.write(f"report: {paths['summary']}\n")
                if not args.no_plots:
                    out.write(f"plots: {Path(paths['summary']).parent}\n")
                out.write(f"log: {paths['tlog']}\n")
            return EXIT_FAILED if log.diverged else EXIT_OK
        return _run_all(args, params, out, err, progress)

    return guarded("scenario", body, out, err)


def _run_all(args, params, out, err, progress, scenarios=None, controllers=None, diverged_fails=False) -> int:
    """Each of ``scenarios`` (default: every one, ``--all``) with each of ``controllers`` (default:
    ``--controller``'s, else every one), through the processes, and their comparison."""
    from gcs_tools.commands.scenario_compare import fly_runs

    def fly(scenario, controller, sub, label):
        log, _ = run_one(
            scenario, controller, report_dir=sub, rate_hz=args.rate, speed=args.speed, params=params,
            plots=not args.no_plots, progress=progress(label), signing_key_file=getattr(args, "signing_key", None),
        )  # fmt: skip
        return log

    controllers = controllers or args.controller or CONTROLLER_NAMES
    if scenarios is None:
        scenarios = [load(name, args.duration) for name in ALL_SCENARIOS]
    runs = [(sc, c) for sc in scenarios for c in controllers]
    return fly_runs(runs, args.report, fly, out, err, plots=not args.no_plots, diverged_fails=diverged_fails)


__all__ = ["add_mavlink_arguments", "run", "run_one", "load", "ALL_SCENARIOS"]
