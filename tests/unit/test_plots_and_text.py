"""Results read at a glance: the figures (a top-down x-y plot, a marker and label at each event,
plain axes over a minimum span, titles from the log's metadata), found in the matplotlib figure
objects rather than in pixels; the printed numbers with their units, the path/track legend,
'never' for a settle time that never came."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from gcs_tools.claims import evaluate_claims, evaluate_comparisons
from gcs_tools.claims.base import OURS
from gcs_tools.metrics import compute_metrics
from gcs_tools.plots import EVENT_GID, MIN_SPAN, run_events, run_figures
from gcs_tools.report import ERROR_LEGEND, brief_lines, summary_markdown
from gcs_tools.run_log import RunLogBuilder
from simulator.scenario import load_scenario

RATE_HZ = 50.0


def _log(t, x, xd, mass, metadata, att=None):
    b = RunLogBuilder(capacity=len(t), n_motors=4, metadata=metadata)
    v = np.gradient(x, t, axis=0)
    for i, ti in enumerate(t):
        b.append(
            t_s=ti,
            position_ned_m=x[i],
            velocity_ned_m_s=v[i],
            q_wxyz=(1.0, 0.0, 0.0, 0.0),
            omega_frd_rad_s=(0.0, 0.0, 0.0),
            x_desired_ned_m=xd[i],
            x_ref_ned_m=xd[i],
            att_err_rad=1e-5 if att is None else att[i],
            thrust_n=39.2,
            motor_speeds_rad_s=(800.0,) * 4,
            mass_true_kg=mass[i],
            tether_tension_n=0.0,
        )
    return b.build()


@pytest.fixture(scope="module")
def hover():
    """A hand-recorded hover: micrometre wobble around z = -3.46923 m, a mass change at 2.5 s."""
    t = np.arange(0.0, 5.0, 1.0 / RATE_HZ)
    x = np.zeros((len(t), 3))
    x[:, 2] = -3.46923 + 1e-6 * np.sin(7.0 * t)
    x[:, 0] = 1e-6 * np.cos(5.0 * t)
    xd = np.tile([0.0, 0.0, -3.46923], (len(t), 1))
    mass = np.where(t < 2.5, 4.0, 6.0)
    meta = {"source": "mavlink-tlog", "tlog": "/tmp/hand.tlog", "sample_rate_hz": RATE_HZ, "controller": "lee"}
    return _log(t, x, xd, mass, meta)


@pytest.fixture(scope="module")
def circle():
    """paper-2c's circle flown 0.4 s behind its schedule (large track error, small path error)."""
    sc = load_scenario("paper-2c")
    w, r = sc.trajectory.omega_rad_s, sc.trajectory.radius_m
    t = np.arange(0.0, sc.duration_s + 1e-9, 1.0 / RATE_HZ)

    def on_circle(tt):
        return np.column_stack([r * np.cos(w * tt), r * np.sin(w * tt), np.zeros_like(tt)])

    mass = np.where(t < 5.0, 4.0, 6.0)
    meta = {"scenario": "paper-2c", "controller": "paper", "control_rate_hz": RATE_HZ}
    att = 0.2 * np.exp(-t)
    return sc, _log(t, on_circle(np.maximum(t - 0.4, 0.0)), on_circle(t), mass, meta, att)


def _drawn(fig):
    FigureCanvasAgg(fig).draw()  # ticks, offsets and limits are settled at draw time
    return fig


def _event_lines(ax):
    return [line for line in ax.get_lines() if line.get_gid() == EVENT_GID]


def _event_texts(ax):
    return [t.get_text() for t in ax.texts if t.get_gid() == EVENT_GID]


def test_xy_figure_is_a_top_down_view_with_the_reference_circle(circle):
    sc, log = circle
    figs = run_figures(log, sc)
    assert {"position", "xy", "velocity", "attitude_error"} <= set(figs)
    ax = _drawn(figs["xy"]).axes[0]
    assert ax.get_xlabel() == "y (east) [m]" and ax.get_ylabel() == "x (north) [m]"
    assert ax.get_aspect() == 1.0  # equal: a circle looks round
    ref = [line for line in ax.get_lines() if line.get_label() == "circle r = 2 m"]
    assert len(ref) == 1
    east, north = ref[0].get_data()
    np.testing.assert_allclose(np.hypot(east, north), 2.0, atol=1e-12)
    flown = [line for line in ax.get_lines() if line.get_label() == "x"][0]
    np.testing.assert_allclose(flown.get_data()[0], log.position_ned_m[:, 1])  # east on the horizontal axis


