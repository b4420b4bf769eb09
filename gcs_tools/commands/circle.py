"""``sitl-gcs circle``: fly a horizontal circle x_d(t) = c + r [cos wt, sin wt, 0] in OFFBOARD.

The centre (``--center``, else the vehicle's position: at its altitude when in the air, 2.5 m
above it on the ground, decided from the landed state once it is known) is printed. Arms and
takes off (NAV_TAKEOFF to ``-center D`` above the vehicle) when it is on the ground, then either
- ``--upload`` (default): pauses the simulator (when it answers), uploads the whole path ahead,
  stamped with future ``time_boot_ms`` on the autopilot's clock, with position, velocity and
  acceleration feed-forward and yaw, enters OFFBOARD (DO_SET_MODE, PX4 main mode 6) and lets
  time run again. The pause is released on every way out (error, Ctrl-C, SIGTERM;
  ``_flight.SimulatorPause``);
- ``--stream --rate HZ``: streams live setpoints at HZ (wall clock) computed at the autopilot's
  clock, enters OFFBOARD once the stream runs, and asks for Hold at the end.
The path starts where the vehicle is, at rest, and ramps onto the circle (a straight
minimum-jerk approach to its nearest point, then the angular rate rising along a half cosine: the
mirror of the run-out), so that a law that tracks x_d(t) by time sees no step. It does not end
at the circle's scheduled end point, which a lagging vehicle has not
reached: it slows down along the circle to a stop and dwells there
(:mod:`gcs_tools.circle_path`), where the autopilot then holds; ``--then land`` lands there
instead. Progress once per second; at the end the tracking result over the circle's second
half: mean distance to the circle [m] and mean speed [m/s] against r*|w|, and what follows.
Exit 1 with the reason when the vehicle crashed, flipped or was disarmed by a failsafe on the
way (``gcs_tools.link.watch``), or did not fly the circle (mean path error over its second
half above :data:`TRACK_FAIL_FRACTION` x the radius).
"""

from __future__ import annotations

import argparse
import math
from typing import TextIO

import numpy as np

from gcs_tools.commands._common import (
    EXIT_FAILED,
    EXIT_OK,
    UsageError,
    add_connect,
    finite_float,
    guarded,
    open_link,
    positive_float,
)
from gcs_tools.link import PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER, LinkError, mavlink2
from gcs_tools.link.tables import Track
from gcs_tools.link.watch import VehicleWatch
from gcs_tools.runners.plan import upload_samples  # with the module: ~0.6 s of imports in run() = a stale centre

TRACK_FAIL_FRACTION = 0.5  # mean path error over the circle's second half, in radii, that fails it

