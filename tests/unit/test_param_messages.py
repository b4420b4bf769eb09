"""The parameter protocol's fields shared by both processes (sitl_common.param_messages)."""

from __future__ import annotations

import struct

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.param_messages import param_lookup, param_name, param_value_fields
from sitl_common.params import ParamError, ParamSpec, ParamStore

STORE = ParamStore(
    [ParamSpec("A_GAIN", 1.5, 0.0, 10.0, "", "a float"), ParamSpec("B_MODE", 2, 0, 5, "", "an int", type="int")]
)


def test_ints_travel_bytewise_unless_asked_for_real32():
    name, value, kind, count, index = param_value_fields(STORE, 1)
    assert (name, kind, count, index) == (b"B_MODE", mavlink2.MAV_PARAM_TYPE_INT32, 2, 1)
    assert struct.pack("<f", value) == struct.pack("<i", 2)  # PX4's bytewise integer
    assert param_value_fields(STORE, 1, ints_bytewise=False) == (b"B_MODE", 2.0, mavlink2.MAV_PARAM_TYPE_REAL32, 2, 1)
    assert param_value_fields(STORE, 0) == (b"A_GAIN", 1.5, mavlink2.MAV_PARAM_TYPE_REAL32, 2, 0)


def test_lookup_by_index_or_by_nul_padded_name_and_a_clear_error():
    assert param_lookup(STORE, 1, "") == 1
    assert param_lookup(STORE, -1, b"A_GAIN\x00\x00") == 0 and param_name("B_MODE\x00") == "B_MODE"
    with pytest.raises(ParamError, match="index 7"):
        param_lookup(STORE, 7, "")
    with pytest.raises(ParamError, match="unknown parameter 'NOPE'"):
        param_lookup(STORE, -1, b"NOPE")
