"""Runs side by side in one self-contained HTML file (``sitl-gcs compare``, and every report's
``report.html``): the tracks from above and from the side with the asked x_d(t), the track error,
attitude error, speed and altitude against time (mass changes and a divergence marked), and the
metric and claim tables with one column per run.

A run is a report folder (``metrics.json`` + ``run_log.npz``, what ``sitl-gcs scenario --report``
writes), a folder holding such reports (``--controller all`` or ``--all``: each one a run), a
``run_log.npz``, or a ``.tlog`` (read by :func:`gcs_tools.log_to_runlog.tlog_to_runlog`; its metrics
are computed without a scenario, so the path metrics are '-').

The file needs no network: the scripts (``static/plot.js``, ``static/compare.js``), the style
and the data (decimated to :data:`MAX_POINTS` per run) are inside it.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from gcs_tools.run_log import RunLog, RunLogError, jsonable, run_title

MAX_POINTS = 2500  # per run and signal: enough for the eye, keeps four runs well under a few MB
MASS_STEP_KG = 1e-3
METRICS_NAME, RUN_LOG_NAME = "metrics.json", "run_log.npz"  # as gcs_tools.report writes them


@dataclass
class Run:
    """One run: its log, metrics and claims (dicts as in ``metrics.json``), and where it came from."""

    label: str
    log: RunLog
    metrics: dict[str, Any]
    claims: list[dict] = field(default_factory=list)
    source: str = ""


def _report_run(folder: Path) -> Run:
    doc = json.loads((folder / METRICS_NAME).read_text())
    log = RunLog.load_npz(folder / RUN_LOG_NAME)
    return Run(run_title(log.metadata), log, doc.get("metrics") or {}, doc.get("claims") or [], str(folder))


def load_runs(path: str | Path) -> list[Run]:
    """The run(s) at ``path`` (module docstring); RunLogError naming what is wrong."""
    from gcs_tools.metrics import compute_metrics

    path = Path(path)
    if path.is_dir():
        if (path / METRICS_NAME).is_file() and (path / RUN_LOG_NAME).is_file():
            return [_report_run(path)]
        found = sorted(p.parent for p in path.rglob(METRICS_NAME) if (p.parent / RUN_LOG_NAME).is_file())
        if not found:
            raise RunLogError(f"{path}: no report in it ({METRICS_NAME} with {RUN_LOG_NAME})")
        return [_report_run(p) for p in found]
    if not path.is_file():
        raise RunLogError(f"{path}: no such file or folder")
    if path.suffix == ".npz":
        if path.name == RUN_LOG_NAME and (path.parent / METRICS_NAME).is_file():
            return [_report_run(path.parent)]
        log = RunLog.load_npz(path)
    elif path.suffix == ".tlog":
        from gcs_tools.log_to_runlog import tlog_to_runlog

        log = tlog_to_runlog(path)
    else:
        raise RunLogError(f"{path}: expected a report folder, a {RUN_LOG_NAME} or a .tlog")
    if len(log) == 0:
        raise RunLogError(f"{path}: the run has no rows")
    return [Run(run_title(log.metadata), log, compute_metrics(log), [], str(path))]


def unique_labels(runs: list[Run]) -> None:
    """Two runs of one title get their source folder's name after it."""
    seen: dict[str, int] = {}
    for r in runs:
        seen[r.label] = seen.get(r.label, 0) + 1
    for r in runs:
        if seen[r.label] > 1:
            r.label = f"{r.label} ({Path(r.source).name or r.source})"


def _round(a: np.ndarray, digits: int = 4) -> list:
    """A JSON list: NaN as None, rounded to ``digits`` decimals (the file stays small)."""
    out = np.round(np.asarray(a, dtype=float), digits).tolist()
    return [None if (v is None or not math.isfinite(v)) else v for v in out]


def run_data(run: Run, max_points: int = MAX_POINTS) -> dict:
    """The signals the page draws (decimated), frames and units in the names."""
    log = run.log
    n = len(log)
    idx = np.unique(np.linspace(0, n - 1, min(n, max_points)).round().astype(int)) if n else np.zeros(0, int)
    x = log.position_ned_m[idx]
    xd = log.x_desired_ned_m[idx]
    events = []
    mass = log.mass_true_kg
    if n > 1:
        steps = np.nonzero(np.abs(np.diff(mass)) > MASS_STEP_KG)[0]
        events += [[float(log.t_s[k + 1]), f"mass {mass[k]:g} -> {mass[k + 1]:g} kg"] for k in steps[:20]]
    if log.diverged and log.metadata.get("diverge_t_s") is not None:
        events.append([float(log.metadata["diverge_t_s"]), "diverged"])
    return {
        "label": run.label,
        "t_s": _round(log.t_s[idx], 3),
        "north_m": _round(x[:, 0]),
        "east_m": _round(x[:, 1]),
        "up_m": _round(-x[:, 2]),
        "north_d_m": _round(xd[:, 0]),
        "east_d_m": _round(xd[:, 1]),
        "up_d_m": _round(-xd[:, 2]),
        "track_err_m": _round(np.linalg.norm(x - xd, axis=1)),
        "att_err_rad": _round(log.att_err_rad[idx]),
        "speed_m_s": _round(np.linalg.norm(log.velocity_ned_m_s[idx], axis=1)),
        "events": events,
    }