DEFAULT_ALTITUDE_M = 2.5


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    p.add_argument("--radius", type=positive_float, required=True, metavar="R", help="radius r [m]")
    p.add_argument(
        "--omega",
        type=finite_float,
        required=True,
        metavar="W",
        help="angular rate w [rad/s], > 0 clockwise seen from above (north -> east)",
    )
    p.add_argument(
        "--center",
        type=finite_float,
        nargs=3,
        default=None,
        metavar=("N", "E", "D"),
        help="centre NED [m] (default: the vehicle's position; its altitude in the air, "
        f"{DEFAULT_ALTITUDE_M:g} m above it on the ground; printed)",
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        default=None,
        metavar="S",
        help="flight time on the circle [s of the autopilot's clock] (default: 2 revolutions)",
    )
    p.add_argument("--yaw", type=finite_float, default=0.0, metavar="RAD", help="heading psi_d [rad] (default 0)")
    p.add_argument(
        "--then",
        choices=("hold", "land"),
        default="hold",
        help="after the circle's run-out: hold at its end point (default) or land there",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--upload", action="store_true", help="upload the whole circle ahead (default)")
    mode.add_argument("--stream", action="store_true", help="stream live setpoints instead")
    p.add_argument("--rate", type=positive_float, default=50.0, metavar="HZ", help="--stream rate [Hz] (default 50)")
    p.add_argument(
        "--sample-dt",
        type=positive_float,
        default=0.005,
        metavar="S",
        help="--upload sample spacing [s] (default 0.005; whole milliseconds)",
    )
    add_connect(p)


def path_distance(x, center, radius) -> float:
    rho = math.hypot(x[0] - center[0], x[1] - center[1])
    return math.hypot(rho - radius, x[2] - center[2])


def landed_state(link, timeout_s: float = 3.0):
    """The autopilot's EXTENDED_SYS_STATE (asked for with REQUEST_MESSAGE when none came yet);
    LinkError when it never comes: the default centre must not guess the landed state."""
    ext = link.get("EXTENDED_SYS_STATE", link.autopilot)
    if ext is not None:
        return ext

    def is_ext(m):
        return m.get_type() == "EXTENDED_SYS_STATE" and (m.get_srcSystem(), m.get_srcComponent()) == link.autopilot

    try:
        return link.wait_for(is_ext, 1.5, "EXTENDED_SYS_STATE")
    except LinkError:
        pass
    try:
        link.command_long(
            mavlink2.MAV_CMD_REQUEST_MESSAGE, (mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,), retries=1, check=False
        )
        return link.get("EXTENDED_SYS_STATE", link.autopilot) or link.wait_for(is_ext, timeout_s, "EXTENDED_SYS_STATE")
    except LinkError:
        raise LinkError(
            "the autopilot sends no EXTENDED_SYS_STATE, so whether it flies is unknown: give --center N E D"
        ) from None


def default_center(lp, in_air: bool) -> tuple[tuple[float, float, float], str]:
    """The centre when none is given: the current position; in the air at the current altitude,
    on the ground DEFAULT_ALTITUDE_M above it (the take-off altitude). Returns (NED [m], why)."""
    if in_air:
        return (lp.x, lp.y, lp.z), "in the air: the current position and altitude"
    take_off = lp.z - DEFAULT_ALTITUDE_M
    return (lp.x, lp.y, take_off), f"on the ground: the take-off altitude, {DEFAULT_ALTITUDE_M:g} m above it"


def _ensure_airborne(link, ext, altitude_m: float, say, timeout_s: float = 120.0) -> None:
    from gcs_tools.link.flight import heartbeat_state, wait_mode

    landed = ext.landed_state in (mavlink2.MAV_LANDED_STATE_ON_GROUND, mavlink2.MAV_LANDED_STATE_UNDEFINED)
    armed, mode = heartbeat_state(link)
    if not landed and armed:
        return
    if not armed:
        say("arming")
        link.arm()
    armed, mode = heartbeat_state(link)
    if mode == "HOLD" and ext.landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR:
        return  # armed in flight: the autopilot holds
    say(f"taking off to {altitude_m:g} m")
    link.takeoff(altitude_m)
    wait_mode(link, True, "TAKEOFF", 3.0)
    wait_mode(link, True, "HOLD", timeout_s)


def _fmt(v) -> str:
    return " ".join(f"{float(x):+.2f}" for x in v)


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from gcs_tools.circle_path import circle_path
        from gcs_tools.link.flight import SimulatorPause, autopilot_time_s, enter_offboard, upload_trajectory, wait_mode

        def say(text):
            err.write(f"circle: {text}\n")
            err.flush()

        if args.omega == 0:
            raise UsageError("--omega must be non-zero")
        from gcs_tools.link import PAUSER_COMPONENT

        with open_link(args, "circle", err, None if args.stream else PAUSER_COMPONENT) as link:
            lp = link.get("LOCAL_POSITION_NED", link.autopilot) or link.wait_for(
                lambda m: m.get_type() == "LOCAL_POSITION_NED", 3.0, "LOCAL_POSITION_NED"
            )
            ext = landed_state(link)
            in_air = ext.landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR
            lp = link.get("LOCAL_POSITION_NED", link.autopilot) or lp
            if args.center is not None:
                center, why = tuple(args.center), "given"
            else:
                center, why = default_center(lp, in_air)
            say(f"centre N E D [{_fmt(center)}] m ({why})")
            _ensure_airborne(link, ext, max(0.5, lp.z - center[2]), say)
            link.pump(0.1)
            lp = link.get("LOCAL_POSITION_NED", link.autopilot) or lp  # where the vehicle is now
            duration = args.duration or 2 * 2 * math.pi / abs(args.omega)
            path = circle_path(
                args.radius, args.omega, center, duration, sample_dt_s=max(args.sample_dt, 1e-3), yaw_rad=args.yaw,
                start_ned_m=(lp.x, lp.y, lp.z),
            )  # fmt: skip
            if path.circle_start_s > 0:
                here = _fmt((lp.x, lp.y, lp.z))
                say(f"ramp-in from N E D [{here}] m onto the circle over {path.circle_start_s:.2f} s")
            say(
                f"after {duration:g} s on the circle: slowing to a stop on it over "
                f"{path.stop_s - path.circle_end_s:.2f} s, at rest at N E D [{_fmt(path.end_point_ned_m)}] m, "
                f"then {args.then}"
            )
            watch = VehicleWatch(link, "circle")
            traj = path.trajectory()
            positions = Track()  # the autopilot's only, and bounded: anyone may send LOCAL_POSITION_NED
            link.handlers.append(
                lambda m: (
                    positions.append((m.time_boot_ms * 1e-3, (m.x, m.y, m.z), (m.vx, m.vy, m.vz)))
                    if m.get_type() == "LOCAL_POSITION_NED"
                    and (m.get_srcSystem(), m.get_srcComponent()) == link.autopilot
                    else None
                )
            )
            if args.stream:
                t0, t_end = _stream(link, traj, args, say, center, watch)
            else:
                with SimulatorPause(link, say) as pause:
                    if pause.paused:
                        say("simulator paused for the upload")
                    now = autopilot_time_s(link)
                    # not paused: upload further ahead; on a whole millisecond, the stamps' grid
                    t0 = math.ceil((now + (0.05 if pause.paused else 2.0)) * 1000.0) / 1000.0
                    try:
                        samples = upload_samples(
                            traj.t_s, traj.position_ned_m, traj.velocity_ned_m_s, traj.acceleration_ned_m_s2,
                            traj.yaw_rad, t0_s=t0, now_s=now,
                        )  # fmt: skip
                    except ValueError as exc:
                        raise LinkError(str(exc)) from None
                    n, _ = upload_trajectory(link, samples, progress=_progress(say, link.clock))
                    say(f"uploaded {n} samples; OFFBOARD from t = {t0:.2f} s")
                    enter_offboard(link)
                    pause.resume()
                t_end = t0 + path.end_s
                _follow(link, t0, t_end, center, args.radius, say, watch)
                try:
                    wait_mode(link, True, "HOLD", 10.0)
                except LinkError as exc:
                    watch.fail(str(exc))
            t_circle_end = t0 + path.circle_end_s
            t_half = t0 + path.circle_start_s + 0.5 * duration
            fl = [(t, x, v) for t, x, v in positions if t_half <= t <= t_circle_end]
            if not fl:
                say("no telemetry from the second half of the flight")
                return EXIT_FAILED
            err_m = float(np.mean([path_distance(x, center, args.radius) for _, x, _ in fl]))
            speed = float(np.mean([math.sqrt(sum(c * c for c in v)) for _, _, v in fl]))
            out.write(
                f"tracking (second half): path error {err_m:.3f} m, speed {speed:.2f} m/s "
                f"(r*|w| = {args.radius * abs(args.omega):.2f} m/s)\n"
            )
            if err_m > TRACK_FAIL_FRACTION * args.radius:
                watch.fail(
                    f"did not fly the circle: mean path error {err_m:.2f} m over its second half, more than "
                    f"{TRACK_FAIL_FRACTION:g} x the radius"
                )
            watch.check()
            _then(link, args.then, path.end_point_ned_m, out)
        return EXIT_OK

    return guarded("circle", body, out, err)


def _progress(say, clock, every_s: float = 1.0):
    """An upload progress callback that says ``uploading: n / total samples`` at most every
    ``every_s`` of ``clock`` (the link's wall clock)."""
    next_at = [clock() + every_s]

    def progress(n: int, total: int) -> None:
        if n < total and clock() >= next_at[0]:
            next_at[0] = clock() + every_s
            say(f"uploading: {n} / {total} samples")

    return progress


def _then(link, then: str, end_point, out: TextIO) -> None:
    """What follows the circle (``--then``): the autopilot already holds at the end point."""
    from gcs_tools.link.flight import wait_mode

    if then == "land":
        link.command_long(mavlink2.MAV_CMD_NAV_LAND, (0, 0, 0, math.nan, math.nan, math.nan, math.nan))
        wait_mode(link, True, "LAND", 3.0)
        out.write(f"then: landing below N E [{_fmt(end_point[:2])}] m (it disarms on the ground)\n")
    else:
        out.write(f"then: holding at N E D [{_fmt(end_point)}] m, armed (sitl-gcs land, rtl or goto next)\n")


def _follow(link, t0, t_end, center, radius, say, watch) -> None:
    next_report = link.clock() + 1.0
    while True:
        link.pump(0.05)
        watch.check()
        lp = link.get("LOCAL_POSITION_NED", link.autopilot)
        t = lp.time_boot_ms * 1e-3 if lp is not None else t0
        if t >= t_end:
            return
        if link.clock() > next_report and lp is not None:
            next_report = link.clock() + 1.0
            say(
                f"t = {t - t0:6.2f} s  path error {path_distance((lp.x, lp.y, lp.z), center, radius):.3f} m  "
                f"speed {math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2):.2f} m/s"
            )


def _stream(link, traj, args, say, center, watch):
    from gcs_tools.link.flight import autopilot_time_s, wait_mode

    period = 1.0 / args.rate
    now = autopilot_time_s(link)
    t0, t_end = now, now + traj.t_end_s
    entered = False
    sent = 0
    next_report = link.clock() + 1.0
    while True:
        watch.check()
        lp = link.get("LOCAL_POSITION_NED", link.autopilot)
        t = max(now, lp.time_boot_ms * 1e-3) if lp is not None else now
        if t >= t_end:
            break
        s = traj.sample(t - t0)
        link.send_setpoint(0, s.position_ned_m, s.velocity_ned_m_s, s.acceleration_ned_m_s2, s.yaw_rad)
        sent += 1
        if not entered and sent >= 3:
            link.set_mode(6)
            wait_mode(link, True, "OFFBOARD", 3.0)
            entered = True
        link.pump(period)
        if link.clock() > next_report and lp is not None:
            next_report = link.clock() + 1.0
            say(
                f"t = {t - t0:6.2f} s  path error "
                f"{path_distance((lp.x, lp.y, lp.z), center, args.radius):.3f} m  "
                f"speed {math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2):.2f} m/s"
            )
    link.set_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER)
    return t0, t_end


__all__ = ["add_arguments", "run", "path_distance"]
