"""The report of one run: ``metrics.json``, ``summary.md``, the figures and the run log.

A function of a :class:`~gcs_tools.run_log.RunLog` and its scenario only, so the in-process runner
and the MAVLink runner (from a recorded log) write the same report.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from gcs_tools.claims import Claim, evaluate_claims
from gcs_tools.metrics import METRIC_DOCS, compute_metrics
from gcs_tools.plots import plot_run
from gcs_tools.report_scenario import scenario_markdown, scenario_text
from gcs_tools.run_log import RunLog, jsonable, run_title

RUN_LOG_NAME = "run_log.npz"
METRICS_NAME = "metrics.json"
SUMMARY_NAME = "summary.md"
HTML_NAME = "report.html"  # the run's page (gcs_tools.view.compare), self-contained


def fmt(value: Any, digits: int = 4) -> str:
    """A table cell: numbers to ``digits`` significant digits, None as '-'."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


ERROR_LEGEND = (
    "path error: distance to the nearest point of the path; track error: distance to the scheduled "
    "point x_d(t), |x - x_d(t)| (the paper's law follows the path and may trail the schedule)"
)
SETTLE_LEGEND = (
    "a settle time is the time from the run's start after which the signal stays in its band to the "
    "end; never = still outside its band at the end of the run"
)
NEVER = "never"


# A settle time applies when the signal it watches exists: None then means it never settled.
_SETTLE_NEEDS = {"speed_settle_s": "speed_target_mps", "path_settle_s": "path_err_final_m"}


def never_settled(name: str, metrics: Mapping[str, Any]) -> bool:
    """``name`` is a settle time that applies to the run and never came."""
    if "_settle" not in name or metrics.get(name) is not None:
        return False
    return metrics.get(_SETTLE_NEEDS.get(name, "track_err_final_m")) not in (None, 0, 0.0)


def metric_text(name: str, metrics: Mapping[str, Any], digits: int = 4, with_unit: bool = True) -> str:
    """A metric's value for people: its unit after it (from METRIC_DOCS), 'never' for a settle
    time that never came, '-' for a metric that does not apply."""
    value = metrics.get(name)
    if value is None:
        return NEVER if never_settled(name, metrics) else "-"
    unit = METRIC_DOCS.get(name, ("", ""))[0]
    text = fmt(value, digits)
    return f"{text} {unit}" if with_unit and unit and not isinstance(value, bool) else text


def measured_text(value: float | None, unit: str) -> str:
    """A claim's measured value with its unit ('n/a' when there is none, e.g. never settled)."""
    if value is None:
        return "n/a"
    return f"{fmt(value, 3)} {unit}".rstrip()


def holds_cell(holds: bool | None, trivial: bool = False) -> str:
    if holds and trivial:
        return "holds trivially"
    return {True: "holds", False: "**fails**", None: "n/a"}[holds]


def hold_count(claims: Iterable[Claim | Mapping[str, Any]]) -> str:
    """'N of M hold.' with the trivially held ones counted apart."""
    dicts = [c.to_dict() if isinstance(c, Claim) else c for c in claims]
    n_hold = sum(1 for c in dicts if c["holds"])
    n_trivial = sum(1 for c in dicts if c["holds"] and c.get("trivial"))
    return f"{n_hold} of {len(dicts)} hold" + (f" ({n_trivial} of them trivially)." if n_trivial else ".")


def _md_escape(text: str | None) -> str:
    return "" if text is None else str(text).replace("|", "\\|").replace("\n", " ")


def claims_table(claims: Iterable[Claim | Mapping[str, Any]], with_run: bool = False) -> list[str]:
    """Markdown table rows of claims (dicts from metrics.json or :class:`Claim`)."""
    rows = []
    head = "| figure | " + ("run | " if with_run else "") + "claim | paper | measured | result | reason / note |"
    rows.append(head)
    rows.append("|" + "---|" * (head.count("|") - 1))
    for c in claims:
        c = c.to_dict() if isinstance(c, Claim) else dict(c)
        measured = measured_text(c["measured"], c["unit"])
        why = "; ".join(x for x in (c.get("reason"), c.get("note")) if x)
        run = f"{c['scenario']} / {c['controller']} | " if with_run else ""
        rows.append(
            f"| {c['figure']} | {run}{_md_escape(c['text'])} | {_md_escape(c['paper_value'])} | "
            f"{measured} | {holds_cell(c['holds'], c.get('trivial', False))} | {_md_escape(why)} |"
        )
    return rows


BRIEF_METRICS = (
    "diverged",
    "speed_final_mps",
    "path_err_final_m",
    "track_err_final_m",
    "z_err_final_m",
    "att_err_settle_s",
    "pos_settle_s",
    "pos_err_peak_m",
    "tilt_max_deg",
)