def test_scenario_events_are_marked_in_every_time_plot(circle):
    sc, log = circle
    assert run_events(log, sc) == [(5.0, "mass 6 kg")]
    figs = run_figures(log, sc)
    for name in ("position", "velocity", "attitude_error"):
        axes = figs[name].axes
        for ax in axes:
            lines = _event_lines(ax)
            assert len(lines) == 1 and lines[0].get_xdata()[0] == 5.0, name
        assert _event_texts(axes[0]) == ["mass 6 kg"], name
    assert _event_texts(figs["xy"].axes[0]) == ["t = 5 s: mass 6 kg"]


def test_a_log_without_scenario_marks_its_recorded_mass_change(hover):
    events = run_events(hover)
    assert events == [(pytest.approx(2.5), "mass 6 kg")]
    ax = run_figures(hover)["position"].axes[0]
    assert len(_event_lines(ax)) == 1 and _event_texts(ax) == ["mass 6 kg"]


def test_hover_axes_have_no_offset_and_a_minimum_span(hover):
    figs = {k: _drawn(f) for k, f in run_figures(hover).items()}
    for name, fig in figs.items():
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                assert axis.get_offset_text().get_text() == "", (name, axis.get_offset_text().get_text())
                labels = [t.get_text() for t in axis.get_ticklabels()]
                assert not any("e-" in s or "e+" in s or "\u00d7" in s for s in labels), (name, labels)
    for ax in figs["position"].axes:
        lo, hi = ax.get_ylim()
        assert hi - lo >= MIN_SPAN["m"] - 1e-12
    lo, hi = figs["position"].axes[2].get_ylim()
    assert lo < -3.46923 < hi


def test_titles_come_from_the_logs_metadata(hover, circle):
    title = run_figures(hover)["position"].axes[0].get_title()
    assert "recorded hand.tlog / lee" in title and "unknown" not in title
    sc, log = circle
    assert run_figures(log, sc)["xy"].axes[0].get_title().startswith("paper-2c / paper: ")


NUMBER_WITH_UNIT = r"-?\d[\d.]*(e[-+]\d+)? (?:s|m/s|m|rad/s|rad|deg|N|kg|%)(?![\w/])"


def test_printed_lines_carry_units_legend_and_never(circle):
    sc, log = circle
    lines = brief_lines(log, sc, extra={"realtime_factor": 52.4})
    metrics_line, legend = lines[0], lines[1]
    assert "pos_settle_s=never" in metrics_line  # 0.4 s behind x_d(t): never within 0.05 m
    assert "track_err_final_m=" in metrics_line and re.search(r"track_err_final_m=[\d.]+ m ", metrics_line)
    assert re.search(r"speed_final_mps=[\d.]+ m/s", metrics_line) and "realtime_factor=52.4x" in metrics_line
    assert "nearest point of the path" in legend and "scheduled point x_d(t)" in legend and "never" in legend
    claims = lines[2:]
    assert claims and all(re.search(r": measured (n/a|" + NUMBER_WITH_UNIT + ")", c) for c in claims), claims
    speed = [c for c in claims if "effect on speed" in c]
    assert len(speed) == 1 and re.search(r"measured [\d.e-]+ %", speed[0]), speed


def test_summary_has_the_legend_and_never(circle, tmp_path):
    sc, log = circle
    m = compute_metrics(log, sc)
    md = summary_markdown(log, m, evaluate_claims(sc, "paper", m, log.metadata), {})
    assert ERROR_LEGEND[1:] in md
    assert "| pos_settle_s | never | s |" in md
    assert re.search(r"\| Fig\. 9 \| the mass change has almost no effect on speed .*\| [\d.e-]+ % \|", md)


@pytest.mark.parametrize(
    "name", ["paper-1", "paper-1-free", "paper-2a", "paper-2b", "paper-2c", "paper-3", "circle-wind-mass"]
)
def test_every_claim_has_a_unit(circle, name):
    _, log = circle
    sc = load_scenario(name)
    m = compute_metrics(log, sc)
    claims = [c for ctrl in (*OURS, "pid", "lee") for c in evaluate_claims(sc, ctrl, m, log.metadata)]
    runs = {(name, ctrl): m for ctrl in (*OURS, "pid", "lee")}
    claims += evaluate_comparisons(runs)
    assert claims
    for c in claims:
        assert c.unit, c.id
        assert c.measured is None or math.isfinite(c.measured), c.id
