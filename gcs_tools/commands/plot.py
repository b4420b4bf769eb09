"""``sitl-gcs plot LOG [--out DIR]``: the paper's figure set and the report from a recorded log.

Without ``--out`` they go to ``LOG_report/`` beside LOG (``run.tlog`` -> ``run_report/``).

LOG is a ``.tlog`` (the autopilot's, ``record``'s or a scenario report's ``run.tlog``) or a run
log ``.npz``. With ``--scenario NAME|FILE`` the metrics and claims are those of that scenario
(x_d(t) from it); else the path comes from the uploaded setpoints in the log.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from gcs_tools.commands._common import EXIT_OK, UsageError, guarded, positive_float


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    p.add_argument("log", type=Path, metavar="LOG", help=".tlog or run_log .npz")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="write figures and report here (default: LOG_report/ beside LOG)",
    )
    p.add_argument("--scenario", default=None, metavar="NAME|FILE", help="the scenario the log flew")
    p.add_argument(
        "--rate", type=positive_float, default=None, metavar="HZ", help="control rate (default: inferred from the log)"
    )


def default_out(log_path: Path) -> Path:
    """``LOG_report/`` beside the log (the suffix dropped)."""
    return log_path.with_name(f"{log_path.stem}_report")


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from gcs_tools.log_to_runlog import tlog_to_runlog
        from gcs_tools.report import write_report
        from gcs_tools.run_log import RunLog

        path: Path = args.log
        if not path.is_file():
            raise UsageError(f"{path}: no such file")
        scenario = None
        if args.scenario:
            from simulator.scenario import load_scenario

            scenario = load_scenario(args.scenario)
        if path.suffix == ".npz":
            log = RunLog.load_npz(path)
        else:
            t_end = scenario.duration_s if scenario is not None else None
            log = tlog_to_runlog(path, scenario, control_rate_hz=args.rate, t_end_s=t_end)
        out_dir = args.out if args.out is not None else default_out(path)
        paths = write_report(log, scenario, out_dir)
        err.write(f"plot: figures and report in {out_dir}/\n")
        figures = sorted(str(p) for k, p in paths.items() if k.startswith("plot_"))
        out.write(f"report: {paths['summary']}\n")
        for f in figures:
            out.write(f"  {f}\n")
        return EXIT_OK

    return guarded("plot", body, out, err)


__all__ = ["add_arguments", "run", "default_out"]
