"""The parameter protocol's message fields, as both processes read and write them.

``PARAM_VALUE`` carries (param_id, param_value, param_type, param_count, param_index). The
autopilot sends integer parameters bytewise as PX4 does (``sitl_common.px4``); the simulator
sends every SIM_* value as REAL32 (``ints_bytewise=False``). A request names a parameter by
index when ``param_index >= 0``, else by ``param_id`` (NUL padded, bytes or str as pymavlink
gives it).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.params import ParamStore
from sitl_common.px4 import encode_param_value


def param_name(raw: bytes | str) -> str:
    """A request's ``param_id`` as a name (bytes decoded as ASCII, NUL padding dropped)."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")


def param_lookup(params: ParamStore, param_index: int, param_id: bytes | str) -> int:
    """The index a PARAM_REQUEST_READ names; :class:`sitl_common.params.ParamError` (naming the
    index or the name) when there is no such parameter."""
    if param_index >= 0:
        params.name_at(param_index)
        return int(param_index)
    return params.index(param_name(param_id))


def param_value_fields(
    params: ParamStore, index: int, ints_bytewise: bool = True
) -> tuple[bytes, float, int, int, int]:
    """``PARAM_VALUE``'s fields for the parameter at ``index`` of ``params``."""
    name = params.name_at(index)
    is_int = ints_bytewise and params.spec(name).type == "int"
    kind = mavlink2.MAV_PARAM_TYPE_INT32 if is_int else mavlink2.MAV_PARAM_TYPE_REAL32
    return name.encode("ascii"), encode_param_value(params[name], is_int), kind, len(params), index
