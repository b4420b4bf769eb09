"""What the one-shot vehicle commands (``arm``, ``disarm``, ``takeoff``, ``land``, ``rtl``,
``mode``, ``goto``, ``resume``) share: send one MAVLink command, print one line with its
COMMAND_ACK result name and the reason the vehicle gave (its STATUSTEXTs right after the ACK),
exit 0 only when ACCEPTED.

A command module built on it defines ``add_arguments(p)`` and ``send(link, args, say) ->
(label, result)``; :func:`one_shot` makes its ``run``.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import TextIO

from gcs_tools.commands._common import EXIT_FAILED, EXIT_OK, guarded, open_link
from gcs_tools.link import AUTOPILOT, SIMULATOR, mavlink2
from gcs_tools.link.transport import RESULT_NAMES

REASON_WAIT_S = 0.15  # the reason's STATUSTEXT follows its ACK within a loop iteration or two
# the ground links' own notices are not a command's reason (peers joining, leaving, refused)
_LINK_NOTICE = re.compile(r"^(gcs|api) link\b")


def result_name(result: int) -> str:
    return RESULT_NAMES.get(int(result), str(result))


def reasons(link, since: int, components=(AUTOPILOT[1], SIMULATOR[1])) -> str:
    """The vehicle's STATUSTEXTs since ``since`` (a ``len(link.statustexts)``), joined."""
    return "; ".join(
        text
        for comp, _sev, text, _id in link.statustexts.since(since)
        if comp in components and not _LINK_NOTICE.match(text)
    )


def result_line(label: str, result: int, why: str = "") -> str:
    """``label: RESULT`` (``: reason`` when the vehicle gave one)."""
    return f"{label}: {result_name(result)}" + (f" ({why})" if why else "")


def one_shot(name: str, send: Callable, follow: Callable | None = None) -> Callable:
    """The ``run(args, out, err)`` of a command whose ``send(link, args, say)`` returns
    (label, MAV_RESULT): one line on stdout, exit 0 when ACCEPTED, 1 otherwise. With ``follow``
    (a flying command: ``takeoff``, ``goto``) an ACCEPTED command is then watched unless
    ``--no-wait``: ``follow(link, args, say, out)`` prints what the vehicle did and raises
    :class:`gcs_tools.link.watch.FlightFailure` (exit 1, the reason) when it crashed,
    flipped, was disarmed by a failsafe or did not reach the target."""

    def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
        def body(out: TextIO, err: TextIO) -> int:
            def say(text: str) -> None:
                err.write(f"{name}: {text}\n")
                err.flush()

            with open_link(args, name, err) as link:
                since = len(link.statustexts)
                label, result = send(link, args, say)
                link.pump(REASON_WAIT_S)
                out.write(result_line(label, result, reasons(link, since)) + "\n")
                out.flush()
                if result == mavlink2.MAV_RESULT_ACCEPTED and follow is not None and not args.no_wait:
                    follow(link, args, say, out)
            return EXIT_OK if result == mavlink2.MAV_RESULT_ACCEPTED else EXIT_FAILED

        return guarded(name, body, out, err)

    return run


def add_no_wait(p) -> None:
    """``--no-wait``: return at the command's ACK instead of watching the flight."""
    p.add_argument(
        "--no-wait",
        action="store_true",
        help="return at the COMMAND_ACK (default: watch the vehicle until it is there; exit 1 with the "
        "reason when it crashed, flipped, was disarmed or did not get there)",
    )


__all__ = ["add_no_wait", "one_shot", "result_line", "result_name", "reasons", "REASON_WAIT_S"]
