"""``sitl-gcs sweep SPEC.yaml --report DIR``: a Monte-Carlo sweep on Dask (:mod:`gcs_tools.sweep`).

Every run of the sweep file (scenarios x controllers x grid points x random samples) is checked
before anything runs, then flown on a LocalCluster of ``--workers`` processes (default: the CPU
count; 0: serially in this process, without Dask) or on the cluster at ``--scheduler``; by
default in process, with ``--through-processes`` each run through its own ``sitl-sim`` +
``sitl-autopilot`` pair over MAVLink. DIR gets results.jsonl (as runs complete),
results.parquet, results.csv, summary.md and the figures; ``--resume`` skips the runs already in
DIR. Exit status: 0 all runs flew (whether or not they met the success criteria), 1 some run
failed to fly, 2 a bad sweep file.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from gcs_tools.commands._common import EXIT_FAILED, EXIT_OK, UsageError, guarded
from gcs_tools.commands.scenario_compare import controller_list


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {n}")
    return n


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", type=Path, metavar="SPEC.yaml", help="the sweep file (docs/sweeps.md)")
    p.add_argument("--report", type=Path, required=True, metavar="DIR", help="results and summary go here")
    p.add_argument(
        "--workers",
        type=_workers,
        default=None,
        metavar="N",
        help="LocalCluster worker processes, one thread each (default: the CPU count; 0: serially here, no Dask)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="use the Dask cluster of this scheduler (dask scheduler / dask worker) instead of a LocalCluster",
    )
    p.add_argument(
        "--through-processes",
        action="store_true",
        help="each run starts its own sitl-sim + sitl-autopilot pair and flies over MAVLink (default: in process)",
    )
    p.add_argument("--resume", action="store_true", help="skip the runs whose results are already in DIR")
    p.add_argument(
        "--controller",
        type=controller_list,
        default=None,
        metavar="C[,C...]",
        help="fly these controllers instead of the file's `controllers:` (names, plugins' names or "
        "package.module:Class, docs/plugins.md)",
    )


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from gcs_tools.sweep import run_sweep
        from gcs_tools.sweep.runner import default_workers

        if args.scheduler is not None and args.workers is not None:
            raise UsageError("--workers starts a LocalCluster; with --scheduler the cluster has its own workers")
        if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://")):
            raise UsageError(f"--scheduler must be an address like tcp://HOST:8786, got {args.scheduler!r}")
        workers = default_workers() if args.workers is None else args.workers
        spec = args.spec
        if getattr(args, "controller", None):
            import dataclasses

            from gcs_tools.sweep.spec import load_spec

            spec = dataclasses.replace(load_spec(spec), controllers=tuple(args.controller))
        result = run_sweep(
            spec,
            args.report,
            workers=workers,
            scheduler=args.scheduler,
            through_processes=args.through_processes,
            resume=args.resume,
            err=err,
        )
        rows = result["rows"]
        ok = sum(1 for r in rows if r["success"])
        failed = sum(1 for r in rows if r["error"])
        out.write(f"summary: {result['summary']}\n")
        out.write(f"results: {result['parquet']} {result['csv']}\n")
        out.write(f"{len(rows)} runs: {ok} met the success criteria, {failed} failed to fly\n")
        return EXIT_FAILED if failed else EXIT_OK

    return guarded("sweep", body, out, err)
