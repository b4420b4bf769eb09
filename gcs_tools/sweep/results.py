"""The results of a sweep in its report directory.

- ``results.jsonl``: one line per finished run, appended (and flushed) as runs complete, so a
  killed sweep loses at most the runs in flight; ``--resume`` reads the ids already there (a
  torn last line is ignored). A line is ``{"task": ..., "record": ...}`` without the scenario
  data (the run id stands for it).
- ``results.parquet`` and ``results.csv``: the table, one row per run of the current sweep file
  in run order, regenerated at the end from the .jsonl: index, run_id, scenario, controller,
  every swept value (a column per key, named by the key), seed, success, error, diverge_reason,
  wall_time_s, runner, then every metric of :data:`gcs_tools.metrics.METRIC_DOCS`.

Success: not failed (no error), and every criterion of the sweep file holds; a null metric
fails its criterion.
"""

from __future__ import annotations

import csv
import json
import math
import operator
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from gcs_tools.metrics import METRIC_DOCS
from gcs_tools.sweep.expand import Task

JSONL_NAME = "results.jsonl"
PARQUET_NAME = "results.parquet"
CSV_NAME = "results.csv"
HEAD_COLUMNS = ("index", "run_id", "scenario", "controller")
TAIL_COLUMNS = ("seed", "success", "error", "diverge_reason", "wall_time_s", "runner")
# Columns that differ between two computations of the same run (the rest must not).
NONDETERMINISTIC = ("wall_time_s",)
_OPS = {"lt": operator.lt, "le": operator.le, "gt": operator.gt, "ge": operator.ge, "eq": operator.eq}


def holds(criteria: Mapping[str, Mapping[str, Any]], metrics: Mapping[str, Any]) -> bool:
    """Every ``{metric: {op: value}}`` holds for ``metrics`` (a null metric fails)."""
    for name, ops in criteria.items():
        value = metrics.get(name)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return False
        for op, ref in ops.items():
            if not _OPS[op](value, ref):
                return False
    return True


class ResultsLog:
    """``results.jsonl`` of a report directory: read what is done, append what completes."""

    def __init__(self, report_dir: str | Path):
        self.path = Path(report_dir) / JSONL_NAME

    def read(self) -> dict[str, dict]:
        """{run_id: line} of every complete line (the last of equal ids wins)."""
        done: dict[str, dict] = {}
        if not self.path.is_file():
            return done
        with self.path.open(encoding="utf-8") as f:
            for text in f:
                try:
                    line = json.loads(text)
                    done[line["record"]["run_id"]] = line
                except (ValueError, KeyError, TypeError):
                    continue  # a line torn by a kill
        return done

    def start(self, resume: bool) -> None:
        """Open for appending; without ``resume`` an old file is replaced."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a" if resume else "w", encoding="utf-8")
        if resume and self._file.tell() > 0:
            self._file.write("\n")  # a torn last line stays a line of its own

    def append(self, task: Task, record: dict) -> None:
        slim = {k: v for k, v in task.items() if k != "scenario_data"}
        self._file.write(json.dumps({"task": slim, "record": record}, default=_json_default) + "\n")
        self._file.flush()

    def close(self) -> None:
        if getattr(self, "_file", None) is not None:
            self._file.close()
            self._file = None


def _json_default(value):
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    raise TypeError(f"not JSON: {value!r}")


def _cell(value: Any) -> Any:
    """Scalars as they are; lists and mappings as JSON text (a column holds one type)."""
    if isinstance(value, (list, dict)):
        return json.dumps(value, sort_keys=True)
    return value


def build_rows(tasks: Iterable[Task], done: Mapping[str, dict], success: Mapping[str, Mapping]) -> list[dict]:
    """The table's rows, in task order, for the tasks that have a record in ``done``."""
    rows = []
    for task in tasks:
        line = done.get(task["run_id"])
        if line is None:
            continue
        rec = line["record"]
        metrics = rec.get("metrics") or {}
        row = {"index": task["index"], "run_id": task["run_id"], "scenario": task["scenario"]}
        row["controller"] = task["controller"]
        row.update({k: _cell(v) for k, v in task["values"].items()})
        row.update(
            seed=task["seed"],
            success=rec.get("error") is None and holds(success, metrics),
            error=rec.get("error"),
            diverge_reason=rec.get("diverge_reason"),
            wall_time_s=rec.get("wall_time_s"),
            runner=task["runner"],
        )
        row.update({name: metrics.get(name) for name in METRIC_DOCS})
        rows.append(row)
    return rows


def columns(swept_keys: Iterable[str]) -> list[str]:
    return [*HEAD_COLUMNS, *swept_keys, *TAIL_COLUMNS, *METRIC_DOCS]


def write_tables(rows: list[dict], swept_keys: list[str], report_dir: str | Path) -> dict[str, Path]:
    """results.parquet and results.csv of ``rows``; {'parquet': path, 'csv': path}."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(report_dir)
    names = columns(swept_keys)
    data = {}
    for name in names:
        values = [row.get(name) for row in rows]
        if any(isinstance(v, float) for v in values) and all(
            v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in values
        ):
            values = [None if v is None else float(v) for v in values]  # 1 and 1.5 in one column
        data[name] = pa.array(values) if any(v is not None for v in values) else pa.nulls(len(values), pa.float64())
    pq.write_table(pa.table(data), out / PARQUET_NAME)
    with (out / CSV_NAME).open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(names)
        for row in rows:
            writer.writerow(["" if row.get(n) is None else _csv(row.get(n)) for n in names])
    return {"parquet": out / PARQUET_NAME, "csv": out / CSV_NAME}


def _csv(value: Any) -> Any:
    return repr(value) if isinstance(value, float) else value


def read_table(path: str | Path) -> list[dict]:
    """results.parquet as a list of rows (for tests and tools)."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()