def _e(text: Any) -> str:
    return html.escape("" if text is None else str(text))


def _runs_table(runs: list[Run]) -> str:
    rows = ["<tr><th>#</th><th>run</th><th>from</th><th>simulated [s]</th><th>rows</th></tr>"]
    for k, r in enumerate(runs):
        rows.append(
            f'<tr><td><span class="swatch" data-run="{k}"></span>{k + 1}</td><td>{_e(r.label)}</td>'
            f"<td>{_e(r.source)}</td><td>{r.log.duration_s:.2f}</td><td>{len(r.log)}</td></tr>"
        )
    return '<table class="runs">' + "".join(rows) + "</table>"


def _metrics_table(runs: list[Run]) -> str:
    from gcs_tools.metrics import METRIC_DOCS
    from gcs_tools.report import metric_text

    names = [m for m in METRIC_DOCS if any(r.metrics.get(m) is not None for r in runs)]
    head = "<tr><th>metric</th>" + "".join(f"<th>{k + 1}. {_e(r.label)}</th>" for k, r in enumerate(runs)) + "</tr>"
    rows = [head]
    for m in names:
        cells = "".join(f"<td>{_e(metric_text(m, r.metrics))}</td>" for r in runs)
        rows.append(f'<tr><td title="{_e(METRIC_DOCS[m][1])}">{_e(m)}</td>{cells}</tr>')
    return '<table class="metrics">' + "".join(rows) + "</table>"


def _claims_table(runs: list[Run]) -> str:
    from gcs_tools.report import measured_text

    keys: list[tuple[str, str]] = []
    by_run: list[dict] = []
    for r in runs:
        mine = {}
        for c in r.claims:
            key = (str(c.get("figure", "")), str(c.get("text", "")))
            if key not in keys:
                keys.append(key)
            mine[key] = c
        by_run.append(mine)
    if not keys:
        return "<p>No claims: none of these runs is a scenario of the paper's with claims.</p>"
    head = "<tr><th>figure</th><th>claim</th>" + "".join(f"<th>{k + 1}.</th>" for k in range(len(runs))) + "</tr>"
    rows = [head]
    for key in keys:
        cells = []
        for mine in by_run:
            c = mine.get(key)
            if c is None:
                cells.append("<td>-</td>")
                continue
            verdict = {True: "holds", False: "fails", None: "n/a"}[c.get("holds")]
            measured = measured_text(c.get("measured"), c.get("unit", ""))
            cells.append(f'<td class="{verdict}">{verdict} ({_e(measured)})</td>')
        rows.append(f"<tr><td>{_e(key[0])}</td><td>{_e(key[1])}</td>{''.join(cells)}</tr>")
    return '<table class="claims">' + "".join(rows) + "</table>"


def _static(name: str) -> str:
    return (resources.files("gcs_tools.view") / "static" / name).read_text(encoding="utf-8")


def _inline_script(text: str) -> str:
    return text.replace("</", "<\\/")  # nothing inside may close the <script> element


def render(runs: list[Run], title: str) -> str:
    """The whole HTML document of ``runs``."""
    data = json.dumps(jsonable([run_data(r) for r in runs]), separators=(",", ":"), allow_nan=False)
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{_e(title)}</title>
<style>{_static("compare.css")}</style></head>
<body>
<h1>{_e(title)}</h1>
<p class="note">Made by <code>sitl-gcs compare</code>; self-contained (scripts and data inside: opens offline).
Dashed lines: the asked x_d(t); vertical dashed lines: events (mass changes, divergence).</p>
{_runs_table(runs)}
<div class="grid"><canvas id="top"></canvas><canvas id="side"></canvas>
<canvas id="c-track"></canvas><canvas id="c-att"></canvas>
<canvas id="c-speed"></canvas><canvas id="c-alt"></canvas></div>
<h2>Metrics</h2>
{_metrics_table(runs)}
<h2>Claims of the paper</h2>
{_claims_table(runs)}
<script type="application/json" id="runs">{_inline_script(data)}</script>
<script>{_inline_script(_static("plot.js"))}</script>
<script>{_inline_script(_static("compare.js"))}</script>
</body></html>
"""


def write_html(runs: list[Run], out: str | Path, title: str | None = None) -> Path:
    """Write the comparison of ``runs`` to ``out``; returns the path."""
    if not runs:
        raise RunLogError("nothing to compare: no runs")
    unique_labels(runs)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    title = title or (runs[0].label if len(runs) == 1 else f"{len(runs)} runs compared")
    out.write_text(render(runs, title), encoding="utf-8")
    return out


__all__ = ["Run", "load_runs", "run_data", "render", "write_html", "MAX_POINTS"]
