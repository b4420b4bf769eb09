"""``sitl-gcs telemetry``: one status line, refreshed in place, until Ctrl-C or ``--duration``.

Shows the autopilot's mode and armed state, position [m] and speed [m/s] (LOCAL_POSITION_NED),
attitude error [rad] (NAMED_VALUE_FLOAT ATT_ERR), tether tension [N] (the simulator's TETHER_N)
and the autopilot's clock (simulated time in lockstep). ``PAUSED`` when the simulator's
heartbeat (forwarded by the autopilot) says MAV_STATE_STANDBY, i.e. simulated time stands still
(``sitl-gcs resume``); ``NO SIM`` when no simulator heartbeat came for 3 s. The vehicle's
STATUSTEXTs go on lines of their own (``[1] text``: 1 the autopilot, 25 the simulator). Not a
terminal: one line per refresh.
"""

from __future__ import annotations

import argparse
import math
from typing import TextIO

from gcs_tools.commands._common import EXIT_OK, add_connect, guarded, open_link, positive_float
from gcs_tools.link import mavlink2, mode_name

SIM_SILENT_S = 3.0  # no simulator heartbeat for this long [s wall]: NO SIM


def sim_state(link, now_s: float | None = None) -> str:
    """'PAUSED', 'NO SIM' or '' (running, or nothing known yet) from the simulator's heartbeat."""
    seen = getattr(link, "_sim_hb_wall", None)
    if seen is None:
        return ""
    now_s = link.clock() if now_s is None else now_s
    if now_s - seen > SIM_SILENT_S:
        return "NO SIM"
    hb = link.get("HEARTBEAT", link.simulator)
    return "PAUSED" if hb is not None and hb.system_status == mavlink2.MAV_STATE_STANDBY else ""


def status_line(link, now_s: float | None = None) -> str:
    hb = link.get("HEARTBEAT", link.autopilot)
    lp = link.get("LOCAL_POSITION_NED", link.autopilot)
    parts = []
    sim = sim_state(link, now_s)
    if sim:
        parts.append(sim)
    if hb is not None:
        armed = bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
        parts.append(f"{mode_name(hb.custom_mode):8s} {'ARMED' if armed else 'disarmed':8s}")
    if lp is not None:
        speed = math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2)
        parts.append(
            f"t {lp.time_boot_ms * 1e-3:8.2f} s  x [{lp.x:+7.2f} {lp.y:+7.2f} {lp.z:+7.2f}] m  |v| {speed:5.2f} m/s"
        )
    att = getattr(link, "_att_err", None)
    ten = getattr(link, "_tension", None)
    parts.append(f"att err {att:.3f} rad" if att is not None else "att err -")
    parts.append(f"tether {ten:.1f} N" if ten is not None else "tether -")
    return "  ".join(parts) if parts else "(no telemetry yet)"


def _track_named(link):
    def handler(msg):
        if msg.get_type() == "HEARTBEAT" and (msg.get_srcSystem(), msg.get_srcComponent()) == link.simulator:
            link._sim_hb_wall = link.clock()
        elif msg.get_type() == "NAMED_VALUE_FLOAT":
            name = str(msg.name).rstrip("\x00")
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if src == link.autopilot and name == "ATT_ERR":
                link._att_err = float(msg.value)
            elif src == link.simulator and name == "TETHER_N":
                link._tension = float(msg.value)

    link.handlers.append(handler)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    p.add_argument(
        "--duration",
        type=positive_float,
        default=None,
        metavar="S",
        help="stop after S wall seconds (default: until Ctrl-C)",
    )
    p.add_argument("--refresh", type=positive_float, default=5.0, metavar="HZ", help="refresh rate (default 5)")
    add_connect(p)


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        with open_link(args, "telemetry", err) as link:
            _track_named(link)
            tty = hasattr(out, "isatty") and out.isatty()
            end = math.inf if args.duration is None else link.clock() + args.duration
            try:
                seen = len(link.statustexts)
                while link.clock() < end:
                    link.pump(min(1.0 / args.refresh, max(0.0, end - link.clock())))
                    for comp, _sev, text, _id in link.statustexts.since(seen):  # the vehicle's messages
                        if comp in (link.autopilot[1], link.simulator[1]):
                            out.write(("\r\x1b[2K" if tty else "") + f"[{comp}] {text}\n")
                    seen = len(link.statustexts)
                    line = status_line(link)
                    out.write(("\r\x1b[2K" + line) if tty else line + "\n")
                    out.flush()
            except KeyboardInterrupt:
                pass
            if tty:
                out.write("\n")
        return EXIT_OK

    return guarded("telemetry", body, out, err)


__all__ = ["add_arguments", "run", "status_line"]
