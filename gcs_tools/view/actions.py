"""The live view's buttons: each is the ``send`` of the ``sitl-gcs`` command of the same name
(``arm``, ``takeoff``, ``land``, ``rtl``, ``resume``; ``pause`` is the simulator's
MAV_CMD_DO_PAUSE_CONTINUE that ``sitl-gcs scenario`` sends), so a button does exactly what the
command line does, without the watching the command line adds after the ACK.

:func:`parse_request` checks a request body (hostile input: any JSON) and returns the
:class:`Request` or raises :class:`BadRequest` with the reason; nothing is sent then.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass

MAX_BODY_BYTES = 4096
TAKEOFF_MAX_M = 100.0  # a button's take-off altitude must lie in (0, this] [m]
TAKEOFF_DEFAULT_M = 2.0


class BadRequest(ValueError):
    """A request the view refuses (HTTP 400), with the reason."""


@dataclass(frozen=True)
class Request:
    system: int
    command: str
    altitude_m: float | None = None


def _send_arm(link, req: Request, say):
    from gcs_tools.commands import arm

    return arm.send(link, argparse.Namespace(force=False), say)


def _send_takeoff(link, req: Request, say):
    from gcs_tools.commands import takeoff

    return takeoff.send(link, argparse.Namespace(altitude=req.altitude_m), say)


def _send_land(link, req: Request, say):
    from gcs_tools.commands import land

    return land.send(link, argparse.Namespace(), say)


def _send_rtl(link, req: Request, say):
    from gcs_tools.commands import rtl

    return rtl.send(link, argparse.Namespace(), say)


def _send_resume(link, req: Request, say):
    from gcs_tools.commands import resume

    return resume.send(link, argparse.Namespace(), say)


def _send_pause(link, req: Request, say):
    return "pause (simulated time stands still)", link.pause_simulator(True, check=False)


ACTIONS = {
    "arm": _send_arm,
    "takeoff": _send_takeoff,
    "land": _send_land,
    "rtl": _send_rtl,
    "pause": _send_pause,
    "resume": _send_resume,
}


def parse_request(body: bytes, systems) -> Request:
    """The request in ``body`` (JSON ``{"system": N, "command": NAME, "altitude_m": ALT}``) for one
    of ``systems``; :class:`BadRequest` naming what is wrong."""
    if len(body) > MAX_BODY_BYTES:
        raise BadRequest(f"body over {MAX_BODY_BYTES} bytes")
    try:
        doc = json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise BadRequest(f"not JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise BadRequest("expected a JSON object")
    unknown = set(doc) - {"system", "command", "altitude_m"}
    if unknown:
        raise BadRequest(f"unknown field(s): {', '.join(sorted(map(str, unknown)))}")
    command = doc.get("command")
    if not isinstance(command, str) or command not in ACTIONS:
        raise BadRequest(f"unknown command {command!r}: one of {', '.join(ACTIONS)}")
    system = doc.get("system")
    if isinstance(system, bool) or not isinstance(system, int) or system not in systems:
        raise BadRequest(f"system {system!r} is not one of this view's: {sorted(systems)}")
    alt = doc.get("altitude_m")
    if command == "takeoff":
        alt = TAKEOFF_DEFAULT_M if alt is None else alt
        if isinstance(alt, bool) or not isinstance(alt, (int, float)) or not math.isfinite(alt):
            raise BadRequest(f"altitude_m {alt!r}: a number")
        if not 0 < alt <= TAKEOFF_MAX_M:
            raise BadRequest(f"altitude_m {alt!r}: in (0, {TAKEOFF_MAX_M:g}] m")
        alt = float(alt)
    elif alt is not None:
        raise BadRequest(f"altitude_m is for takeoff only, not {command}")
    return Request(system, command, alt)


__all__ = ["ACTIONS", "BadRequest", "Request", "parse_request", "MAX_BODY_BYTES"]
