"""sitl_common.params: the declared schema and ParamStore."""

import math

import pytest

from autopilot.param_table import all_param_specs, make_param_store
from sitl_common.params import MAX_NAME_LEN, ParamError, ParamSpec, ParamStore

SPECS = (
    ParamSpec("A_GAIN", 1.5, 0.0, 10.0, "1/s", "a gain"),
    ParamSpec("A_MODE", 0, 0, 2, "", "a mode", type="int", values={0: "off", 1: "on", 2: "auto"}),
    ParamSpec("A_COUNT", 3, 0, 100, "", "a count", type="int"),
)


def test_spec_rejects_bad_declarations():
    with pytest.raises(ValueError, match="name"):
        ParamSpec("lower", 0, 0, 1, "", "x")
    with pytest.raises(ValueError, match="name"):
        ParamSpec("X" * (MAX_NAME_LEN + 1), 0, 0, 1, "", "x")
    with pytest.raises(ValueError, match="outside"):
        ParamSpec("B", 2.0, 0.0, 1.0, "", "x")
    with pytest.raises(ValueError, match="type"):
        ParamSpec("B", 0, 0, 1, "", "x", type="str")


@pytest.mark.parametrize(
    "name, value, match",
    [
        ("A_GAIN", "abc", "not a number"),
        ("A_GAIN", math.nan, "not finite"),
        ("A_GAIN", math.inf, "not finite"),
        ("A_GAIN", 11.0, "outside"),
        ("A_MODE", 1.5, "not an integer"),
        ("A_MODE", 3, "not one of"),
        ("A_COUNT", -1, "outside"),
    ],
)
def test_bad_values_are_rejected_and_change_nothing(name, value, match):
    store = ParamStore(specs=SPECS)
    before = dict(store)
    with pytest.raises(ParamError, match=match) as info:
        store.set(name, value)
    assert name in str(info.value)
    assert dict(store) == before


def test_set_coerces_types_and_update_is_atomic():
    store = ParamStore(specs=SPECS)
    assert store.set("A_MODE", 2.0) == 2 and isinstance(store["A_MODE"], int)
    assert store.set("A_GAIN", "2.5") == 2.5
    with pytest.raises(ParamError, match="A_COUNT"):
        store.update({"A_GAIN": 3.0, "A_COUNT": 1000})
    assert store["A_GAIN"] == 2.5  # nothing of the failed batch was stored
    with pytest.raises(ParamError, match="unknown"):
        store.set("NOPE", 1)


def test_mapping_and_index_order():
    store = ParamStore(specs=SPECS, values={"A_COUNT": 7})
    assert list(store) == ["A_GAIN", "A_MODE", "A_COUNT"] and len(store) == 3
    assert store["A_COUNT"] == 7 and store.get("A_GAIN") == 1.5 and store.get("MISSING", 9) == 9
    assert store.index("A_MODE") == 1 and store.name_at(2) == "A_COUNT"
    with pytest.raises(ParamError, match="out of range"):
        store.name_at(3)
    assert store.spec("A_GAIN").unit == "1/s"


def test_yaml_round_trip_and_errors_name_the_file(tmp_path):
    store = ParamStore(specs=SPECS)
    store.set("A_GAIN", 4.25)
    path = tmp_path / "p.yaml"
    store.save_yaml(path)
    other = ParamStore(specs=SPECS)
    other.load_yaml(path)
    assert dict(other) == dict(store)
    bad = tmp_path / "bad.yaml"
    bad.write_text("A_GAIN: 99\n")
    with pytest.raises(ParamError, match="bad.yaml.*A_GAIN"):
        other.load_yaml(bad)
    assert other["A_GAIN"] == 4.25
    bad.write_text("- not a mapping\n")
    with pytest.raises(ParamError, match="mapping"):
        other.load_yaml(bad)
    with pytest.raises(ParamError, match="cannot read"):
        other.load_yaml(tmp_path / "missing.yaml")


def test_the_whole_schema_is_declared_once_and_fully():
    specs = all_param_specs()
    names = [s.name for s in specs]
    assert len(names) == len(set(names))
    for s in specs:
        assert s.description.strip() and isinstance(s.unit, str)
        assert s.min <= s.default <= s.max
        if s.values is not None:
            assert s.type == "int" and s.default in s.values
    store = make_param_store()
    assert store["CTRL_TYPE"] == 0 and store["CTRL_MASS"] == 4.0
    assert (store["PAP_KR"], store["PAP_KW"], store["PAP_KV"]) == (11.0, 4.8, 1.5)  # eq. (28)
