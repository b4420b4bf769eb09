"""Vehicle file and its validating loader: the paper's values load; every bad input is named."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from sitl_common.airframe import SPIN_CCW, SPIN_CW
from sitl_common.vehicle_config import DEFAULT_VEHICLE, ConfigError, VehicleConfig, load_vehicle


@pytest.fixture(scope="module")
def paper_dict() -> dict:
    return yaml.safe_load(DEFAULT_VEHICLE.read_text())


def write(tmp_path, data, name="vehicle.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return path


def test_default_file_holds_the_paper_values():
    v = load_vehicle()
    assert isinstance(v, VehicleConfig)
    # eq. (27)
    assert v.mass_kg == 4.0
    assert v.airframe.arm_length_m == 0.3150
    assert v.tether_length_m == 2.0
    assert v.airframe.thrust_coefficient == 1.3234e-5
    assert v.airframe.moment_coefficient == 1.0697e-7
    np.testing.assert_array_equal(v.inertia_kg_m2, np.diag([0.0820, 0.0820, 0.1490]))
    # eq. (31)
    assert (v.drag_mu1, v.drag_mu2) == (0.172, 0.0025)
    # choices documented in the file
    assert v.gravity_m_s2 == 9.81
    assert v.motor.max_speed_rad_s == 1750.0
    assert v.motor.min_speed_rad_s == 0.0
    assert v.motor.time_constant_s == 0.0
    assert v.airframe.motor_azimuth_deg == (0.0, 90.0, 180.0, 270.0)
    assert v.airframe.spin == (SPIN_CCW, SPIN_CW, SPIN_CCW, SPIN_CW)
    assert v.source == str(DEFAULT_VEHICLE.resolve())
    assert load_vehicle(str(DEFAULT_VEHICLE)).airframe == v.airframe  # str paths work too


def test_default_airframe_reproduces_eq7():
    """The spins and azimuths of the file give eq. (7) exactly, sign pattern included."""
    v = load_vehicle()
    c_t, c_m, d = 1.3234e-5, 1.0697e-7, 0.3150
    expected = np.array(
        [
            [c_t, c_t, c_t, c_t],
            [0.0, -d * c_t, 0.0, d * c_t],
            [d * c_t, 0.0, -d * c_t, 0.0],
            [c_m, -c_m, c_m, -c_m],
        ]
    )
    np.testing.assert_allclose(v.airframe.effectiveness(), expected, rtol=1e-12, atol=0.0)


def test_max_speed_gives_the_documented_margins():
    """1750 rad/s: hover (861 rad/s at 4 kg, 1055 at 6 kg) is inside; thrust/weight ~4.1."""
    v = load_vehicle()
    hover_4 = v.airframe.hover_speed_rad_s(4.0, v.gravity_m_s2)
    hover_6 = v.airframe.hover_speed_rad_s(6.0, v.gravity_m_s2)
    assert hover_4 == pytest.approx(861.0, abs=1.0)
    assert hover_6 == pytest.approx(1055.0, abs=1.0)
    assert hover_6 < v.motor.max_speed_rad_s
    max_thrust_n = 4 * v.airframe.thrust_coefficient * v.motor.max_speed_rad_s**2
    ratio = max_thrust_n / (v.mass_kg * v.gravity_m_s2)
    assert ratio == pytest.approx(4.1, abs=0.05)


def test_loaded_arrays_are_frozen():
    v = load_vehicle()
    with pytest.raises(ValueError):
        v.inertia_kg_m2[0, 0] = 1.0


def test_round_trip_of_a_written_copy(tmp_path, paper_dict):
    v = load_vehicle(write(tmp_path, paper_dict))
    ref = load_vehicle()
    assert v.airframe == ref.airframe and v.motor == ref.motor and v.mass_kg == ref.mass_kg


def _set(d: dict, dotted: str, value):
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d[k]
    if value is _DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


class _Deleted:
    """The key is removed; a fixed repr keeps the test ids the same in every process (xdist)."""

    def __repr__(self) -> str:
        return "<deleted>"


_DELETE = _Deleted()

BAD = [
    # (key, value, key named in the message, words expected in the message)
    ("mass_kg", 0.0, "mass_kg", "> 0"),
    ("mass_kg", -4.0, "mass_kg", "> 0"),
    ("mass_kg", "4.0", "mass_kg", "unquoted"),
    ("mass_kg", True, "mass_kg", "number"),
    ("mass_kg", float("nan"), "mass_kg", "finite"),
    ("mass_kg", float("inf"), "mass_kg", "finite"),
    ("mass_kg", _DELETE, "mass_kg", "missing"),
    ("name", 3, "name", "string"),
    ("gravity_m_s2", 0, "gravity_m_s2", "> 0"),
    ("arm_length_m", -0.3, "arm_length_m", "> 0"),
    ("thrust_coefficient_n_per_rad2_s2", 0.0, "thrust_coefficient_n_per_rad2_s2", "> 0"),
    ("thrust_coefficient_n_per_rad2_s2", "1e-5", "thrust_coefficient_n_per_rad2_s2", "1.0e-5"),
    ("moment_coefficient_nm_per_rad2_s2", -1e-7, "moment_coefficient_nm_per_rad2_s2", "> 0"),
    ("inertia_kg_m2", [0.082, 0.082, 0.149], "inertia_kg_m2", "rows"),
    ("inertia_kg_m2", [[0.082, 0, 0], [0, 0.082, 0]], "inertia_kg_m2", "rows"),
    ("inertia_kg_m2", [[0.082, 0, 0], [0, 0.082], [0, 0, 0.149]], "inertia_kg_m2[1]", "3 entries"),
    ("inertia_kg_m2", [[0.082, 0, 0], [0, "a", 0], [0, 0, 0.149]], "inertia_kg_m2[1][1]", "number"),
    ("inertia_kg_m2", [[0.082, 0.01, 0], [0, 0.082, 0], [0, 0, 0.149]], "inertia_kg_m2", "symmetric"),
    ("inertia_kg_m2", [[0.082, 0, 0], [0, -0.082, 0], [0, 0, 0.149]], "inertia_kg_m2", "positive definite"),
    ("inertia_kg_m2", [[0.082, 0, 0], [0, 0.082, 0], [0, 0, 0.2]], "inertia_kg_m2", "triangle"),
    ("inertia_kg_m2", [[0.1, 0.09, 0], [0.09, 0.1, 0], [0, 0, 0.1]], "inertia_kg_m2", "triangle"),
    ("motors.max_speed_rad_s", 0.0, "motors.max_speed_rad_s", "must be > min_speed_rad_s (0)"),
    ("motors.max_speed_rad_s", 500.0, "motors.max_speed_rad_s", "cannot lift"),
    ("motors.max_speed_rad_s", _DELETE, "motors.max_speed_rad_s", "missing"),
    ("motors.min_speed_rad_s", -10.0, "motors.min_speed_rad_s", ">= 0"),
    ("motors.time_constant_s", -0.01, "motors.time_constant_s", ">= 0"),
    ("motors.spin", ["ccw", "cw", "ccw", "up"], "motors.spin[3]", "one of ccw, cw"),
    ("motors.spin", ["ccw", "cw", "ccw"], "motors.spin", "azimuth_deg has 4"),
    ("motors.spin", "ccw", "motors.spin", "list"),
    ("motors.spin", ["ccw", "ccw", "ccw", "ccw"], "motors.azimuth_deg", "rank"),
    ("motors.azimuth_deg", [0, 90, 180, 270, 45], "motors.spin", "azimuth_deg has 5"),
    ("motors.azimuth_deg", [0, 90, "x", 270], "motors.azimuth_deg[2]", "number"),
    ("motors.azimuth_deg", [], "motors.azimuth_deg", "empty"),
    ("motors.extra", 1, "motors.extra", "unknown key"),
    ("drag.mu1_n_s_per_m", -0.1, "drag.mu1_n_s_per_m", ">= 0"),
    ("drag.mu2_n_s2_per_m2", -0.1, "drag.mu2_n_s2_per_m2", ">= 0"),
    ("drag.mu2_n_s2_per_m2", None, "drag.mu2_n_s2_per_m2", "number"),
    ("drag", [0.172, 0.0025], "drag", "mapping"),
    ("tether.length_m", 0.0, "tether.length_m", "> 0"),
    ("tether", _DELETE, "tether", "missing"),
    ("max_speed_rad_s", 1750, "max_speed_rad_s", "unknown key"),
]


@pytest.mark.parametrize("key,value,named,words", BAD, ids=[f"{b[0]}={b[1]!r}" for b in BAD])
def test_bad_value_is_rejected_naming_file_and_key(tmp_path, paper_dict, key, value, named, words):
    data = copy.deepcopy(paper_dict)
    _set(data, key, value)
    path = write(tmp_path, data, "bad_quad.yaml")
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    msg = str(err.value)
    assert "bad_quad.yaml: " in msg
    assert f": {named}: " in msg, msg
    assert words in msg, msg


def test_message_format_matches_the_contract(tmp_path, paper_dict):
    data = copy.deepcopy(paper_dict)
    data["motors"]["max_speed_rad_s"] = 0
    with pytest.raises(
        ConfigError,
        match=r"paper_quad\.yaml: motors\.max_speed_rad_s: must be > "
        r"min_speed_rad_s \(0\)",
    ):
        load_vehicle(write(tmp_path, data, "paper_quad.yaml"))


def test_unreadable_and_malformed_files_name_the_file(tmp_path, paper_dict):
    with pytest.raises(ConfigError, match="missing.yaml: cannot read"):
        load_vehicle(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="broken.yaml: invalid YAML"):
        load_vehicle(write(tmp_path, "mass_kg: [4.0\n", "broken.yaml"))
    with pytest.raises(ConfigError, match="list.yaml: .*mapping"):
        load_vehicle(write(tmp_path, "- 1\n- 2\n", "list.yaml"))
    with pytest.raises(ConfigError, match="empty.yaml: .*mapping"):
        load_vehicle(write(tmp_path, "", "empty.yaml"))
    text = DEFAULT_VEHICLE.read_text() + "\nmass_kg: 6.0\n"
    with pytest.raises(ConfigError, match="dup.yaml: invalid YAML.*duplicate key 'mass_kg'"):
        load_vehicle(write(tmp_path, text, "dup.yaml"))
    (tmp_path / "binary.yaml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="binary.yaml"):
        load_vehicle(tmp_path / "binary.yaml")


def test_non_default_but_physical_vehicle_loads(tmp_path, paper_dict):
    """A hexarotor with motor lag and no drag is accepted: validation is physics, not a copy."""
    data = copy.deepcopy(paper_dict)
    data["motors"]["azimuth_deg"] = [0, 60, 120, 180, 240, 300]
    data["motors"]["spin"] = ["ccw", "cw", "ccw", "cw", "ccw", "cw"]
    data["motors"]["time_constant_s"] = 0.03
    data["drag"] = {"mu1_n_s_per_m": 0, "mu2_n_s2_per_m2": 0}
    v = load_vehicle(write(tmp_path, data))
    assert v.airframe.n_motors == 6 and v.motor.time_constant_s == 0.03
    assert v.drag_mu1 == 0.0
    assert math.isfinite(v.airframe.hover_speed_rad_s(v.mass_kg, v.gravity_m_s2))
