"""The scenario format in one place: docs/scenarios.md is what the loader's table generates, the
loader reads every key of that table and enforces its limits, and every rejection names the file
and the key, as one line from sitl-gcs and sitl-sim (never a bare ValueError)."""

from __future__ import annotations

import copy
import io
import re

import pytest
import yaml

from simulator import scenario_schema as schema
from simulator.scenario import ScenarioError, load_scenario
from sitl_common.vehicle_config import ConfigError

CIRCLE = {
    "name": "base",
    "duration_s": 10.0,
    "initial": {"position_ned": [2, 0, 0], "velocity_ned": [0, 0, 0], "attitude": "identity", "omega_frd": [0, 0, 0]},
    "trajectory": {"type": "circle", "radius_m": 2.0, "omega_rad_s": 1.0, "center_ned": [0, 0, 0], "yaw_rad": 0.0},
    "environment": {
        "drag": {"mu1": 0.172, "mu2": 0.0025},
        "tether": {"length_m": 2.0, "model": "constraint"},
        "wind_ned": [0, 0, 0],
        "ground": False,
        "turbulence": {"intensity_m_s": 0.5, "length_scale_m": 10.0, "seed": 1},
    },
    "actuator": "motors",
    "events": [
        {
            "t_s": 5.0,
            "mass_kg": 6.0,
            "drag": {"mu1": 0.2, "mu2": 0.01},
            "wind_ned": [1, 0, 0],
            "tether": "off",
            "set": {"SIM_ENGINE_FAIL": 1, "SIM_ENGINE_MUL": 0.7},
            "failure": {"unit": "motor", "type": "off", "instance": 1},
            "gust": {"amplitude_ned": [1.0, 0.0, 0.0], "duration_s": 1.0},
        }  # fmt: skip
    ],
}
HOLD = {**CIRCLE, "trajectory": {"type": "hold", "position_ned": [0, 0, -1], "yaw_rad": 0.0}}
FIGURE8 = {**CIRCLE, "trajectory": {"type": "figure8", "amplitude_m": 2.0, "omega_rad_s": 0.5, "center_ned": [0, 0, 0],
                                     "yaw_rad": 0.0}}  # fmt: skip
LISSAJOUS = {**CIRCLE, "trajectory": {"type": "lissajous", "amplitude_ned": [2, 2, 0.5], "omega_ned": [0.6, 0.9, 0.3],
                                       "phase_ned": [0, 0, 0], "center_ned": [0, 0, 0], "yaw_rad": 0.0}}  # fmt: skip
MIN_SNAP = {**CIRCLE, "trajectory": {"type": "min_snap", "waypoints_ned": [[0, 0, 0], [4, 0, -1], [4, 4, 0]],
                                      "waypoint_t_s": [0, 4, 8], "yaw_rad": 0.0}}  # fmt: skip
# every key of `sensors:` (simulator.sensors.params.SCENARIO_KEYS), each at a valid value
SENSORS = {
    **CIRCLE,
    "sensors": {
        "base": "realistic", "gyro_noise": 2e-4, "gyro_bias_rw": 1e-5, "gyro_scale": 0.01, "accel_noise": 2e-3,
        "accel_bias_rw": 1e-3, "accel_scale": -0.01, "mag_noise": 0.003, "mag_rate_hz": 75.0, "baro_noise_m": 0.2,
        "baro_drift_m_s": 0.01, "baro_rate_hz": 25.0, "gps": True, "gps_rate_hz": 5.0, "gps_lag_ms": 150.0,
        "gps_noise_m": 0.7, "gps_noise_v_m": 1.2, "gps_vel_noise_m_s": 0.1, "gps_sats": 12, "seed": 7,
    },
}  # fmt: skip
# table section -> (document, dotted path of the section in it, how messages name it)
WHERE = {
    "": (CIRCLE, "", ""),
    "initial": (CIRCLE, "initial", "initial."),
    "trajectory:circle": (CIRCLE, "trajectory", "trajectory."),
    "trajectory:hold": (HOLD, "trajectory", "trajectory."),
    "trajectory:figure8": (FIGURE8, "trajectory", "trajectory."),
    "trajectory:lissajous": (LISSAJOUS, "trajectory", "trajectory."),
    "trajectory:min_snap": (MIN_SNAP, "trajectory", "trajectory."),
    "environment": (CIRCLE, "environment", "environment."),
    "drag": (CIRCLE, "environment.drag", "environment.drag."),
    "tether": (CIRCLE, "environment.tether", "environment.tether."),
    "events[]": (CIRCLE, "events.0", "events[0]."),
    "sensors": (SENSORS, "sensors", "sensors."),
    "turbulence": (CIRCLE, "environment.turbulence", "environment.turbulence."),
    "failure": (CIRCLE, "events.0.failure", "events[0].failure."),
    "gust": (CIRCLE, "events.0.gust", "events[0].gust."),
}


