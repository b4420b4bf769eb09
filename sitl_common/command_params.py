"""The parameters of a COMMAND_LONG / COMMAND_INT, checked once before any handler (both
processes): NaN means "unset" (MAVSDK fills unused parameters with NaN), every other value must
be finite and within +-2^31. No command of this project takes a value beyond that (message ids,
intervals in us, enumerations, the 21196 force magic, metres, seconds), and an int() of it or a
pack into an int32 field would fail or wrap; +-inf raises in int(). Such a command is DENIED
with :func:`param_problem`'s reason, its handler never runs."""

from __future__ import annotations

import math

MAX_COMMAND_PARAM = 2.0**31  # |value| above this is refused (COMMAND_INT's int32 x, y are within it)


def command_params(msg, is_int: bool) -> list[float | None]:
    """param1..param7 of a pymavlink COMMAND_LONG / COMMAND_INT (x, y, z for 5-7 of the latter),
    None where NaN (unset)."""
    if is_int:
        raw = [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z]
    else:
        raw = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
    return [None if (p is None or p != p) else float(p) for p in raw]


def param_problem(params) -> str | None:
    """Why the first bad parameter of ``params`` (None = unset) is refused ("param2=inf out of
    range"), or None when all are finite and within +-MAX_COMMAND_PARAM."""
    for i, p in enumerate(params, 1):
        if p is not None and not (math.isfinite(p) and abs(p) <= MAX_COMMAND_PARAM):
            return f"param{i}={p:g} out of range"  # short: one STATUSTEXT with the command's number
    return None
