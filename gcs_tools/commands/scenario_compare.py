"""``sitl-gcs scenario NAME|FILE --controller paper,lee,pid`` (or ``all``, or ``--all`` with a
NAME|FILE): one scenario flown by several controllers, in process or through the processes, each
run's report in ``DIR/<scenario>/<controller>``, and one comparison in ``DIR``: a table of every
run's metrics and claims and the controllers' signals overlaid (:func:`gcs_tools.report.write_comparison`).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from gcs_tools.commands._common import EXIT_FAILED, EXIT_OK


def controller_list(text: str) -> tuple[str, ...]:
    """argparse type: 'paper', 'paper,lee,pid' or 'all' -> the controller names, in order, once each."""
    names = CONTROLLER_NAMES if text.strip() == "all" else tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CONTROLLER_NAMES]
    if bad or not names:
        raise argparse.ArgumentTypeError(
            f"{text!r}: give one or more of {', '.join(CONTROLLER_NAMES)} separated by commas, or all"
        )
    return tuple(dict.fromkeys(names))


def fly_runs(runs_to_fly, root: Path, fly: Callable, out: TextIO, err: TextIO, *, plots: bool,
             diverged_fails: bool = True, clock: Callable[[], float] = time.perf_counter) -> int:  # fmt: skip
    """Fly each (scenario, controller) of ``runs_to_fly`` (``fly(scenario, controller, report_dir,
    label)`` -> run log, its report written there), then write the comparison into ``root``. Exit
    1 when a run raised, or (``diverged_fails``) diverged; the others' reports are kept. ``clock``:
    the wall time of each run and of all."""
    from gcs_tools.report import write_comparison

    runs_to_fly = list(runs_to_fly)
    runs, failed = [], []
    t_all = clock()
    for k, (scenario, controller) in enumerate(runs_to_fly, 1):
        label = f"[{k}/{len(runs_to_fly)}] {scenario.name} / {controller}"
        sub = root / scenario.name / controller
        t0 = clock()
        try:
            log = fly(scenario, controller, sub, label)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # one failed run must not lose the others' reports
            err.write(f"{label}: FAILED: {type(exc).__name__}: {exc}\n")
            failed.append((scenario.name, controller, f"{type(exc).__name__}: {exc}"))
            continue
        runs.append((scenario, controller, log, sub, clock() - t0))
    wall_s = clock() - t_all
    paths = write_comparison(runs, root, failed=failed, plots=plots, wall_time_s=wall_s)
    out.write(f"comparison: {paths['summary']}\n")
    err.write(f"all runs: {wall_s:.1f} s wall\n")
    diverged = [c for _, c, log, _, _ in runs if log.diverged]
    if diverged:
        err.write(f"diverged: {', '.join(diverged)}\n")
    return EXIT_FAILED if failed or (diverged_fails and diverged) else EXIT_OK


def fly_controllers(scenario, controllers, root: Path, fly: Callable, out: TextIO, err: TextIO, *,
                    plots: bool) -> int:  # fmt: skip
    """:func:`fly_runs` of ``scenario`` with each controller (a diverged run fails the command)."""
    return fly_runs([(scenario, c) for c in controllers], root, fly, out, err, plots=plots)
