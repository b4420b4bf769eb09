"""``sitl-gcs mission upload FILE | start | clear``: the mission protocol.

``upload`` sends MISSION_COUNT and answers each MISSION_REQUEST_INT with the file's
MISSION_ITEM_INT (:mod:`gcs_tools.mission_file`: YAML in local NED, QGC WPL 110, or a
QGroundControl ``.plan``, whose mission, geofence and rally points are uploaded each with its
mission type, an empty part clearing the vehicle's), then prints the MISSION_ACK of each (the
vehicle's reason when it refuses one). ``start`` sends MAV_CMD_MISSION_START
(the autopilot enters Mission mode; armed on the ground it first climbs to MIS_TAKEOFF_ALT when
the first item is not a take-off), arming the vehicle first when it is disarmed (the autopilot
refuses a disarmed start; as ``takeoff``, the tool arms, then starts at once), then (unless
``--no-wait``) watches the flight to its end: exit 0 when the vehicle landed and disarmed, or holds
after the last item; exit 1 with the reason when it crashed, flipped, was disarmed by a failsafe
(``gcs_tools.link.watch``) or did not finish within ``MISSION_BUDGET_S`` of simulated time.
``clear`` sends MISSION_CLEAR_ALL.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from gcs_tools.commands._actions import add_no_wait, reasons, result_line
from gcs_tools.commands._common import EXIT_FAILED, EXIT_OK, UsageError, add_connect, guarded, open_link
from gcs_tools.link import LinkError, mavlink2

MISSION_BUDGET_S = 1800.0  # simulated time a watched mission may take
ITEM_TIMEOUT_S = 3.0  # the vehicle asks for the next item within a loop iteration; this is slack
_MISSION = mavlink2.MAV_MISSION_TYPE_MISSION
_FENCE = mavlink2.MAV_MISSION_TYPE_FENCE
_RALLY = mavlink2.MAV_MISSION_TYPE_RALLY


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    sub = p.add_subparsers(dest="action", metavar="ACTION", parser_class=type(p))
    sub.required = True
    q = sub.add_parser("upload", help="upload a mission file (YAML in local NED, QGC WPL 110, or a QGC .plan)")
    q.add_argument("file", type=Path, metavar="FILE")
    add_connect(q)
    q = sub.add_parser("start", help="fly the uploaded mission (MAV_CMD_MISSION_START)")
    add_no_wait(q)
    add_connect(q)
    add_connect(sub.add_parser("clear", help="delete the uploaded mission (MISSION_CLEAR_ALL)"))


def ack_name(result: int) -> str:
    """ACCEPTED, INVALID_PARAM5_X, ... (MAV_MISSION_RESULT without its prefix, as COMMAND_ACK
    results are printed)."""
    e = mavlink2.enums["MAV_MISSION_RESULT"]
    return e[result].name.removeprefix("MAV_MISSION_") if result in e else str(result)


def upload(link, items, mission_type: int = _MISSION) -> int:
    """The MAV_MISSION_RESULT of uploading ``items`` (:class:`gcs_tools.mission_file.Item`) as
    ``mission_type`` (MAV_MISSION_TYPE: mission, fence, rally)."""
    sysid, comp = link.autopilot
    link._send(link.mav.mission_count_encode(sysid, comp, len(items), mission_type))
    while True:
        m = link.wait_for(
            lambda m: (
                m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
                and (m.get_srcSystem(), m.get_srcComponent()) == (sysid, comp)
                and m.mission_type == mission_type
            ),
            ITEM_TIMEOUT_S,
            "MISSION_REQUEST_INT or MISSION_ACK",
        )
        if m.get_type() == "MISSION_ACK":
            return m.type
        if not 0 <= m.seq < len(items):
            raise LinkError(f"the vehicle asked for item {m.seq} of {len(items)}")
        it = items[m.seq]
        link._send(
            link.mav.mission_item_int_encode(
                sysid, comp, m.seq, it.frame, it.command, 0, 1, *it.params, it.x, it.y, it.z, mission_type
            )
        )


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from gcs_tools import mission_file

        parts = None
        if args.action == "upload":
            try:
                if mission_file.is_plan(args.file):
                    plan = mission_file.load_plan(args.file)
                    parts = [("mission", plan.mission, _MISSION), ("fence", plan.fence, _FENCE),
                             ("rally", plan.rally, _RALLY)]  # fmt: skip
                else:
                    parts = [("mission", mission_file.load(args.file), _MISSION)]
            except mission_file.MissionFileError as exc:
                raise UsageError(str(exc)) from None
        with open_link(args, "mission", err) as link:
            since = len(link.statustexts)
            if args.action == "upload":
                ok = True
                for name, items, mission_type in parts:
                    result = upload(link, items, mission_type)
                    link.pump(0.15)
                    why = reasons(link, since)
                    since = len(link.statustexts)
                    label = "mission upload" if name == "mission" else f"{name} upload"
                    out.write(f"{label}: {len(items)} items: {ack_name(result)}" + (f" ({why})" if why else "") + "\n")
                    ok = ok and result == mavlink2.MAV_MISSION_ACCEPTED
                return EXIT_OK if ok else EXIT_FAILED
            if args.action == "clear":
                link._send(link.mav.mission_clear_all_encode(*link.autopilot, _MISSION))
                ack = link.wait_for(
                    lambda m: m.get_type() == "MISSION_ACK" and m.get_srcSystem() == link.system_id,
                    ITEM_TIMEOUT_S,
                    "MISSION_ACK",
                )
                out.write(f"mission clear: {ack_name(ack.type)}\n")
                return EXIT_OK if ack.type == mavlink2.MAV_MISSION_ACCEPTED else EXIT_FAILED
            from gcs_tools.link.flight import heartbeat_state
            from gcs_tools.link.watch import VehicleWatch

            armed, _ = heartbeat_state(link)
            if not armed:  # as takeoff: arm, then start at once (COM_DISARM_PRFLT would disarm a wait)
                err.write("mission: arming\n")
                result = link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0), check=False)
                if result != mavlink2.MAV_RESULT_ACCEPTED:
                    link.pump(0.15)
                    out.write(result_line("mission start: arm", result, reasons(link, since)) + "\n")
                    return EXIT_FAILED
            watch = VehicleWatch(link, "mission")
            result = link.command_long(mavlink2.MAV_CMD_MISSION_START, (0, 0), check=False)
            link.pump(0.15)
            out.write(result_line("mission start", result, reasons(link, since)) + "\n")
            if result != mavlink2.MAV_RESULT_ACCEPTED:
                return EXIT_FAILED
            if not getattr(args, "no_wait", False):
                _follow(link, watch, out)
            return EXIT_OK

    return guarded("mission", body, out, err)


def _follow(link, watch, out: TextIO) -> None:
    """Watch the mission to its end (module docstring)."""
    from gcs_tools.link.flight import heartbeat_state
    from gcs_tools.link.watch import wait_until

    seen_mission = [False]

    def done(lp) -> bool:
        armed, mode = heartbeat_state(link)
        seen_mission[0] = seen_mission[0] or mode in ("MISSION", "RTL", "TAKEOFF")
        if not armed:
            if "landed" in watch.texts(5):
                return True
            watch.fail(
                "the vehicle disarmed before the mission's end" + (f" ({watch.texts()})" if watch.texts() else "")
            )
        return seen_mission[0] and mode == "HOLD"

    lp = wait_until(watch, done, MISSION_BUDGET_S, "the mission", MISSION_BUDGET_S, expect_armed=False)
    armed, _ = heartbeat_state(link)
    where = f"N E D [{lp.x:+.2f} {lp.y:+.2f} {lp.z:+.2f}] m"
    out.write(f"mission: done, {'holding at' if armed else 'landed and disarmed at'} {where}\n")


__all__ = ["add_arguments", "run", "upload"]
