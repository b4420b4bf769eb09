"""Scenario files and loader: the paper's eq. (29)-(32) load as written; bad input is named."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from simulator.scenario import (
    PAPER_SCENARIOS,
    SCENARIO_DIR,
    ConfigError,
    Event,
    Scenario,
    TetherSpec,
    list_scenarios,
    load_scenario,
    nearest_rotation,
    rotation_to_quat,
)
from sitl_common.rotation import quat_to_rotation

EQ32_R0 = np.array([[1.0, 0.0, 0.0], [0.0, -0.9995, -0.0314], [0.0, 0.0314, -0.9995]])


def to_scipy(q_wxyz) -> Rotation:
    w, x, y, z = q_wxyz
    return Rotation.from_quat([x, y, z, w])  # scipy is scalar-last


def write(tmp_path, data, name="scn.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


# ---------------------------------------------------------------------------------------------
# The paper's scenarios
# ---------------------------------------------------------------------------------------------


def test_list_contains_every_paper_scenario_and_the_ideal_variant():
    names = list_scenarios()
    assert names == sorted(names)
    assert set(PAPER_SCENARIOS) | {"paper-3-ideal"} <= set(names)
    assert names == sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


@pytest.mark.parametrize("name", list_scenarios())
def test_every_file_loads_with_its_own_name(name):
    s = load_scenario(name)
    assert isinstance(s, Scenario) and s.name == name
    assert s.source == str((SCENARIO_DIR / f"{name}.yaml").resolve())
    assert np.linalg.norm(s.initial.q_wxyz) == pytest.approx(1.0, abs=1e-12)
    assert not s.environment.ground  # the paper's scenarios start airborne
    # each file says where it comes from: the paper, or beyond it
    assert SCENARIO_DIR.joinpath(f"{name}.yaml").read_text().startswith(("# Paper case", "# Beyond the paper"))


def _assert_circle(s, omega):
    t = s.trajectory
    assert t.type == "circle" and t.radius_m == 2.0 and t.omega_rad_s == omega
    np.testing.assert_array_equal(t.center_ned_m, [0, 0, 0])
    assert t.yaw_rad == 0.0 and t.position_ned_m is None
    np.testing.assert_array_equal(s.initial.position_ned_m, [2, 0, 0])
    np.testing.assert_array_equal(s.initial.velocity_ned_m_s, [0, 0, 0])
    np.testing.assert_array_equal(s.initial.q_wxyz, [1, 0, 0, 0])
    np.testing.assert_array_equal(s.initial.omega_frd_rad_s, [0, 0, 0])
    # x0 lies on x_d(0) = center + r [1, 0, 0]
    x_d0 = t.center_ned_m + t.radius_m * np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(x_d0, s.initial.position_ned_m)
    assert s.actuator == "motors" and s.duration_s == 15.0


def test_paper_1_is_eq29_on_the_tether_of_eq27():
    s = load_scenario("paper-1")
    _assert_circle(s, math.pi / 4)
    # the paper flies its simulations on the tether, l_t = 2 m (eq. 27): x0 lies on its sphere
    assert s.environment.tether == TetherSpec(length_m=2.0, model="constraint")
    assert np.linalg.norm(s.initial.position_ned_m) == pytest.approx(s.environment.tether.length_m)
    assert s.environment.drag is None
    np.testing.assert_array_equal(s.environment.wind_ned_m_s, [0, 0, 0])
    assert s.events == ()


def test_paper_1_free_differs_from_paper_1_only_in_the_tether():
    tethered, free = load_scenario("paper-1"), load_scenario("paper-1-free")
    _assert_circle(free, math.pi / 4)
    assert free.environment.tether is None and free.environment.drag is None
    np.testing.assert_array_equal(free.trajectory.center_ned_m, tethered.trajectory.center_ned_m)
    assert free.duration_s == tethered.duration_s and free.events == tethered.events
    assert free.actuator == tethered.actuator
    np.testing.assert_array_equal(free.initial.position_ned_m, tethered.initial.position_ned_m)
    np.testing.assert_array_equal(free.initial.q_wxyz, tethered.initial.q_wxyz)


def test_paper_2_family_is_eq30_with_its_disturbances():
    tether = TetherSpec(length_m=2.0, model="constraint")
    a, b, c = (load_scenario(n) for n in ("paper-2a", "paper-2b", "paper-2c"))
    for s in (a, b, c):
        _assert_circle(s, 5.25)
        assert s.environment.tether == tether
    assert a.environment.drag is None and a.events == ()
    assert b.environment.drag == (0.172, 0.0025) and b.events == ()  # eq. (31)
    assert c.environment.drag is None
    assert c.events == (Event(t_s=5.0, mass_kg=6.0),)


def test_paper_3_is_eq32_a_178_degree_rotation_about_x():
    s = load_scenario("paper-3")
    assert s.trajectory.type == "hold" and s.trajectory.radius_m is None
    np.testing.assert_array_equal(s.trajectory.position_ned_m, [0, 0, 0])
    np.testing.assert_array_equal(s.initial.position_ned_m, [0, 0, 0])
    rotvec = to_scipy(s.initial.q_wxyz).as_rotvec()
    angle = np.degrees(np.linalg.norm(rotvec))
    assert angle == pytest.approx(178.0, abs=0.25)  # atan2(0.0314, -0.9995) = 178.20 deg
    assert angle == pytest.approx(math.degrees(math.atan2(0.0314, -0.9995)), abs=0.1)
    np.testing.assert_allclose(rotvec / np.linalg.norm(rotvec), [1, 0, 0], atol=1e-12)
    # the stored attitude is the printed matrix to the printed precision
    np.testing.assert_allclose(quat_to_rotation(s.initial.q_wxyz), EQ32_R0, atol=1e-4)
    assert s.environment.tether is None and s.environment.drag is None
    assert s.actuator == "motors" and s.duration_s == 10.0


def test_paper_3_ideal_differs_from_paper_3_only_in_actuator():
    real, ideal = load_scenario("paper-3"), load_scenario("paper-3-ideal")
    assert ideal.actuator == "ideal-wrench"
    assert ideal.duration_s == real.duration_s and ideal.events == real.events
    assert ideal.environment.tether is None and ideal.environment.drag is None
    np.testing.assert_array_equal(ideal.initial.q_wxyz, real.initial.q_wxyz)
    np.testing.assert_array_equal(ideal.trajectory.position_ned_m, real.trajectory.position_ned_m)


def test_load_by_path_and_unknown_name(tmp_path):
    by_path = load_scenario(SCENARIO_DIR / "paper-2b.yaml")
    assert by_path.environment.drag == (0.172, 0.0025)
    assert load_scenario(str(SCENARIO_DIR / "paper-2b.yaml")).name == "paper-2b"
    unknown = r"no-such\.yaml: no scenario named 'no-such' \(known: .*paper-1"
    with pytest.raises(ConfigError, match=unknown):
        load_scenario("no-such")
    with pytest.raises(ConfigError, match="absent.yaml: cannot read"):
        load_scenario(tmp_path / "absent.yaml")


def test_loaded_arrays_are_frozen():
    s = load_scenario("paper-1")
    with pytest.raises(ValueError):
        s.initial.position_ned_m[0] = 0.0


# ---------------------------------------------------------------------------------------------
# Attitude forms
# ---------------------------------------------------------------------------------------------


def _initial_q(tmp_path, attitude):
    data = {
        "duration_s": 1,
        "initial": {"position_ned": [0, 0, 0], "attitude": attitude},
        "trajectory": {"type": "hold", "position_ned": [0, 0, 0]},
    }
    return load_scenario(write(tmp_path, data)).initial.q_wxyz


def same_rotation(q1, q2, atol=1e-9):
    return abs(abs(float(np.dot(q1, q2))) - 1.0) < atol


@pytest.mark.parametrize("seed", range(6))
def test_three_attitude_forms_round_trip(tmp_path, seed):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(random_state=seed)
    if seed == 0:  # the near-pi case the paper's eq. (32) lives in
        rot = Rotation.from_rotvec([math.radians(179.9), 0, 0])
    x, y, z, w = rot.as_quat()
    q_ref = np.array([w, x, y, z]) * (1 if rng.random() < 0.5 else -1)
    # matrix form, printed to 12 digits
    q_m = _initial_q(tmp_path, np.round(rot.as_matrix(), 12).tolist())
    assert same_rotation(q_m, q_ref) and q_m[0] >= 0
    # quaternion form (either sign)
    q_q = _initial_q(tmp_path, q_ref.tolist())
    assert same_rotation(q_q, q_ref) and q_q[0] >= 0
    # back to a matrix and through the loader again
    q_back = _initial_q(tmp_path, quat_to_rotation(q_q).tolist())
    assert same_rotation(q_back, q_q)
    np.testing.assert_allclose(to_scipy(q_back).as_matrix(), rot.as_matrix(), atol=1e-9)


def test_identity_forms_agree(tmp_path):
    for form in ("identity", [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [1, 0, 0, 0], [-1, 0, 0, 0]):
        np.testing.assert_array_equal(_initial_q(tmp_path, form), [1, 0, 0, 0])


def test_rotation_to_quat_matches_scipy_on_every_pivot():
    for rotvec in ([0.1, 0.2, 0.3], [3.1, 0, 0], [0, 3.1, 0.01], [0.01, 0, -3.1], [2, -2, 1]):
        rot = Rotation.from_rotvec(rotvec)
        q = rotation_to_quat(rot.as_matrix())
        assert same_rotation(q, np.roll(rot.as_quat(), 1), atol=1e-12)


def test_nearest_rotation_repairs_printed_precision():
    r = nearest_rotation(EQ32_R0)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
    assert np.max(np.abs(r - EQ32_R0)) < 1e-4


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------

BASE = {
    "name": "base",
    "duration_s": 15.0,
    "initial": {"position_ned": [2, 0, 0], "velocity_ned": [0, 0, 0], "attitude": "identity", "omega_frd": [0, 0, 0]},
    "trajectory": {"type": "circle", "radius_m": 2.0, "omega_rad_s": 5.25, "center_ned": [0, 0, 0]},
    "environment": {
        "drag": {"mu1": 0.172, "mu2": 0.0025},
        "tether": {"length_m": 2.0, "model": "constraint"},
        "wind_ned": [0, 0, 0],
        "ground": False,
    },
    "actuator": "motors",
    "events": [{"t_s": 5.0, "mass_kg": 6.0}],
}


class _Deleted:
    """The key is removed; a fixed repr keeps the test ids the same in every process (xdist)."""

    def __repr__(self) -> str:
        return "<deleted>"


_DELETE = _Deleted()


def _set(d, dotted, value):
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d[int(k)] if isinstance(d, list) else d[k]
    if value is _DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


BAD = [
    # (key to set, value, key named in the message, words expected in the message)
    ("duration_s", -1.0, "duration_s", "> 0"),
    ("duration_s", 0, "duration_s", "> 0"),
    ("duration_s", "15", "duration_s", "number"),
    ("duration_s", float("nan"), "duration_s", "finite"),
    ("duration_s", _DELETE, "duration_s", "missing"),
    ("name", ["a"], "name", "string"),
    ("extra", 1, "extra", "unknown key"),
    ("initial", _DELETE, "initial", "missing"),
    ("initial", [2, 0, 0], "initial", "mapping"),
    ("initial.position_ned", _DELETE, "initial.position_ned", "missing"),
    ("initial.position_ned", [2, 0], "initial.position_ned", "3 entries"),
    ("initial.position_ned", [2, 0, float("nan")], "initial.position_ned[2]", "finite"),
    ("initial.velocity_ned", [0, True, 0], "initial.velocity_ned[1]", "number"),
    ("initial.omega_frd", "zero", "initial.omega_frd", "list"),
    ("initial.position", [0, 0, 0], "initial.position", "unknown key"),
    ("initial.attitude", "upright", "initial.attitude", "identity"),
    ("initial.attitude", [[1, 0, 0], [0, 1, 0], [0, 0.01, 1]], "initial.attitude", "orthonormal"),
    ("initial.attitude", [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "initial.attitude", "determinant"),
    ("initial.attitude", [[1, 0, 0], [0, 1, 0], [0, 0]], "initial.attitude[2]", "3 entries"),
    ("initial.attitude", [[1, 0, 0], [0, 1, 0], 0], "initial.attitude", "rows"),
    ("initial.attitude", [1, 0, 0, 0.1], "initial.attitude", "unit norm"),
    ("initial.attitude", [1, 0, "0", 0], "initial.attitude[2]", "number"),
    ("initial.attitude", [1, 0], "initial.attitude", "identity"),
    ("trajectory.type", "spiral", "trajectory.type", "one of circle, hold, figure8, lissajous, min_snap"),
    ("trajectory.radius_m", -2.0, "trajectory.radius_m", "> 0"),
    ("trajectory.radius_m", _DELETE, "trajectory.radius_m", "missing"),
    ("trajectory.omega_rad_s", 0.0, "trajectory.omega_rad_s", "non-zero"),
    ("trajectory.omega_rad_s", float("inf"), "trajectory.omega_rad_s", "finite"),
    ("trajectory.center_ned", [0, 0], "trajectory.center_ned", "3 entries"),
    ("trajectory.position_ned", [0, 0, 0], "trajectory.position_ned", "unknown key"),
    ("trajectory.yaw_rad", "north", "trajectory.yaw_rad", "number"),
    ("environment.drag.mu1", -0.172, "environment.drag.mu1", ">= 0"),
    ("environment.drag.mu2", _DELETE, "environment.drag.mu2", "missing"),
    ("environment.drag", 0, "environment.drag", "off or a mapping"),
    ("environment.tether", [2.0], "environment.tether", "off or a mapping"),
    ("environment.tether.model", "rope", "environment.tether.model", "one of constraint, paper"),
    ("environment.tether.length_m", 0.0, "environment.tether.length_m", ">= 0.01"),
    ("environment.tether.length_m", _DELETE, "environment.tether.length_m", "missing"),
    ("environment.wind_ned", [1, 0, 0, 0], "environment.wind_ned", "3 entries"),
    ("environment.ground", "no", "environment.ground", "true or false"),
    ("environment.gravity", 9.81, "environment.gravity", "unknown key"),
    ("actuator", "servo", "actuator", "one of motors, ideal-wrench"),
    ("estimator", "kalman", "estimator", "one of truth, ekf"),
    ("estimator", 1, "estimator", "must be a non-empty string"),
    ("events", {"t_s": 5.0, "mass_kg": 6.0}, "events", "list"),
    ("events", [5.0], "events[0]", "mapping"),
    ("events.0.t_s", 16.0, "events[0].t_s", "within [0, duration_s] = [0, 15]"),
    ("events.0.t_s", -0.1, "events[0].t_s", "within [0, duration_s]"),
    ("events.0.t_s", _DELETE, "events[0].t_s", "missing"),
    ("events.0.mass_kg", -6.0, "events[0].mass_kg", ">= 0.01"),
    ("events.0.mass_kg", 0.0, "events[0].mass_kg", ">= 0.01"),
    ("events.0.mass_kg", float("nan"), "events[0].mass_kg", "finite"),
    ("events.0.mass_kg", _DELETE, "events[0]", "at least one"),
    ("events.0.inertia", 1.0, "events[0].inertia", "unknown key"),
    ("events.0.tether", "on", "events[0].tether", "off or a mapping"),
    ("events.0.tether", {"length_m": 2.0, "model": "elastic"}, "events[0].tether.model", "one of"),
    ("events.0.drag", {"mu1": 0.1}, "events[0].drag.mu2", "missing"),
    ("events.0.wind_ned", [1, 0], "events[0].wind_ned", "3 entries"),
]


@pytest.mark.parametrize("key,value,named,words", BAD, ids=[f"{b[0]}={b[1]!r}" for b in BAD])
def test_bad_value_is_rejected_naming_file_and_key(tmp_path, key, value, named, words):
    data = copy.deepcopy(BASE)
    _set(data, key, value)
    with pytest.raises(ConfigError) as err:
        load_scenario(write(tmp_path, data, "bad-scn.yaml"))
    msg = str(err.value)
    assert "bad-scn.yaml: " in msg
    assert f": {named}: " in msg, msg
    assert words in msg, msg


def test_base_document_is_valid(tmp_path):
    """The validation table starts from a good document, so each row tests one fault."""
    s = load_scenario(write(tmp_path, BASE))
    assert s.environment.drag == (0.172, 0.0025) and s.events[0].mass_kg == 6.0


def test_malformed_yaml_names_the_file(tmp_path):
    with pytest.raises(ConfigError, match="broken.yaml: invalid YAML"):
        load_scenario(write(tmp_path, "duration_s: [1\n", "broken.yaml"))
    with pytest.raises(ConfigError, match="scalar.yaml: .*mapping"):
        load_scenario(write(tmp_path, "15\n", "scalar.yaml"))


def test_defaults_and_every_event_kind(tmp_path):
    text = """
