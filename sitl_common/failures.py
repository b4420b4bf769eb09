"""Failure injection's vocabulary, shared by both processes: PX4's MAV_CMD_INJECT_FAILURE (420).

param1 unit: GYRO 0, ACCEL 1, MAG 2, BARO 3, GPS 4, MOTOR 101 (the units this stack knows; PX4's
others, OPTICAL_FLOW 5 ... MAVLINK_SIGNAL 105, are UNSUPPORTED); param2 type: OK 0 (clear), OFF 1,
STUCK 2, GARBAGE 3, WRONG 4, SLOW 5, DELAYED 6, INTERMITTENT 7; param3 instance: 0 all, else
1-based. The same numbers as pymavlink's FAILURE_UNIT_* / FAILURE_TYPE_*.

:func:`parse_request` turns the command's three parameters, as they arrive from the network
(floats, NaN = unset), into integers or a reason to DENY them; scenario files name units and
types by the words of :data:`UNIT_NAMES` / :data:`TYPE_NAMES`.

The simulator answers with a COMMAND_ACK whose ``result_param2`` is one of the ``DETAIL_*``
codes (project-specific; 0 = nothing to add), so that a requester behind the autopilot gets the
same answer as one talking to the simulator directly; the reason in words is a STATUSTEXT.
"""

from __future__ import annotations

import math

MAV_CMD_INJECT_FAILURE = 420

UNITS: dict[int, str] = {0: "gyro", 1: "accel", 2: "mag", 3: "baro", 4: "gps", 101: "motor"}
TYPES: dict[int, str] = {
    0: "ok", 1: "off", 2: "stuck", 3: "garbage", 4: "wrong", 5: "slow", 6: "delayed", 7: "intermittent",
}  # fmt: skip
UNIT_NAMES: dict[str, int] = {name: code for code, name in UNITS.items()}
TYPE_NAMES: dict[str, int] = {name: code for code, name in TYPES.items()}
UNIT_MOTOR = 101
TYPE_OK, TYPE_OFF, TYPE_WRONG, TYPE_SLOW = 0, 1, 4, 5
PX4_OTHER_UNITS = (5, 6, 7, 8, 100, 102, 103, 104, 105)  # known to PX4, not simulated here
MAX_INSTANCE = 255

# MAV_RESULT values (pymavlink's numbers; sitl_common stays free of the dialect here)
RESULT_ACCEPTED, RESULT_DENIED, RESULT_UNSUPPORTED, RESULT_FAILED = 0, 2, 3, 4
RESULT_IN_PROGRESS = 5

# COMMAND_ACK result_param2 of the simulator's answer (and the autopilot's relay of it)
DETAIL_NONE = 0
DETAIL_BAD_PARAMS = 1  # NaN, inf, non-integer or out-of-range unit / type / instance
DETAIL_UNIT_UNSUPPORTED = 2  # a unit this simulator does not model (or no sensor suite)
DETAIL_TYPE_UNSUPPORTED = 3  # a known unit, a type not implemented for it
DETAIL_NO_INSTANCE = 4  # instance beyond the parts the vehicle has
DETAIL_DISABLED = 5  # SYS_FAILURE_EN = 0 (autopilot)
DETAIL_TIMEOUT = 6  # the simulator did not answer (autopilot)
DETAIL_BUSY = 7  # too many injections waiting for the simulator (autopilot)


class FailureRequestError(ValueError):
    """A request that cannot be understood (answered DENIED with this reason)."""


def _integer(name: str, value, lo: int, hi: int) -> int:
    if value is None:
        raise FailureRequestError(f"{name} missing (NaN)")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise FailureRequestError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise FailureRequestError(f"{name} must be finite, got {x}")
    if x != math.floor(x):
        raise FailureRequestError(f"{name} must be an integer, got {x:g}")
    if not lo <= x <= hi:
        raise FailureRequestError(f"{name} must be in {lo}..{hi}, got {x:g}")
    return int(x)


def parse_request(p1, p2, p3) -> tuple[int, int, int]:
    """(unit, type, instance) from MAV_CMD_INJECT_FAILURE's param1..3 (None = NaN).

    Raises FailureRequestError (-> DENIED) for a missing, non-finite or non-integer value, a
    type outside 0..7, an instance outside 0..255 or a unit outside 0..255 (PX4's enum; a unit
    in range that is not simulated is UNSUPPORTED, decided by the simulator). A missing
    instance (NaN) means 0, all.
    """
    unit = _integer("unit (param1)", p1, 0, 255)
    ftype = _integer("failure type (param2)", p2, 0, max(TYPES))
    instance = 0 if p3 is None else _integer("instance (param3)", p3, 0, MAX_INSTANCE)
    return unit, ftype, instance


def describe(unit: int, ftype: int, instance: int) -> str:
    """'motor 1 off', 'gps all ok', 'unit 7 type 2 instance 1' in words."""
    u = UNITS.get(unit, f"unit {unit}")
    t = TYPES.get(ftype, f"type {ftype}")
    return f"{u} {'all' if instance == 0 else instance} {t}"


__all__ = [
    "MAV_CMD_INJECT_FAILURE", "UNITS", "TYPES", "UNIT_NAMES", "TYPE_NAMES", "UNIT_MOTOR", "TYPE_OK", "TYPE_OFF",
    "TYPE_WRONG", "TYPE_SLOW", "FailureRequestError", "parse_request", "describe",
]  # fmt: skip