def write(tmp_path, data, name="scn.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _section(doc, dotted):
    for k in dotted.split(".") if dotted else ():
        doc = doc[int(k)] if isinstance(doc, list) else doc[k]
    return doc


def rejected(tmp_path, data, name="bad.yaml") -> str:
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, data, name))
    assert isinstance(err.value, ValueError) and isinstance(err.value, ConfigError)
    return str(err.value)


def test_docs_scenarios_md_is_what_the_table_generates():
    text = schema.DOC_PATH.read_text(encoding="utf-8")
    assert schema.render_doc(text) == text, "docs/scenarios.md is stale: python -m simulator.scenario_schema --write"
    assert schema.main(["--check"]) == 0
    for f in schema.FIELDS:  # each key appears in its section's table
        assert f"| `{f.key}` |" in text


def test_schema_check_fails_on_a_stale_doc(tmp_path, monkeypatch, capsys):
    stale = tmp_path / "scenarios.md"
    stale.write_text(f"# x\n{schema.BEGIN}\n| `old_key` | number |\n{schema.END}\n")
    monkeypatch.setattr(schema, "DOC_PATH", stale)
    assert schema.main(["--check"]) == 1
    assert schema.main(["--write"]) == 0 and schema.main(["--check"]) == 0
    assert "old_key" not in stale.read_text() and "`duration_s`" in stale.read_text()
    capsys.readouterr()


def test_the_docs_example_loads(tmp_path):
    text = schema.DOC_PATH.read_text(encoding="utf-8")
    example = re.search(r"```yaml\n(.*?)```", text, re.S).group(1)
    s = load_scenario(write(tmp_path, example, "example.yaml"))
    assert s.name == "paper-2c" and s.environment.tether.length_m == 2.0 and s.events[0].mass_kg == 6.0


def test_every_base_document_loads(tmp_path):
    for doc in (CIRCLE, HOLD, FIGURE8, LISSAJOUS, MIN_SNAP):
        assert load_scenario(write(tmp_path, doc)).trajectory.type == doc["trajectory"]["type"]


@pytest.mark.parametrize(
    "change,named,words",
    [
        ({"waypoints_ned": [[0, 0, 0]], "waypoint_t_s": [0]}, "trajectory.waypoints_ned", "2 to 100 points"),
        ({"waypoints_ned": [[0, 0, k] for k in range(101)]}, "trajectory.waypoints_ned", "2 to 100 points"),
        ({"waypoint_t_s": [0, 4]}, "trajectory.waypoint_t_s", "3"),
        ({"waypoint_t_s": [0, 4, 4]}, "trajectory.waypoint_t_s", "strictly increasing"),
        ({"waypoints_ned": [[0, 0, 0], [4, 0], [4, 4, 0]]}, "trajectory.waypoints_ned[1]", "3"),
    ],
)
def test_bad_min_snap_waypoints_are_refused_naming_the_key(tmp_path, change, named, words):
    data = copy.deepcopy(MIN_SNAP)
    data["trajectory"].update(change)
    msg = rejected(tmp_path, data)
    assert f"bad.yaml: {named}" in msg and words in msg, msg


def test_a_zero_figure8_rate_is_refused(tmp_path):
    data = copy.deepcopy(FIGURE8)
    data["trajectory"]["omega_rad_s"] = 0.0
    assert "trajectory.omega_rad_s: must be non-zero" in rejected(tmp_path, data)


@pytest.mark.parametrize("f", schema.FIELDS, ids=[f"{f.section or 'top'}.{f.key}" for f in schema.FIELDS])
def test_every_key_of_the_table_is_read_and_checked(tmp_path, f):
    """A mapping where no key takes one is refused naming that key: the loader reads each key the
    table lists (a key only allowed but never read would be accepted)."""
    base, dotted, shown = WHERE[f.section]
    data = copy.deepcopy(base)
    _section(data, dotted)[f.key] = {"not": "valid"}
    msg = rejected(tmp_path, data)
    assert f"bad.yaml: {shown}{f.key}" in msg, msg


@pytest.mark.parametrize("section", list(WHERE))
def test_unknown_key_is_named_with_the_allowed_ones(tmp_path, section):
    base, dotted, shown = WHERE[section]
    data = copy.deepcopy(base)
    _section(data, dotted)["colour"] = 1
    msg = rejected(tmp_path, data)
    required, optional = schema.keys(section)
    assert f"bad.yaml: {shown}colour: unknown key (allowed: {', '.join(required + optional)})" in msg


LIMITED = [f for f in schema.FIELDS if f.ge is not None or f.le is not None or f.gt is not None]