def brief_lines(run_log: RunLog, scenario, extra: Mapping[str, Any] | None = None) -> list[str]:
    """What ``sitl-gcs scenario`` prints for one run: :data:`BRIEF_METRICS` (then ``extra``) as
    ``name=value unit`` on one line, the legend of path and track error and of settle times, then
    one line per paper claim with its verdict and measured value with its unit."""
    m = compute_metrics(run_log, scenario)
    cells = [f"{k}={metric_text(k, m)}" for k in BRIEF_METRICS]
    for k, v in (extra or {}).items():
        cells.append(f"{k}={fmt(v, 3)}x" if k == "realtime_factor" and v is not None else f"{k}={fmt(v)}")
    lines = ["  ".join(cells), f"  legend: {ERROR_LEGEND}; final = mean over the last 20 %; {SETTLE_LEGEND}"]
    for c in evaluate_claims(scenario, str(run_log.metadata.get("controller")), m, run_log.metadata):
        verdict = {True: "holds", False: "FAILS", None: "n/a"}[c.holds]
        reason = f" ({c.reason})" if c.reason else ""
        lines.append(f"  [{verdict}] {c.figure} {c.text}: measured {measured_text(c.measured, c.unit)}{reason}")
    return lines


def summary_markdown(
    run_log: RunLog, metrics: Mapping[str, Any], claims: list[Claim], figures: Mapping[str, Path], scenario=None
) -> str:
    meta = run_log.metadata
    lines = [f"# Run {run_title(meta)}", ""]
    for key in (
        "scenario",
        "controller",
        "actuator",
        "control_rate_hz",
        "sample_rate_hz",
        "physics_rate_hz",
        "duration_s",
        "realtime_factor",
        "wall_time_s",
        "source",
        "params",
    ):
        if key in meta:
            lines.append(f"- {key}: {fmt(meta[key])}{'x' if key == 'realtime_factor' and meta[key] else ''}")
    for t_s, what in meta.get("injections") or ():
        lines.append(f"- failure injected at t = {fmt(t_s)} s: {what}")
    for t_s, why in meta.get("geofence_breaches") or ():
        lines.append(f"- **geofence breached** at t = {fmt(t_s)} s: {why}")
    for t_s, what in meta.get("failsafes") or ():
        lines.append(f"- the autopilot at t = {fmt(t_s)} s: **{what}**")
    if metrics.get("diverged"):
        lines.append(f"- **diverged** at t = {fmt(metrics.get('diverge_t_s'))} s: {meta.get('diverge_reason', '')}")
    if meta.get("actuator") == "ideal-wrench":
        lines.append(
            "- actuator: **idealised** (commanded thrust and torque applied directly, negative "
            "thrust allowed); no rotor can do this"
        )
    lines.append("")
    if scenario is not None:
        lines += scenario_markdown(scenario)
    lines.append("## The paper's claims")
    lines.append("")
    if claims:
        lines.append(hold_count(claims))
        lines.append("")
        lines.extend(claims_table(claims))
    else:
        lines.append("The paper makes no claim about this scenario and controller.")
    lines += ["", "## Metrics", "", f"{ERROR_LEGEND[0].upper()}{ERROR_LEGEND[1:]}; {SETTLE_LEGEND}.", ""]
    lines += ["| metric | value | unit | meaning |", "|---|---|---|---|"]
    for name, (unit, doc) in METRIC_DOCS.items():
        if name not in metrics:
            continue
        value = metrics[name]
        if value is None and not never_settled(name, metrics):
            continue  # does not apply to this run
        lines.append(f"| {name} | {metric_text(name, metrics, with_unit=False)} | {unit} | {_md_escape(doc)} |")
    lines += ["", "## Figures", ""]
    for name, path in figures.items():
        lines.append(f"![{name}]({Path(path).name})")
    lines.append("")
    lines.append(f"Run log: [{RUN_LOG_NAME}]({RUN_LOG_NAME}) (columns and metadata; `RunLog.load_npz`).")
    lines.append("")
    return "\n".join(lines)


