"""MAV_CMD_INJECT_FAILURE (420) at the simulator, where the parts are: the request's parameters
(hostile: from the network) -> :meth:`simulator.session.Session.inject_failure` -> the answer.

Answered only when addressed to the simulator's component (25): directly by a tool on the sim
port, or relayed by the autopilot (which answers the ground stations; a broadcast is the
autopilot's to answer, so the vehicle never sends two ACKs). The COMMAND_ACK carries the result
(ACCEPTED, DENIED, UNSUPPORTED) and in ``result_param2`` a ``sitl_common.failures.DETAIL_*``
code; a refusal also gets a STATUSTEXT with the reason to the sender, an applied injection a
STATUSTEXT to everyone ("failure injected: motor 1 off", through the session's messages).
"""

from __future__ import annotations

from sitl_common import failures as F
from sitl_common.command_params import param_problem


def inject_failure(params: list, session) -> tuple[int, int, str | None]:
    """``params`` = param1..7 (None = NaN). Returns (MAV_RESULT, detail code, reason for the
    sender or None). Nothing changes unless the result is ACCEPTED."""
    problem = param_problem(params)
    if problem is not None:
        return F.RESULT_DENIED, F.DETAIL_BAD_PARAMS, f"inject failure denied: {problem}"
    try:
        unit, ftype, instance = F.parse_request(params[0], params[1], params[2])
    except F.FailureRequestError as exc:
        return F.RESULT_DENIED, F.DETAIL_BAD_PARAMS, f"inject failure denied: {exc}"
    res = session.inject_failure(unit, ftype, instance)
    return res.result, res.detail, None if res.accepted else res.text
