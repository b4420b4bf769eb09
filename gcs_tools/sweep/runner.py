"""Run a sweep's tasks on Dask (or serially in this process) and keep every record.

Dask: a ``LocalCluster`` of ``workers`` worker processes with one thread each (a Python simulator
holds the GIL, so threads would not run in parallel), no dashboard, on 127.0.0.1; or an existing
cluster at ``scheduler`` (``tcp://HOST:PORT``, workers started by hand with the project
installed). Tasks go out with ``client.map(run_task, tasks, pure=False)`` and are taken back with
``as_completed`` as they finish; each record is appended to ``results.jsonl`` at once. A task
that Dask itself loses (a killed worker) becomes an error record like any failed run.
``workers=0`` runs the tasks here one after the other, without Dask (for debugging and as the
reference the parallel tables are compared with).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import TextIO

from gcs_tools.sweep.expand import Task
from gcs_tools.sweep.results import ResultsLog
from gcs_tools.sweep.run_task import run_task

PROGRESS_EVERY_S = 1.0


class Progress:
    """One status line on ``err`` (rewritten in place on a terminal, else a line per second)."""

    def __init__(self, label: str, total: int, skipped: int, err: TextIO, clock: Callable[[], float] = time.monotonic):
        self.label, self.total, self.skipped, self.err, self.clock = label, total, skipped, err, clock
        self.done = self.failed = 0
        self.t0 = clock()
        self._last = -1e9
        self._tty = bool(getattr(err, "isatty", lambda: False)())

    def update(self, record: dict) -> None:
        self.done += 1
        self.failed += record.get("error") is not None
        now = self.clock()
        if now - self._last >= PROGRESS_EVERY_S or self.done + self.skipped == self.total:
            self._last = now
            self.err.write(("\r" if self._tty else "") + self.line() + ("" if self._tty else "\n"))
            self.err.flush()

    def line(self) -> str:
        elapsed = self.clock() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = self.total - self.skipped - self.done
        eta = f", {left / rate:.0f} s left" if rate > 0 and left else ""
        skipped = f", {self.skipped} done before (--resume)" if self.skipped else ""
        return (
            f"{self.label}: {self.done + self.skipped}/{self.total} runs{skipped}, {self.failed} failed, "
            f"{rate:.2f} runs/s{eta}"
        )

    def finish(self) -> None:
        if self._tty:
            self.err.write("\n")
            self.err.flush()


def open_client(workers: int, scheduler: str | None):
    """(client, cluster or None): a Dask client of a new LocalCluster, or of ``scheduler``."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout=30), None
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def execute(
    tasks: list[Task],
    log: ResultsLog,
    progress: Progress,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    task_fn: Callable[[Task], dict] = run_task,
) -> None:
    """Run ``tasks``, appending each record to ``log`` as it completes."""
    if not tasks:
        return
    if workers == 0 and scheduler is None:
        for task in tasks:
            record = task_fn(task)
            log.append(task, record)
            progress.update(record)
        return
    from dask.distributed import as_completed

    client, cluster = open_client(workers, scheduler)
    try:
        futures = client.map(task_fn, tasks, pure=False)
        by_key = {f.key: t for f, t in zip(futures, tasks)}
        for future, result in as_completed(futures, with_results=True, raise_errors=False):
            task = by_key[future.key]
            if not isinstance(result, dict):  # Dask lost the task (a worker died): its exception
                result = lost_task_record(task, result)
            log.append(task, result)
            progress.update(result)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def lost_task_record(task: Task, error) -> dict:
    """The record of a task Dask could not run; ``error`` as ``as_completed(raise_errors=False)``
    gives it: (type, exception, traceback), or an exception (a cancelled task)."""
    exc = error[1] if isinstance(error, tuple) and len(error) == 3 else error
    return {
        "run_id": task["run_id"],
        "index": task["index"],
        "metrics": {},
        "diverge_reason": None,
        "error": f"{type(exc).__name__}: {exc}",
        "wall_time_s": None,
    }


def default_workers() -> int:
    import os

    return os.cpu_count() or 1


__all__ = ["Progress", "execute", "open_client", "default_workers"]