duration_s: 10
initial: {position_ned: [0, 0, -1]}
trajectory: {type: hold, position_ned: [0, 0, -1], yaw_rad: 0.5}
events:
  - {t_s: 8.0, tether: off}
  - {t_s: 2.0, drag: {mu1: 0.2, mu2: 0.01}, wind_ned: [1, 2, 0]}
  - {t_s: 4.0, tether: {length_m: 3.0, model: paper}}
  - {t_s: 10.0, drag: off, mass_kg: 5}
  - {t_s: 0.0, tether: "off"}
"""
    s = load_scenario(write(tmp_path, text, "my-run.yaml"))
    assert s.name == "my-run" and s.actuator == "motors"
    assert s.environment.drag is None and s.environment.tether is None and not s.environment.ground
    np.testing.assert_array_equal(s.environment.wind_ned_m_s, [0, 0, 0])
    np.testing.assert_array_equal(s.initial.q_wxyz, [1, 0, 0, 0])
    np.testing.assert_array_equal(s.initial.velocity_ned_m_s, [0, 0, 0])
    assert s.trajectory.yaw_rad == 0.5
    assert [e.t_s for e in s.events] == [0.0, 2.0, 4.0, 8.0, 10.0]  # sorted
    e0, e2, e4, e8, e10 = s.events
    assert e0.tether == "off" and e8.tether == "off" and e8.mass_kg is None
    assert e2.drag == (0.2, 0.01) and e2.tether is None
    np.testing.assert_array_equal(e2.wind_ned_m_s, [1, 2, 0])
    assert e4.tether == TetherSpec(length_m=3.0, model="paper")
    assert e10.drag == (0.0, 0.0) and e10.mass_kg == 5.0


def test_environment_off_means_absent(tmp_path):
    data = copy.deepcopy(BASE)
    data["environment"].update(drag=False, tether="off")
    s = load_scenario(write(tmp_path, data))
    assert s.environment.drag is None and s.environment.tether is None


def test_drag_zero_is_not_off(tmp_path):
    data = copy.deepcopy(BASE)
    data["events"] = [{"t_s": 1.0, "drag": 0}]
    with pytest.raises(ConfigError, match=r"events\[0\]\.drag: must be off or a mapping"):
        load_scenario(write(tmp_path, data))
