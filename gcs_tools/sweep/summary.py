"""``summary.md`` of a sweep and its figures (matplotlib's Agg canvas, no pyplot).

- success rates per scenario and controller, and per grid point (a column per controller);
- quantiles (5 %, 50 %, 95 %, max) of the main metrics per scenario and controller (null values,
  e.g. a settle time that never came, are counted apart);
- a heatmap per scenario over the first two grid axes, one panel per controller, of the success
  rate or of the sweep file's ``summary.heatmap`` metric (the mean over the samples and any further
  grid axes of the cell);
- the CDF of each metric of ``summary.cdf`` (the final path error by default) per controller, one
  figure per scenario; runs without a value (failed) keep the curve below 1.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gcs_tools.metrics import METRIC_DOCS
from gcs_tools.report import fmt
from gcs_tools.sweep.spec import SweepSpec

SUMMARY_NAME = "summary.md"
QUANTILES = (0.05, 0.5, 0.95)
MAX_ERRORS_LISTED = 20
DPI = 110


def _save(fig, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    return path


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)


def _value(row: dict, metric: str) -> float:
    v = row.get(metric)
    if metric == "success":
        return 1.0 if v else 0.0
    return float("nan") if v is None or isinstance(v, str) else float(v)


def _rate(rows: Sequence[dict]) -> str:
    n = len(rows)
    k = sum(1 for r in rows if r["success"])
    return f"{k}/{n} ({100.0 * k / n:.0f} %)" if n else "-"


def _label(v: Any) -> str:
    return fmt(v, 3) if isinstance(v, float) else str(v)


def _criteria_text(success: dict) -> str:
    names = {"lt": "<", "le": "<=", "gt": ">", "ge": ">=", "eq": "="}
    parts = [f"{m} {names[op]} {_label(v)}" for m, ops in success.items() for op, v in ops.items()]
    return ", ".join(f"`{p}`" for p in parts)


def heatmap(spec: SweepSpec, rows: list[dict], scenario: str, out_dir: Path) -> Path | None:
    """The heatmap figure of ``scenario`` (None without two grid axes of more than one value)."""
    from matplotlib.figure import Figure

    axes_keys = [k for k, v in spec.grid.items() if len(v) > 1][:2]
    if len(axes_keys) < 2:
        return None
    ky, kx = axes_keys
    ys, xs = spec.grid[ky], spec.grid[kx]
    metric = spec.heatmap
    ctrls = spec.controllers
    fig = Figure(figsize=(3.2 * len(ctrls) + 1.2, 3.0 + 0.12 * len(ys)), layout="constrained")
    panels = fig.subplots(1, len(ctrls), squeeze=False)[0]
    finite = [_value(r, metric) for r in rows if r["scenario"] == scenario]
    finite = [v for v in finite if math.isfinite(v)]
    vmin, vmax = (0.0, 1.0) if metric == "success" else (min(finite, default=0.0), max(finite, default=1.0))
    image = None
    for ax, ctrl in zip(panels, ctrls):
        grid = np.full((len(ys), len(xs)), np.nan)
        for (i, y), (j, x) in itertools.product(enumerate(ys), enumerate(xs)):
            cell = [
                _value(r, metric)
                for r in rows
                if r["scenario"] == scenario and r["controller"] == ctrl and r.get(ky) == y and r.get(kx) == x
            ]
            cell = [v for v in cell if math.isfinite(v)]
            grid[i, j] = np.mean(cell) if cell else np.nan
        image = ax.imshow(grid, origin="lower", aspect="auto", vmin=vmin, vmax=vmax, cmap="viridis")
        ax.set_xticks(range(len(xs)), [_label(x) for x in xs], rotation=90 if len(xs) > 8 else 0, fontsize=7)
        ax.set_yticks(range(len(ys)), [_label(y) for y in ys], fontsize=7)
        ax.set_xlabel(kx, fontsize=8)
        ax.set_title(ctrl, fontsize=9)
    panels[0].set_ylabel(ky, fontsize=8)
    unit = METRIC_DOCS.get(metric, ("", ""))[0]
    what = "success rate" if metric == "success" else f"{metric}" + (f" [{unit}]" if unit else "")
    fig.colorbar(image, ax=list(panels), label=what, shrink=0.9)
    fig.suptitle(f"{spec.name}: {scenario}, {what}", fontsize=10)
    return _save(fig, out_dir / f"heatmap_{_slug(scenario)}.png")


def cdf(spec: SweepSpec, rows: list[dict], scenario: str, out_dir: Path) -> Path | None:
    """The CDF of each metric of ``spec.cdf`` per controller for ``scenario`` (a panel each)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0 * len(spec.cdf), 3.6), layout="constrained")
    drawn = False
    for ax, metric in zip(fig.subplots(1, len(spec.cdf), squeeze=False)[0], spec.cdf):
        positive = True
        for ctrl in spec.controllers:
            mine = [r for r in rows if r["scenario"] == scenario and r["controller"] == ctrl]
            values = np.sort([v for v in (_value(r, metric) for r in mine) if math.isfinite(v)])
            if not len(values):
                continue
            drawn = True
            positive &= bool(values[0] > 0)
            frac = np.arange(1, len(values) + 1) / len(mine)
            ax.step(values, frac, where="post", label=f"{ctrl} ({len(values)}/{len(mine)} with a value)")
        if positive and ax.lines:
            ax.set_xscale("log")
        unit = METRIC_DOCS.get(metric, ("", ""))[0]
        ax.set_xlabel(f"{metric}" + (f" [{unit}]" if unit else ""))
        ax.set_ylabel("fraction of runs")
        ax.set_ylim(0, 1.02)
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
    if not drawn:
        return None
    fig.suptitle(f"{spec.name}: {scenario}, CDF per controller", fontsize=10)
    return _save(fig, out_dir / f"cdf_{_slug(scenario)}.png")