@pytest.mark.parametrize("f", LIMITED, ids=[f"{f.section or 'top'}.{f.key}" for f in LIMITED])
def test_table_limits_are_enforced(tmp_path, f):
    base, dotted, shown = WHERE[f.section]
    bound = f.le if f.le is not None else f.gt if f.gt is not None else f.ge
    beyond = bound * 2 + 1 if f.le is not None else bound - 1.0
    vector = "numbers" in f.kind
    data = copy.deepcopy(base)
    _section(data, dotted)[f.key] = [beyond, 0.0, 0.0] if vector else beyond
    msg = rejected(tmp_path, data)
    assert f": {shown}{f.key}{'[0]' if vector else ''}: must be" in msg, msg
    assert f"{bound:g}" in msg


BAD_FILES = [
    # (change, key named, words)
    (lambda d: d["environment"]["tether"].update(length_m=1.5), "environment.tether.length_m", "shorter than"),
    (lambda d: d["initial"].update(position_ned=[0, 3, 0]), "environment.tether.length_m", "= 3 m"),
    (lambda d: d.update(duration_s=float("nan")), "duration_s", "finite"),
    (lambda d: d["events"][0].update(mass_kg=float("nan")), "events[0].mass_kg", "finite"),
    (lambda d: d.update(duration_s="ten"), "duration_s", "must be a number"),
    (lambda d: d["initial"].update(velocity_ned=[0, "1", 0]), "initial.velocity_ned[1]", "number"),
    (lambda d: d["environment"].update(wind_ned=[0, 150, 0]), "environment.wind_ned[1]", "<= 100 m/s"),
    (lambda d: d["events"][0].update(mass_kg=5000.0), "events[0].mass_kg", "<= 1000"),
    (lambda d: d["environment"].update(tether={"length_m": 0.001}), "environment.tether.length_m", ">= 0.01"),
    (lambda d: d["initial"].update(velocity=[0, 0, 0]), "initial.velocity", "unknown key"),
]


@pytest.mark.parametrize("change, key, words", BAD_FILES, ids=[b[1] + ":" + b[2] for b in BAD_FILES])
def test_load_errors_name_file_and_key(tmp_path, change, key, words):
    data = copy.deepcopy(CIRCLE)
    change(data)
    msg = rejected(tmp_path, data, "my-run.yaml")
    assert f"my-run.yaml: {key}: " in msg and words in msg, msg


def test_paper_tether_model_and_no_tether_need_not_reach_the_start(tmp_path):
    data = copy.deepcopy(CIRCLE)
    data["environment"]["tether"] = {"length_m": 1.5, "model": "paper"}
    assert load_scenario(write(tmp_path, data)).environment.tether.model == "paper"
    data["environment"]["tether"] = "off"
    assert load_scenario(write(tmp_path, data)).environment.tether is None


def test_unknown_name_and_bad_yaml_are_scenario_errors(tmp_path):
    with pytest.raises(ScenarioError, match="no scenario named 'nope'"):
        load_scenario("nope")
    assert "invalid YAML" in rejected(tmp_path, "duration_s: [1\n")


def _short_tether(tmp_path):
    data = copy.deepcopy(CIRCLE)
    data["environment"]["tether"]["length_m"] = 1.5
    return write(tmp_path, data, "short-tether.yaml")


@pytest.mark.parametrize("mode", [("--in-process",), ()], ids=["in-process", "processes"])
def test_sitl_gcs_scenario_prints_one_line_naming_file_and_key(tmp_path, mode):
    from gcs_tools.cli import main

    out, err = io.StringIO(), io.StringIO()
    code = main(["scenario", str(_short_tether(tmp_path)), *mode], out=out, err=err)
    lines = err.getvalue().strip().splitlines()
    assert code == 2 and len(lines) == 1, err.getvalue()
    assert re.match(r"sitl-gcs( scenario)?: error: \S*short-tether\.yaml: environment\.tether\.length_m: ", lines[0])
    assert "ValueError" not in lines[0] and "Traceback" not in err.getvalue()


def test_sitl_sim_prints_one_line_naming_file_and_key(tmp_path, capsys, monkeypatch):
    import signal

    from simulator.__main__ import main

    monkeypatch.setattr(signal, "signal", lambda *a: None)  # main() installs its own handlers
    assert main(["--scenario", str(_short_tether(tmp_path))]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and re.match(
        r"sitl-sim: error: \S*short-tether\.yaml: environment\.tether\.length_m: .*shorter", lines[0]
    ), lines


def test_the_tether_start_tolerance_is_the_physics_one():
    from simulator import scenario
    from simulator.physics import plant

    assert scenario.TETHER_START_REL_TOL == plant.TETHER_START_REL_TOL