def write_report(
    run_log: RunLog, scenario, out_dir: str | Path, *, plots: bool = True, csv: bool = False
) -> dict[str, Path]:
    """Write the report of one run into ``out_dir`` (created); returns {what: path}.

    Files: ``metrics.json`` (``metadata``, ``metrics``, ``claims``, ``files``), ``summary.md``,
    ``report.html`` (the run's page, offline), the figures (``plots=False`` skips them),
    ``run_log.npz`` and, with ``csv``, ``run_log.csv``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics = compute_metrics(run_log, scenario)
    controller = str(run_log.metadata.get("controller", ""))
    claims = evaluate_claims(scenario, controller, metrics, run_log.metadata) if scenario is not None else []
    figures = plot_run(run_log, scenario, out_dir) if plots else {}
    paths: dict[str, Path] = {"run_log": run_log.save_npz(out_dir / RUN_LOG_NAME)}
    if csv:
        paths["run_log_csv"] = run_log.save_csv(out_dir / "run_log.csv")
    paths.update({f"plot_{k}": v for k, v in figures.items()})
    doc = {
        "scenario": run_log.metadata.get("scenario"),
        "controller": controller,
        "metadata": run_log.metadata,
        "metrics": metrics,
        "claims": [c.to_dict() for c in claims],
        "files": {**{k: p.name for k, p in paths.items()}, "html": HTML_NAME},
        "scenario_file": scenario_text(scenario) if scenario is not None else None,
    }
    metrics_path = out_dir / METRICS_NAME
    metrics_path.write_text(json.dumps(jsonable(doc), indent=2, sort_keys=False) + "\n")
    paths["metrics"] = metrics_path
    summary_path = out_dir / SUMMARY_NAME
    summary_path.write_text(summary_markdown(run_log, metrics, claims, figures, scenario))
    paths["summary"] = summary_path
    from gcs_tools.view.compare import Run, write_html  # the same page as sitl-gcs compare, of one run

    run = Run(run_title(run_log.metadata), run_log, metrics, doc["claims"], str(out_dir))
    paths["html"] = write_html([run], out_dir / HTML_NAME)
    return paths


# --- the comparison of several runs (sitl-gcs scenario --all) ----------------------------------

COMPARISON_FIGURES = {
    # name: (scenario, controllers, signals, title)
    "fig4-6_case1": (
        "paper-1",
        ("paper", "pid", "lee"),
        ("att_err", "z", "speed"),
        "Case 1 (Figs. 4-6), on the 2 m tether: attitude error, z (x_d dotted), speed",
    ),
    "fig4-6_case1_free": (
        "paper-1-free",
        ("paper", "pid", "lee"),
        ("att_err", "z", "speed"),
        "Case 1 (Figs. 4-6), without the tether: attitude error, z (x_d dotted), speed",
    ),
    "fig10-11_case3": (
        "paper-3",
        ("paper", "lee"),
        ("pos_err", "att_err"),
        "Case 3 (Figs. 10-11): position error and attitude error, rotor thrust >= 0",
    ),
    "fig10-11_case3_ideal": (
        "paper-3-ideal",
        ("paper", "lee"),
        ("pos_err", "att_err"),
        "Case 3 (Figs. 10-11), IDEALISED actuator (negative thrust allowed)",
    ),
}

RUN_TABLE_KEYS = (
    ("speed_final_mps", "speed [m/s]"),
    ("speed_target_mps", "target [m/s]"),
    ("path_err_final_m", "path err [m]"),
    ("track_err_final_m", "track err [m]"),
    ("z_err_final_m", "z err [m]"),
    ("att_err_settle_s", "att<0.1 [s]"),
    ("pos_settle_s", "pos settle [s]"),
    ("pos_err_peak_m", "pos peak [m]"),
    ("lag_final_s", "lag [s]"),
    ("tilt_max_deg", "tilt max [deg]"),
    ("thrust_max_n", "thrust max [N]"),
)


def write_comparison(
    runs, out_dir: str | Path, *, failed=(), plots: bool = True, wall_time_s: float | None = None
) -> dict[str, Path]:
    """``DIR/summary.md`` and ``DIR/comparison.json`` over several runs, and ``DIR/report.html``
    (the runs overlaid, :mod:`gcs_tools.view.compare`) when they are of one scenario.

    Args:
        runs: sequence of ``(scenario, controller, run_log, report_dir, wall_s)``.
        failed: ``(scenario name, controller, message)`` of runs that raised.
        plots: also draw the side-by-side figures of the paper's comparisons.
    """
    from gcs_tools.claims import evaluate_comparisons
    from gcs_tools.plots import plot_comparison, plot_overlay

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    entries, by_run, logs = [], {}, {}
    for scenario, controller, log, sub, wall in runs:
        m = compute_metrics(log, scenario)
        claims = evaluate_claims(scenario, controller, m, log.metadata)
        by_run[(scenario.name, controller)] = m
        logs[(scenario.name, controller)] = log
        rel = os.path.relpath(Path(sub).resolve(), out_dir.resolve())
        entries.append(
            {
                "scenario": scenario.name,
                "controller": controller,
                "dir": rel,
                "wall_time_s": wall,
                "metadata": log.metadata,
                "metrics": m,
                "claims": [c.to_dict() for c in claims],
            }
        )
    comparisons = evaluate_comparisons(by_run)

    figures: dict[str, Path] = {}
    titles = {name: spec[3] for name, spec in COMPARISON_FIGURES.items()}
    if plots:
        for name, (scen, ctrls, signals, title) in COMPARISON_FIGURES.items():
            sel = {c: logs[(scen, c)] for c in ctrls if (scen, c) in logs}
            if len(sel) >= 2:
                figures[name] = plot_comparison(sel, out_dir / f"{name}.png", signals, title)
        for scen in dict.fromkeys(r[0].name for r in runs):  # every scenario flown by several controllers
            flown = [(r[1], r[2], r[0]) for r in runs if r[0].name == scen]
            if len(flown) >= 2:
                path = out_dir / f"overlay_{scen}.png"
                title = f"{scen}: {', '.join(c for c, _, _ in flown)} overlaid"
                figures[f"overlay_{scen}"] = plot_overlay({c: log for c, log, _ in flown}, path, flown[0][2],
                                                          title=title)  # fmt: skip
                titles[f"overlay_{scen}"] = title

    sources = {r[2].metadata.get("source", "in-process") for r in runs}
    where = "in process" if sources <= {"in-process"} else "through the sitl-sim and sitl-autopilot processes"
    names = list(dict.fromkeys(r[0].name for r in runs))
    heading = f"{names[0]}, {len(runs)} controllers" if len(names) == 1 else "Paper scenarios, every controller"
    lines = [f"# {heading} ({where})", ""]
    if runs:
        meta0 = runs[0][2].metadata
        lines.append(
            f"- control rate {fmt(meta0.get('control_rate_hz'))} Hz, physics rate "
            f"{fmt(meta0.get('physics_rate_hz'))} Hz, vehicle {meta0.get('vehicle', '?')}"
        )
    if wall_time_s is not None:
        lines.append(f"- {len(runs)} runs in {wall_time_s:.1f} s wall (reports and figures included)")
    lines.append(f"- {ERROR_LEGEND}; 'path err' and 'track err' are means over the last 20 % of the run.")
    lines.append(f"- {SETTLE_LEGEND[0].upper()}{SETTLE_LEGEND[1:]}.")
    lines += ["", "## Runs", ""]
    head = (
        ["scenario", "controller", "diverged"] + [h for _, h in RUN_TABLE_KEYS] + ["claims held", "sim/wall", "report"]
    )
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for e in entries:
        m = e["metrics"]
        held = sum(1 for c in e["claims"] if c["holds"])
        claims_cell = f"{held}/{len(e['claims'])}" if e["claims"] else "-"
        rtf = e["metadata"].get("realtime_factor")
        cells = [e["scenario"], e["controller"], "**yes**" if m["diverged"] else "no"]
        cells += [metric_text(k, m, 3, with_unit=False) for k, _ in RUN_TABLE_KEYS]
        cells += [claims_cell, "-" if rtf is None else f"{rtf:.0f}x", f"[report]({e['dir']}/{SUMMARY_NAME})"]
        lines.append("| " + " | ".join(cells) + " |")
    for scen, ctrl, msg in failed:
        lines.append(f"| {scen} | {ctrl} | run failed: {_md_escape(msg)} |")
    if len(names) == 1:
        lines += ["", *scenario_markdown(runs[0][0])]
    lines += ["", "## The paper's comparisons between controllers", ""]
    if comparisons:
        lines.extend(claims_table(comparisons, with_run=True))
    else:
        lines.append("(the runs they need are missing)")
    lines += ["", "## The paper's claims, run by run", ""]
    all_claims = [c for e in entries for c in e["claims"]]
    if all_claims:
        lines.append(hold_count(all_claims))
        lines.append("")
        lines.extend(claims_table(all_claims, with_run=True))
    if figures:
        lines += ["", "## Figures", ""]
        for name, path in figures.items():
            lines.append(f"### {titles[name]}")
            lines.append("")
            lines.append(f"![{name}]({path.name})")
            lines.append("")
    summary = out_dir / SUMMARY_NAME
    summary.write_text("\n".join(lines) + "\n")
    doc = {
        "runs": entries,
        "comparisons": [c.to_dict() for c in comparisons],
        "failed": [{"scenario": s, "controller": c, "error": msg} for s, c, msg in failed],
        "wall_time_s": wall_time_s,
        "figures": {k: p.name for k, p in figures.items()},
    }
    comparison = out_dir / "comparison.json"
    comparison.write_text(json.dumps(jsonable(doc), indent=2) + "\n")
    paths = {"summary": summary, "comparison": comparison, **{f"plot_{k}": p for k, p in figures.items()}}
    if entries and len({e["scenario"] for e in entries}) == 1:  # one scenario's runs: overlaid as sitl-gcs compare does
        from gcs_tools.view.compare import Run, write_html

        page = [Run(run_title(log.metadata), log, e["metrics"], e["claims"], str(sub))
                for e, (_, _, log, sub, _) in zip(entries, runs)]  # fmt: skip
        paths["html"] = write_html(page, out_dir / HTML_NAME)
    return paths
