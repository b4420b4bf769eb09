"""When to fail: per controller, how far a disturbance ramp goes before the run stops holding.

::

    python -m gcs_tools.sweep.when2fail reports/sweeps/when2fail     # writes when2fail.md + when2fail.png there

Reads a sweep's ``results.parquet`` whose grid has a *weakening* axis (swept from the healthy value
down, e.g. ``events[0].set.SIM_ENGINE_MUL`` 1.0 .. 0.3) and a *growing* axis (from 0 up, e.g.
``events[0].set.SIM_COM_OFS_X`` 0 .. 0.05 m). For each scenario and controller:

- the lowest value of the weakening axis held at the growing axis' first value: every value from
  the healthy one down to it succeeded (the first failure ends the ramp, as AdaptiveQuadBench's
  ``--when2fail`` stops at the first failure);
- the largest value of the growing axis held at the weakening axis' first (healthy) value, likewise;
- the figure: for every value of the growing axis, the lowest weakening value held, one line per
  controller, one panel per scenario.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from gcs_tools.sweep.results import PARQUET_NAME, read_table

WEAK_KEY = "events[0].set.SIM_ENGINE_MUL"
GROW_KEY = "events[0].set.SIM_COM_OFS_X"


def _ramp(rows: Sequence[dict], key: str, values: Sequence[float]):
    """The last of ``values`` (in ramp order) up to which every run succeeded; None if the first failed."""
    by_value = {float(r[key]): bool(r["success"]) for r in rows}
    held = None
    for v in values:
        if not by_value.get(float(v), False):
            break
        held = float(v)
    return held


def thresholds(rows: Sequence[dict], weak_key: str = WEAK_KEY, grow_key: str = GROW_KEY) -> dict:
    """``{(scenario, controller): {"weak": lowest held, "grow": largest held, "boundary": {grow value:
    lowest weak value held}}}`` (None where even the first value failed)."""
    weak_values = sorted({float(r[weak_key]) for r in rows}, reverse=True)
    grow_values = sorted({float(r[grow_key]) for r in rows})
    out: dict = {}
    for sc, ctrl in dict.fromkeys((r["scenario"], r["controller"]) for r in rows):
        mine = [r for r in rows if r["scenario"] == sc and r["controller"] == ctrl]
        boundary = {g: _ramp([r for r in mine if float(r[grow_key]) == g], weak_key, weak_values) for g in grow_values}
        at_healthy = [r for r in mine if float(r[weak_key]) == weak_values[0]]
        out[(sc, ctrl)] = {
            "weak": boundary[grow_values[0]],
            "grow": _ramp(at_healthy, grow_key, grow_values),
            "boundary": boundary,
            "weak_end": weak_values[-1],  # the ramps' last values: held there = the limit is beyond the grid
            "grow_end": grow_values[-1],
        }
    return out


def _cell(v, end, beyond: str, scale: float = 1.0, unit: str = "") -> str:
    """The threshold; ``none`` if even the first value failed; ``<= / >= end (grid end)`` if the
    whole ramp held."""
    if v is None:
        return "none"
    text = f"{v * scale:g}{unit}"
    return f"{beyond} {text} (end of the grid)" if end is not None and v == end else text


def markdown(th: dict) -> str:
    """The threshold table: a row per controller, two columns per scenario."""
    scenarios = list(dict.fromkeys(sc for sc, _ in th))
    controllers = list(dict.fromkeys(c for _, c in th))
    head = ["controller"]
    for sc in scenarios:
        head += [f"{sc}: lowest motor 1 efficiency held", f"{sc}: largest CoM offset held"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in controllers:
        cells = [c]
        for sc in scenarios:
            t = th.get((sc, c), {})
            cells += [
                _cell(t.get("weak"), t.get("weak_end"), "<="),
                _cell(t.get("grow"), t.get("grow_end"), ">=", 100.0, " cm"),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(th: dict, path: Path) -> Path:
    """Lowest efficiency held against the CoM offset, a line per controller, a panel per scenario."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    scenarios = list(dict.fromkeys(sc for sc, _ in th))
    fig = Figure(figsize=(5.0 * len(scenarios), 4.0))
    FigureCanvasAgg(fig)
    for k, sc in enumerate(scenarios):
        ax = fig.add_subplot(1, len(scenarios), k + 1)
        for (s, c), t in th.items():
            if s != sc:
                continue
            g = sorted(t["boundary"])
            # a CoM offset that fails even with a healthy motor: drawn above 1 (nothing held)
            y = [1.05 if t["boundary"][v] is None else t["boundary"][v] for v in g]
            ax.plot([100.0 * v for v in g], y, marker="o", label=c)
        ax.set_title(sc)
        ax.set_xlabel("centre-of-mass offset forward [cm]")
        ax.set_ylabel("lowest motor 1 efficiency held (1.05: none)")
        ax.set_ylim(0.25, 1.1)
        ax.invert_yaxis()
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gcs_tools.sweep.when2fail", description=__doc__.split("\n")[0])
    p.add_argument("report", type=Path, help="the sweep's report directory (results.parquet)")
    args = p.parse_args(argv)
    table = args.report / PARQUET_NAME
    if not table.is_file():
        sys.stderr.write(f"no {PARQUET_NAME} in {args.report}\n")
        return 2
    th = thresholds(read_table(table))
    text = markdown(th)
    (args.report / "when2fail.md").write_text(text, encoding="utf-8")
    figure(th, args.report / "when2fail.png")
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
