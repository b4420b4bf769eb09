"""``sitl-gcs circle``: fly a horizontal circle x_d(t) = c + r [cos wt, sin wt, 0] in OFFBOARD.

Arms and takes off (NAV_TAKEOFF to ``-center D`` above home) when the vehicle is on the ground,
then either
- ``--upload`` (default): pauses the simulator (when it answers), uploads the whole circle ahead,
  stamped with future ``time_boot_ms`` on the autopilot's clock, with position, velocity and
  acceleration feed-forward and yaw, enters OFFBOARD (DO_SET_MODE, PX4 main mode 6) and lets
  time run; the autopilot holds at the circle's end by itself;
- ``--stream --rate HZ``: streams live setpoints at HZ (wall clock) computed at the autopilot's
  clock, enters OFFBOARD once the stream runs, and asks for Hold at the end.
Progress once per second; at the end the tracking result over the second half: mean distance to
the circle [m] and mean speed [m/s] against r*|w|.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import TextIO

import numpy as np

from gcs_tools.commands._common import (
    EXIT_FAILED,
    EXIT_OK,
    UsageError,
    add_connect,
    finite_float,
    guarded,
    positive_float,
    signing_key_of,
)
from gcs_tools.link import AUTOPILOT, PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER, LinkError, mavlink2, open_autopilot
from gcs_tools.link.tables import Track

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
        help=f"centre NED [m] (default: above the vehicle, D = -{DEFAULT_ALTITUDE_M:g} m when landed)",
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        default=None,
        metavar="S",
        help="flight time on the circle [s of the autopilot's clock] (default: 2 revolutions)",
    )
    p.add_argument("--yaw", type=finite_float, default=0.0, metavar="RAD", help="heading psi_d [rad] (default 0)")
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


def _ensure_airborne(link, altitude_m: float, say, timeout_s: float = 120.0) -> None:
    from gcs_tools.commands._flight import heartbeat_state, wait_mode

    ext = link.get("EXTENDED_SYS_STATE", AUTOPILOT)
    if ext is None:
        try:
            ext = link.wait_for(lambda m: m.get_type() == "EXTENDED_SYS_STATE", 3.0, "EXTENDED_SYS_STATE")
        except LinkError:
            ext = None
    landed = ext is None or ext.landed_state in (
        mavlink2.MAV_LANDED_STATE_ON_GROUND,
        mavlink2.MAV_LANDED_STATE_UNDEFINED,
    )
    armed, mode = heartbeat_state(link)
    if not landed and armed:
        return
    if not armed:
        say("arming")
        link.arm()
    if landed or not armed:
        armed, mode = heartbeat_state(link)
        if mode == "HOLD" and ext is not None and ext.landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR:
            return  # armed in flight: the autopilot holds
        say(f"taking off to {altitude_m:g} m")
        link.takeoff(altitude_m)
        wait_mode(link, True, "TAKEOFF", 3.0)
        wait_mode(link, True, "HOLD", timeout_s)


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from autopilot.laws.trajectory import Trajectory
        from gcs_tools.commands._flight import autopilot_time_s, enter_offboard, upload_trajectory, wait_mode

        def say(text):
            err.write(f"circle: {text}\n")
            err.flush()

        if args.omega == 0:
            raise UsageError("--omega must be non-zero")
        with open_autopilot(args.connect, args.timeout, signing_key_of(args)) as link:
            lp = link.get("LOCAL_POSITION_NED", AUTOPILOT) or link.wait_for(
                lambda m: m.get_type() == "LOCAL_POSITION_NED", 3.0, "LOCAL_POSITION_NED"
            )
            if args.center is not None:
                center = tuple(args.center)
            else:
                ext = link.get("EXTENDED_SYS_STATE", AUTOPILOT)
                in_air = ext is not None and ext.landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR
                center = (lp.x, lp.y, lp.z if in_air else lp.z - DEFAULT_ALTITUDE_M)
            _ensure_airborne(link, max(0.5, lp.z - center[2]), say)
            duration = args.duration or 2 * 2 * math.pi / abs(args.omega)
            traj = Trajectory.circle(
                args.radius,
                args.omega,
                center,
                duration_s=duration,
                sample_dt_s=max(args.sample_dt, 1e-3),
                yaw_rad=args.yaw,
            )
            positions = Track()  # the autopilot's only, and bounded: anyone may send LOCAL_POSITION_NED
            link.handlers.append(
                lambda m: (
                    positions.append((m.time_boot_ms * 1e-3, (m.x, m.y, m.z), (m.vx, m.vy, m.vz)))
                    if m.get_type() == "LOCAL_POSITION_NED" and (m.get_srcSystem(), m.get_srcComponent()) == AUTOPILOT
                    else None
                )
            )
            if args.stream:
                t0, t_end = _stream(link, traj, args, say)
            else:
                paused = True
                try:
                    link.pause_simulator(True, retries=1)
                except LinkError:
                    paused = False  # no simulator answering (or not ours): upload further ahead
                now = autopilot_time_s(link)
                t0 = now + (0.05 if paused else 2.0)
                n, _ = upload_trajectory(
                    link,
                    traj.t_s,
                    traj.position_ned_m,
                    traj.velocity_ned_m_s,
                    traj.acceleration_ned_m_s2,
                    traj.yaw_rad,
                    t0_s=t0,
                    now_s=now,
                )
                say(f"uploaded {n} samples; OFFBOARD from t = {t0:.2f} s")
                enter_offboard(link)
                if paused:
                    link.pause_simulator(False)
                t_end = t0 + duration
                _follow(link, t0, t_end, center, args.radius, say)
                wait_mode(link, True, "HOLD", 10.0)
            fl = [(t, x, v) for t, x, v in positions if t0 + 0.5 * duration <= t <= t_end]
            if not fl:
                say("no telemetry from the second half of the flight")
                return EXIT_FAILED
            err_m = float(np.mean([path_distance(x, center, args.radius) for _, x, _ in fl]))
            speed = float(np.mean([math.sqrt(sum(c * c for c in v)) for _, _, v in fl]))
            out.write(
                f"tracking (second half): path error {err_m:.3f} m, speed {speed:.2f} m/s "
                f"(r*|w| = {args.radius * abs(args.omega):.2f} m/s)\n"
            )
        return EXIT_OK

    return guarded("circle", body, out, err)


def _follow(link, t0, t_end, center, radius, say) -> None:
    next_report = time.monotonic() + 1.0
    while True:
        link.pump(0.05)
        lp = link.get("LOCAL_POSITION_NED", AUTOPILOT)
        t = lp.time_boot_ms * 1e-3 if lp is not None else t0
        if t >= t_end:
            return
        if time.monotonic() > next_report and lp is not None:
            next_report = time.monotonic() + 1.0
            say(
                f"t = {t - t0:6.2f} s  path error {path_distance((lp.x, lp.y, lp.z), center, radius):.3f} m  "
                f"speed {math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2):.2f} m/s"
            )


def _stream(link, traj, args, say):
    from gcs_tools.commands._flight import autopilot_time_s, wait_mode

    period = 1.0 / args.rate
    now = autopilot_time_s(link)
    t0, t_end = now, now + traj.t_end_s
    entered = False
    sent = 0
    next_report = time.monotonic() + 1.0
    center = traj.position_ned_m[0] - args.radius * np.array([1.0, 0.0, 0.0])
    while True:
        lp = link.get("LOCAL_POSITION_NED", AUTOPILOT)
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
        if time.monotonic() > next_report and lp is not None:
            next_report = time.monotonic() + 1.0
            say(
                f"t = {t - t0:6.2f} s  path error "
                f"{path_distance((lp.x, lp.y, lp.z), center, args.radius):.3f} m  "
                f"speed {math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2):.2f} m/s"
            )
    link.set_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER)
    return t0, t_end


__all__ = ["add_arguments", "run", "path_distance"]
