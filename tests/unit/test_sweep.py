"""Sweeps (gcs_tools.sweep): the sweep file's checks name the key, the expansion and its seeds are
deterministic, a run that cannot fly is a row with its reason, --resume skips the runs already done.
Runs here are serial in this process (``workers=0``); tests/process/test_sweep_cluster.py runs the
same on a Dask LocalCluster."""

from __future__ import annotations

import io
import json
import math
import textwrap

import numpy as np
import pytest

from gcs_tools.cli import main
from gcs_tools.sweep import SweepSpecError, check_runs, expand, load_spec, run_sweep
from gcs_tools.sweep.expand import draw_seed, run_id, scenario_from_data
from gcs_tools.sweep.keys import SweepKeyError, apply_values, euler_quaternion, parse_path, set_path
from gcs_tools.sweep.results import JSONL_NAME, NONDETERMINISTIC, holds, read_table
from sitl_common.rotation import quat_to_rotation

BASE = """
name: t
scenarios: [paper-2a]
controllers: [paper, lee]
set: {duration_s: 0.4}
"""


def _spec(tmp_path, body: str, name: str = "s.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


def _checked(tmp_path, body: str):
    spec = load_spec(_spec(tmp_path, body))
    tasks = expand(spec)
    check_runs(spec, tasks)
    return spec, tasks


# --- keys ---------------------------------------------------------------------------------------


def test_key_paths_address_mappings_and_list_entries():
    assert parse_path("events[0].mass_kg") == ["events", 0, "mass_kg"]
    assert parse_path("initial.attitude[1][2]") == ["initial", "attitude", 1, 2]
    data = {"initial": {"velocity_ned": [0, 0, 0]}, "environment": {"drag": "off"}}
    set_path(data, "initial.velocity_ned[1]", 2.5)
    set_path(data, "environment.drag.mu1", 0.3)  # `off` becomes a mapping the loader then checks
    assert data == {"initial": {"velocity_ned": [0, 2.5, 0]}, "environment": {"drag": {"mu1": 0.3}}}
    for bad in ("a..b", "[0]", "a.", "a[x]", ""):
        with pytest.raises(SweepKeyError):
            parse_path(bad)
    for key, says in (
        ("initial.velocity_ned[3]", "has 3 entries"),
        ("initial.velocity_ned.x", "is not a mapping"),
        ("events[0].mass_kg", "events is not a list"),
    ):
        with pytest.raises(SweepKeyError, match=rf"^{key.replace('[', '.').replace(']', '.')}.*{says}"):
            set_path(data, key, 1.0)


@pytest.mark.parametrize("yaw, pitch, roll", [(0, 0, 0), (30, 0, 120), (-90, 20, 180), (170, -10, 45)])
def test_euler_keys_give_the_zyx_rotation(yaw, pitch, roll):
    r = quat_to_rotation(np.array(euler_quaternion(yaw, pitch, roll)))
    y, p, x = np.radians([yaw, pitch, roll])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rx = np.array([[1, 0, 0], [0, np.cos(x), -np.sin(x)], [0, np.sin(x), np.cos(x)]])
    np.testing.assert_allclose(r, rz @ ry @ rx, atol=1e-12)
    # with pitch 0 the roll is the tilt: the angle between body z and NED down
    if pitch == 0:
        assert math.degrees(math.acos(np.clip(r[2, 2], -1, 1))) == pytest.approx(abs(roll), abs=1e-9)


def test_apply_values_splits_parameters_and_leaves_the_base_alone():
    base = {"initial": {"position_ned": [0, 0, 0]}}
    data, params = apply_values(base, {"params.PAP_KV": 2.0, "initial.attitude.roll_deg": 90.0})
    assert params == {"PAP_KV": 2.0}
    assert data["initial"]["attitude"] == pytest.approx([math.sqrt(0.5), math.sqrt(0.5), 0, 0])
    assert base == {"initial": {"position_ned": [0, 0, 0]}}


# --- the sweep file's checks name the key ---------------------------------------------------------


@pytest.mark.parametrize(
    "extra, key, reason",
    [
        ("grid: {environment.wnd_ned: [[1, 0, 0]]}", "environment.wnd_ned", "unknown key"),
        ("grid: {'initial.velocity_ned[3]': [1.0]}", "initial.velocity_ned[3]", "has 3 entries"),
        ("grid: {'environment.wind_ned[0]': [1000.0]}", "environment.wind_ned[0]", "must be <="),
        ("grid: {environment.drag.mu1: [0.1]}", "environment.drag.mu1", "mu2: missing required key"),
        ("grid: {actuator: [rotors]}", "actuator", "must be one of"),
        ("grid: {params.NOT_A_PARAM: [1.0]}", "params.NOT_A_PARAM", "unknown parameter"),
        ("grid: {params.PAP_KV: [1.0e9]}", "params.PAP_KV", "outside"),
        ("random: {params.PAP_KV: {normal: [-5.0, 0.1]}}", "params.PAP_KV", "outside"),
        ("random: {'initial.velocity_ned[1]': {gauss: [0, 1]}}", "initial.velocity_ned[1]", "unknown distribution"),
        ("random: {'initial.velocity_ned[1]': {uniform: [1, -1]}}", "initial.velocity_ned[1]", "lo <= hi"),
        ("grid: {params.CTRL_TYPE: [1]}", "params.CTRL_TYPE", "controllers"),
        ("grid: {initial..x: [1]}", "initial..x", "not a key"),
        ("grid: {duration_s: []}", "duration_s", "non-empty list"),
        ("success: {path_err_m: {lt: 1}}", "path_err_m", "not a metric"),
        ("success: {path_err_final_m: {below: 1}}", "path_err_final_m", "unknown operator"),
        ("samples: 0", "samples", ">= 1"),
        ("colour: red", "colour", "unknown key"),
    ],
)
def test_invalid_keys_and_values_fail_before_anything_runs_naming_the_key(tmp_path, extra, key, reason):
    with pytest.raises(SweepSpecError) as info:
        _checked(tmp_path, BASE + extra + "\n")
    text = str(info.value)
    assert key in text and reason in text, text
    assert "s.yaml" in text


def test_unknown_scenario_and_controller_are_named(tmp_path):
    with pytest.raises(SweepSpecError, match="no scenario named 'paper-9'"):
        _checked(tmp_path, BASE.replace("paper-2a", "paper-9"))
    with pytest.raises(SweepSpecError, match="controllers.*'leee'"):
        _checked(tmp_path, BASE.replace("lee]", "leee]"))


def test_the_cli_reports_a_bad_file_in_one_line_and_exit_2(tmp_path, capsys):
    path = _spec(tmp_path, BASE + "grid: {environment.wnd_ned: [[1, 0, 0]]}\n")
    assert main(["sweep", str(path), "--report", str(tmp_path / "out"), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sitl-gcs sweep: error:") and "environment.wnd_ned" in err[0]
    assert not (tmp_path / "out" / JSONL_NAME).exists()


# --- expansion and seeds -----------------------------------------------------------------------

SWEPT = (
    BASE
    + """
grid:
  trajectory.omega_rad_s: [5.25, 60.0]
  environment.wind_ned[0]: [0.0, 1.0, 2.0]
random:
  initial.velocity_ned[1]: {uniform: [-1, 1]}
  params.PAP_KV: {normal: [1.5, 0.1]}
samples: 2
seed: 7
"""
)


def test_expansion_is_full_factorial_in_a_fixed_order_with_shared_draws(tmp_path):
    spec, tasks = _checked(tmp_path, SWEPT)
    assert len(tasks) == 2 * 3 * 2 * 2
    assert [t["index"] for t in tasks] == list(range(len(tasks)))
    assert [t["controller"] for t in tasks[:4]] == ["paper", "lee", "paper", "lee"]
    # the last grid axis varies fastest, then the samples, then the controllers
    assert [t["values"]["environment.wind_ned[0]"] for t in tasks[::4]] == [0.0, 1.0, 2.0] * 2
    for a, b in zip(tasks[::2], tasks[1::2]):  # both controllers of one draw: the same values and seed
        assert a["values"] == b["values"] and a["seed"] == b["seed"] and a["run_id"] != b["run_id"]
    seeds = [t["seed"] for t in tasks[::2]]
    assert len(set(seeds)) == len(seeds)
    # the draw of index d is the generator of SeedSequence([seed, d]), random keys in sorted order
    seed, rng = draw_seed(7, 3)
    kv, vy = rng.normal(1.5, 0.1), rng.uniform(-1, 1)  # 'initial...' < 'params...': vy first
    seed2, rng2 = draw_seed(7, 3)
    vy, kv = rng2.uniform(-1, 1), rng2.normal(1.5, 0.1)
    assert seed == seed2 == tasks[6]["seed"]
    assert tasks[6]["values"]["initial.velocity_ned[1]"] == vy and tasks[6]["params"]["PAP_KV"] == kv
    assert tasks[6]["scenario_data"]["initial"]["velocity_ned"][1] == vy
    assert tasks[6]["scenario_data"]["duration_s"] == 0.4


def test_swept_data_goes_through_the_scenario_loader(tmp_path):
    spec, tasks = _checked(tmp_path, BASE + "grid: {initial.attitude.roll_deg: [0.0, 135.0]}\n")
    tilted = scenario_from_data(tasks[2]["scenario_data"], "paper-2a", tmp_path)
    assert tasks[2]["values"] == {"initial.attitude.roll_deg": 135.0}
    assert tilted.name == "paper-2a" and tilted.duration_s == 0.4 and tilted.trajectory.omega_rad_s == 5.25
    r = quat_to_rotation(tilted.initial.q_wxyz)
    assert math.degrees(math.acos(r[2, 2])) == pytest.approx(135.0)


def test_the_same_file_gives_the_same_runs_and_ids_and_a_change_changes_them(tmp_path):
    _, a = _checked(tmp_path, SWEPT)
    _, b = _checked(tmp_path, SWEPT)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert all(t["run_id"] == run_id(t) for t in a)
    _, other_seed = _checked(tmp_path, SWEPT.replace("seed: 7", "seed: 8"))
    assert not {t["run_id"] for t in a} & {t["run_id"] for t in other_seed}


def test_success_criteria():
    m = {"diverged": False, "path_err_final_m": 0.1, "pos_settle_s": None}
    assert holds({"diverged": {"eq": False}, "path_err_final_m": {"lt": 0.2}}, m)
    assert not holds({"path_err_final_m": {"lt": 0.1}}, m)
    assert holds({"path_err_final_m": {"le": 0.1, "gt": 0.0}}, m)
    assert not holds({"pos_settle_s": {"lt": 5.0}}, m)  # never settled: the criterion fails


# --- running: a failing run is a row, resume skips what is done ------------------------------------


def test_a_run_that_cannot_fly_is_a_row_with_its_reason_and_resume_skips_done_runs(tmp_path):
    path = _spec(tmp_path, SWEPT.replace("[0.0, 1.0, 2.0]", "[0.0]"))
    out = tmp_path / "out"
    first = run_sweep(path, out, workers=0, err=io.StringIO())
    rows = first["rows"]
    assert first["ran"] == len(rows) == 8
    failed = [r for r in rows if r["error"]]
    # 60 rad/s on the 2 m circle is 120 m/s: the autopilot refuses the upload (limit 100 m/s)
    assert [r["trajectory.omega_rad_s"] for r in failed] == [60.0] * 4
    assert all("refused the flight" in r["error"] and not r["success"] for r in failed)
    assert all(r["path_err_final_m"] is None for r in failed)
    flown = [r for r in rows if not r["error"]]
    assert all(r["run_duration_s"] == pytest.approx(0.4) and r["path_err_final_m"] is not None for r in flown)
    assert read_table(first["parquet"]) == rows
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["index", "run_id", "scenario", "controller"]
    assert header[4:8] == [
        "trajectory.omega_rad_s",
        "environment.wind_ned[0]",
        "initial.velocity_ned[1]",
        "params.PAP_KV",
    ]

    # a sweep killed after 3 runs, mid-line: resume runs the 5 others, and the table is the same
    lines = (out / JSONL_NAME).read_text().splitlines()
    (out / JSONL_NAME).write_text("\n".join(lines[:3]) + "\n" + lines[3][:40])
    calls = []

    def counting(task):
        from gcs_tools.sweep.run_task import run_task

        calls.append(task["index"])
        return run_task(task)

    again = run_sweep(path, out, workers=0, resume=True, err=io.StringIO(), task_fn=counting)
    done_before = {json.loads(line)["record"]["index"] for line in lines[:3]}
    assert sorted(calls) == sorted(set(range(8)) - done_before)
    assert again["ran"] == 5 and again["skipped"] == 3

    def strip(table):
        return [{k: v for k, v in r.items() if k not in NONDETERMINISTIC} for r in table]

    assert strip(again["rows"]) == strip(rows)
    # nothing left: a second resume runs nothing
    calls.clear()
    assert run_sweep(path, out, workers=0, resume=True, err=io.StringIO(), task_fn=counting)["ran"] == 0
    assert calls == []
    summary = (out / "summary.md").read_text()
    assert "## Success rate per controller" in summary and "refused the flight" in summary


def test_the_sweeps_section_of_results_md_is_replaced_not_repeated(tmp_path):
    from gcs_tools.sweep.publish import BEGIN, END, insert

    results, section = tmp_path / "results.md", tmp_path / "section.md"
    results.write_text("# Paper scenarios\n\ntable\n")
    section.write_text("## Sweeps\n\nfirst\n")
    insert(results, section)
    section.write_text("## Sweeps\n\nsecond\n")
    insert(results, section)
    text = results.read_text()
    assert text.startswith("# Paper scenarios\n\ntable\n") and text.count(BEGIN) == text.count(END) == 1
    assert "second" in text and "first" not in text


def test_a_task_dask_lost_is_an_error_record():
    from gcs_tools.sweep.runner import lost_task_record

    task = {"run_id": "abc", "index": 3}
    try:
        raise RuntimeError("worker died")
    except RuntimeError as exc:
        as_dask_gives_it = (type(exc), exc, exc.__traceback__)
    rec = lost_task_record(task, as_dask_gives_it)
    assert rec["error"] == "RuntimeError: worker died" and rec["run_id"] == "abc" and rec["metrics"] == {}
    assert lost_task_record(task, KeyError("gone"))["error"] == "KeyError: 'gone'"