def _quantile_rows(spec: SweepSpec, rows: list[dict]) -> list[str]:
    head = "| scenario | controller | metric | 5 % | median | 95 % | max | null |"
    out = [head, "|---|---|---|---|---|---|---|---|"]
    for (scenario, _), ctrl, metric in itertools.product(spec.scenarios, spec.controllers, spec.metrics):
        mine = [r for r in rows if r["scenario"] == scenario and r["controller"] == ctrl]
        values = np.array([v for v in (_value(r, metric) for r in mine) if math.isfinite(v)])
        unit = METRIC_DOCS[metric][0]
        name = f"{metric}" + (f" [{unit}]" if unit else "")
        if not len(values):
            out.append(f"| {scenario} | {ctrl} | {name} | - | - | - | - | {len(mine)} |")
            continue
        q = [fmt(float(np.quantile(values, p)), 3) for p in QUANTILES]
        out.append(f"| {scenario} | {ctrl} | {name} | {' | '.join(q)} | {fmt(float(values.max()), 3)} | "
                   f"{len(mine) - len(values)} |")  # fmt: skip
    return out


def _grid_point_rows(spec: SweepSpec, rows: list[dict]) -> list[str]:
    keys = list(spec.grid)
    head = "| scenario | " + " | ".join(f"`{k}`" for k in keys) + " | " + " | ".join(spec.controllers) + " |"
    out = [head, "|" + "---|" * (2 + len(keys) + len(spec.controllers) - 1)]
    points = list(itertools.product(*spec.grid.values())) if keys else [()]
    for (scenario, _), point in itertools.product(spec.scenarios, points):
        here = [r for r in rows if r["scenario"] == scenario and all(r.get(k) == v for k, v in zip(keys, point))]
        cells = [_rate([r for r in here if r["controller"] == c]) for c in spec.controllers]
        out.append(f"| {scenario} | " + " | ".join(_label(v) for v in point) + (" | " if keys else "")
                   + " | ".join(cells) + " |")  # fmt: skip
    return out


def write_summary(spec: SweepSpec, rows: list[dict], out_dir: str | Path, *, n_tasks: int, info: dict) -> Path:
    """Write ``summary.md`` and the figures into ``out_dir``; returns the summary's path."""
    out_dir = Path(out_dir)
    n_err = sum(1 for r in rows if r["error"])
    n_div = sum(1 for r in rows if r.get("diverged"))
    lines = [f"# Sweep `{spec.name}`", ""]
    lines.append(f"- {len(rows)} of {n_tasks} runs recorded; {n_err} failed to fly (error), {n_div} diverged")
    lines.append(f"- scenarios: {', '.join(s for s, _ in spec.scenarios)}; controllers: {', '.join(spec.controllers)}")
    if spec.fixed:
        lines.append("- set in every run: " + ", ".join(f"`{k}` = {v!r}" for k, v in spec.fixed.items()))
    for key, values in spec.grid.items():
        lines.append(f"- grid `{key}`: {', '.join(_label(v) for v in values)}")
    for key, (kind, args) in spec.random.items():
        lines.append(f"- random `{key}`: {kind} {args}")
    lines.append(f"- {spec.samples} sample(s) per grid point, seed {spec.seed}")
    lines.append(f"- success: {_criteria_text(spec.success)} (and no error)")
    lines += [f"- {k}: {v}" for k, v in info.items()]
    lines += ["", "## Success rate per controller", "", "| scenario | controller | success | diverged | errors |"]
    lines.append("|---|---|---|---|---|")
    for (scenario, _), ctrl in itertools.product(spec.scenarios, spec.controllers):
        mine = [r for r in rows if r["scenario"] == scenario and r["controller"] == ctrl]
        div = sum(1 for r in mine if r.get("diverged"))
        err = sum(1 for r in mine if r["error"])
        lines.append(f"| {scenario} | {ctrl} | {_rate(mine)} | {div} | {err} |")
    if spec.grid:
        lines += ["", "## Success rate per grid point", "", *_grid_point_rows(spec, rows)]
    lines += ["", "## Quantiles of the main metrics", "", *_quantile_rows(spec, rows), ""]
    figures = []
    for scenario, _ in spec.scenarios:
        for make in (heatmap, cdf):
            path = make(spec, rows, scenario, out_dir)
            if path is not None:
                figures.append(path)
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{p.stem}]({p.name})" for p in figures]
        lines.append("")
    errors = [r for r in rows if r["error"]]
    if errors:
        lines += ["## Runs that failed to fly", "", "| index | run id | scenario | controller | error |"]
        lines.append("|---|---|---|---|---|")
        for r in errors[:MAX_ERRORS_LISTED]:
            text = str(r["error"]).replace("|", "\\|").replace("\n", " ")
            lines.append(f"| {r['index']} | {r['run_id']} | {r['scenario']} | {r['controller']} | {text} |")
        if len(errors) > MAX_ERRORS_LISTED:
            lines.append(f"\n({len(errors) - MAX_ERRORS_LISTED} more in results.csv)")
        lines.append("")
    path = out_dir / SUMMARY_NAME
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
