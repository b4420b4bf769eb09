"""The report of one run: every file is written, metrics.json parses, the run log round-trips."""

import dataclasses
import json

import numpy as np
import pytest

from gcs_tools.report import write_comparison, write_report
from gcs_tools.run_log import RunLog, RunLogError
from gcs_tools.runners.inprocess import run_scenario
from simulator.scenario import load_scenario

REQUIRED_METRICS = (
    "diverged",
    "speed_final_mps",
    "path_err_final_m",
    "track_err_final_m",
    "z_err_peak_m",
    "z_err_final_m",
    "att_err_settle_s",
    "att_err_final_rad",
    "pos_err_peak_m",
    "pos_settle_s",
    "tilt_max_deg",
    "motor_speed_max_rad_s",
    "tether_tension_max_n",
    "speed_target_mps",
)


@pytest.fixture(scope="module")
def short_runs():
    out = {}
    for name in ("paper-2c", "paper-3"):
        sc = load_scenario(name)
        sc = dataclasses.replace(sc, duration_s=6.0 if name == "paper-2c" else 2.0)
        out[name] = (sc, run_scenario(sc, "paper"))
    return out


def test_report_writes_every_file(short_runs, tmp_path):
    sc, log = short_runs["paper-2c"]
    paths = write_report(log, sc, tmp_path / "r", csv=True)
    for key in (
        "metrics",
        "summary",
        "run_log",
        "run_log_csv",
        "plot_position",
        "plot_velocity",
        "plot_attitude_error",
    ):
        assert paths[key].is_file() and paths[key].stat().st_size > 0, key
    assert paths["plot_position"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads(paths["metrics"].read_text())
    assert set(REQUIRED_METRICS) <= set(doc["metrics"])
    assert doc["metadata"]["scenario"] == "paper-2c" and doc["controller"] == "paper"
    assert doc["claims"] and {"id", "text", "paper_value", "measured", "holds", "reason"} <= set(doc["claims"][0])
    assert doc["metrics"]["event_t_s"] == 5.0 and doc["metrics"]["mass_after_event_kg"] == 6.0
    summary = paths["summary"].read_text()
    assert "position.png" in summary and "| Fig. 9 |" in summary
    header = paths["run_log_csv"].read_text().splitlines()
    assert header[[i for i, line in enumerate(header) if not line.startswith("#")][0]].startswith(
        "t_s,position_ned_m[0]"
    )


def test_hold_report_has_position_error_figure(short_runs, tmp_path):
    sc, log = short_runs["paper-3"]
    paths = write_report(log, sc, tmp_path / "r3")
    assert paths["plot_position_error"].is_file()
    doc = json.loads(paths["metrics"].read_text())
    assert doc["metrics"]["speed_target_mps"] == 0.0 and doc["metrics"]["lag_final_s"] is None


def test_run_log_round_trip_and_bad_file(short_runs, tmp_path):
    _, log = short_runs["paper-3"]
    path = log.save_npz(tmp_path / "log.npz")
    back = RunLog.load_npz(path)
    assert back.metadata == log.metadata
    for name, arr in log.columns.items():
        np.testing.assert_array_equal(back.columns[name], arr)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(RunLogError, match="bad.npz"):
        RunLog.load_npz(bad)


def test_comparison_files(short_runs, tmp_path):
    runs = [(sc, "paper", log, tmp_path / sc.name / "paper", 1.0) for sc, log in short_runs.values()]
    for sc, _, log, sub, _ in runs:
        write_report(log, sc, sub, plots=False)
    paths = write_comparison(runs, tmp_path, failed=[("paper-1", "lee", "boom")], plots=False)
    doc = json.loads(paths["comparison"].read_text())
    assert [r["scenario"] for r in doc["runs"]] == ["paper-2c", "paper-3"]
    assert doc["failed"][0]["error"] == "boom"
    md = paths["summary"].read_text()
    assert "paper-2c/paper/summary.md" in md and "run failed: boom" in md


def test_report_embeds_the_scenario_file_lists_environment_and_events_and_draws_actuation(tmp_path):
    """Issue 26: a report stores the scenario's contents (not only its path), lists its environment
    and events in words, labels every event (a gust, SIM_* sets, failures too) and has the thrust,
    tilt, rotor speed and tether tension figure."""
    from gcs_tools.plots import EVENT_GID, run_figures

    sc = dataclasses.replace(load_scenario("hover-turbulence"), duration_s=8.5)  # its gust is at 8 s
    log = run_scenario(sc, "lee")
    paths = write_report(log, sc, tmp_path / "r")
    text = open(sc.source, encoding="utf-8").read()
    doc = json.loads(paths["metrics"].read_text())
    assert doc["scenario_file"] == text
    md = paths["summary"].read_text()
    assert text.strip() in md and "## Scenario" in md
    assert "- turbulence: Dryden sigma" in md and "- wind NED: [" in md
    (gust,) = [e for e in sc.events if e.gust is not None]
    amp = ", ".join(f"{a:g}" for a in gust.gust.amplitude_ned_m_s)
    label = f"gust [{amp}] m/s over {gust.gust.duration_s:g} s"
    assert f"- t = {gust.t_s:g} s: {label}" in md
    figs = run_figures(log, sc)
    texts = [t.get_text() for t in figs["position"].axes[0].texts if t.get_gid() == EVENT_GID]
    assert label in texts
    assert paths["plot_actuation"].is_file()
    ylabels = [ax.get_ylabel() for ax in figs["actuation"].axes]
    assert ylabels == ["thrust f [N]", "tilt [deg]", "rotor speed [rad/s]", "tether tension [N]"]
    rotor_lines = [line for line in figs["actuation"].axes[2].get_lines() if line.get_gid() != EVENT_GID]
    assert len(rotor_lines) == 4
    np.testing.assert_array_equal(rotor_lines[0].get_ydata(), log.motor_speeds_rad_s[:, 0])


def test_event_labels_name_sets_and_failures():
    from gcs_tools.plots import event_label

    sc = load_scenario("circle-motor-degraded")
    assert event_label(sc.events[0]) == "SIM_ENGINE_FAIL = 1, SIM_ENGINE_MUL = 0.7"
    from simulator.scenario import Event

    assert event_label(Event(t_s=1.0, failure=(101, 1, 2))) == "failure: motor 2 off"
