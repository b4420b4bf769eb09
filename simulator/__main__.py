"""``sitl-sim`` / ``python -m simulator``: the simulator as a MAVLink 2 process over UDP.

Binds 127.0.0.1:(port + instance), answers whoever writes to it (the autopilot, component 1,
must write first: its HEARTBEAT pins it as the HIL peer; see ``simulator.mavlink.link``), and
runs the lockstep loop (default) or the real-time loop (``--realtime``) of ``simulator.loop``.
SIGINT / SIGTERM: clean exit, code 0.
Bad configuration: a message naming the file and key, exit code 2.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys

EPILOG = """\
examples:
  sitl-sim                                   # landed at the origin, ground on, lockstep, real time
  sitl-sim --scenario paper-2c --speed max   # the paper's mass change, as fast as possible
  sitl-sim --speed max --cpu auto            # fastest lockstep: pinned to the CPU that
                                             #   sitl-autopilot --cpu auto picks for this port
  sitl-sim --realtime -i 1                   # wall-clock stepping on UDP 4561
  sitl-sim --sensors realistic --seed 3      # noisy IMU, compass, baro; GPS 100 ms late (HIL_GPS 10 Hz)
"""


def _speed(text: str) -> float:
    """--speed: a number > 0, or 'max' (0: as fast as possible)."""
    from sitl_common.cli_args import positive_float

    if text.strip().lower() == "max":
        return 0.0
    try:
        return positive_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"speed must be a number > 0 or 'max', got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    from sitl_common.cli_args import add_process_tuning, positive_float
    from sitl_common.geodesy import DEFAULT_HOME

    p = argparse.ArgumentParser(
        prog="sitl-sim",
        description="Quadrotor simulator speaking MAVLink 2 (HIL) over UDP.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--vehicle", metavar="FILE", help="vehicle YAML (default config/vehicles/paper_quad.yaml)")
    p.add_argument(
        "--scenario",
        metavar="NAME|FILE",
        help="scenario name in config/scenarios or a YAML path (default: landed at the origin)",
    )
    p.add_argument("--port", type=int, default=4560, help="UDP base port (default 4560)")
    p.add_argument(
        "-i", "--instance", type=int, default=0, metavar="N", help="instance: binds port + N, system id N + 1"
    )
    p.add_argument("--rate", type=positive_float, default=250.0, help="exchange rate [Hz] (default 250)")
    p.add_argument(
        "--physics-rate",
        type=positive_float,
        default=1000.0,
        help="physics rate [Hz], an integer multiple of --rate (default 1000)",
    )
    p.add_argument(
        "--speed",
        type=_speed,
        default=1.0,
        metavar="X|max",
        help="cap on the real-time factor: 1 = real time (default, as PX4 SITL for a ground "
        "station), 4 = four times faster, max = as fast as the autopilot answers",
    )
    p.add_argument("--realtime", action="store_true", help="no lockstep: step from the wall clock")
    p.add_argument(
        "--home",
        type=float,
        nargs=3,
        default=list(DEFAULT_HOME),
        metavar=("LAT", "LON", "ALT"),
        help="NED origin: latitude, longitude [deg], altitude AMSL [m]",
    )
    p.add_argument(
        "--sensors",
        choices=("ideal", "realistic"),
        default=None,
        help="sensor set (SIM_GYR_* .. SIM_GPS_*, docs/scenarios.md 'Sensors'), over the scenario's "
        "`sensors:` (default: the scenario's, else ideal: the truth, GPS on at 10 Hz)",
    )
    p.add_argument(
        "--imu-noise",
        action="store_true",
        help="the former noise switch: an alias of --sensors realistic",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the sensors' noise and failures, SIM_SENS_SEED (default: the scenario's, else 0)",
    )
    p.add_argument(
        "--truth-rate",
        type=positive_float,
        default=50.0,
        help="rate of truth NAMED_VALUE_FLOAT [Hz of simulated time] (default 50, at most --rate)",
    )
    p.add_argument(
        "--sysid",
        type=int,
        default=None,
        metavar="N",
        help="MAVLink system id 1..255 (default: instance + 1): the autopilot's",
    )
    p.add_argument(
        "--paused",
        action="store_true",
        help="start with simulated time frozen until MAV_CMD_DO_PAUSE_CONTINUE param1=1 (e.g. "
        "--scenario X --paused, then sitl-gcs scenario X --attach flies it from its start)",
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        default=None,
        metavar="S",
        help="exit after S seconds of simulated time (default: run until stopped)",
    )
    p.add_argument(
        "--hil-key",
        metavar="FILE",
        default=None,
        help="the HIL pair's secret (64 hex characters, `sitl-gcs keygen FILE`; the autopilot gets "
        "the same FILE): the autopilot is authenticated, not only pinned by address, and state "
        "changes are taken only through it. Default: $SITL_HIL_KEY, else unauthenticated (warned)",
    )
    add_process_tuning(p, "the UDP port", "sitl-autopilot")
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    port = args.port + args.instance
    if not 0 < port < 65536:
        parser.error(f"port {args.port} + instance {args.instance} = {port} is not a UDP port")
    if args.sysid is None:
        args.sysid = args.instance + 1  # the autopilot's default for the same instance (PX4's)
    if not 1 <= args.sysid <= 255:
        parser.error(f"--sysid {args.sysid}: must be in 1..255")
    lat, lon, alt = args.home
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt)):
        parser.error(f"--home {lat} {lon} {alt}: latitude must be in [-90, 90], longitude in [-180, 180]")
    speed = args.speed
    if args.imu_noise and args.sensors == "ideal":
        parser.error("--imu-noise is --sensors realistic: it contradicts --sensors ideal")

    stopping = {"flag": False, "in_loop": False}

    def on_signal(signum, frame):
        stopping["flag"] = True
        if not stopping["in_loop"]:
            raise SystemExit(0)  # still starting (imports, JIT): leave now

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    try:
        from simulator.scenario import load_scenario
        from simulator.sensors import PRESETS
        from simulator.session import create_session
        from simulator.sim_params import ParamError
        from sitl_common.vehicle_config import DEFAULT_VEHICLE, ConfigError, load_vehicle

        try:
            vehicle = load_vehicle(args.vehicle or DEFAULT_VEHICLE)
            scenario = load_scenario(args.scenario) if args.scenario else None
            preset = "realistic" if args.imu_noise else args.sensors
            sensors = dict(PRESETS[preset]) if preset else {}
            if args.seed is not None:
                sensors["SIM_SENS_SEED"] = args.seed
            session = create_session(
                vehicle,
                scenario,
                rate_hz=args.rate,
                physics_rate_hz=args.physics_rate,
                speed=speed,
                home=(lat, lon, alt),
                sensors=sensors,
            )
        except (ConfigError, ParamError, ValueError) as exc:
            print(f"sitl-sim: error: {exc}", file=sys.stderr)
            return 2

        from simulator.loop import MonotonicClock, run_lockstep, run_realtime
        from simulator.mavlink.link import CLIENT_FRAMES_PER_S, SimLink
        from sitl_common.cli_args import hil_auth_from_args

        pair = hil_auth_from_args(
            "sitl-sim",
            args.hil_key,
            MonotonicClock.unix_us,
            "the autopilot is pinned by address only, anyone on this machine may take its place after 1 s of silence",
        )
        if pair is None:
            return 2
        auth, key_source = pair
        try:
            link = SimLink.bind("127.0.0.1", port, session, system_id=args.sysid, auth=auth)
        except OSError as exc:
            k = args.instance + 1
            busy = f" (another sitl-sim runs there? give this one -i {k}, and its autopilot -i {k})"
            why = f"{exc.strerror}{busy}" if exc.errno == 98 else str(exc)
            print(f"sitl-sim: error: cannot bind UDP 127.0.0.1:{port}: {why}", file=sys.stderr)
            return 2
        session.measure()  # compile / warm the kernels before the first exchange
        session.set_paused(args.paused)
        from sitl_common.process_tuning import gc_after_startup, pin_cpu, set_rt_priority, tighten_timer_slack

        try:
            cpu = pin_cpu(args.cpu, port)
            set_rt_priority(args.rt_priority)
        except (ValueError, OSError) as exc:
            print(f"sitl-sim: error: {exc}", file=sys.stderr)
            link.close()
            return 2
        if args.realtime:
            tighten_timer_slack()
        gc_after_startup()
        truth_every = max(1, int(round(args.rate / args.truth_rate)))
        end_t = math.inf if args.duration is None else session.t_s + args.duration

        def stop() -> bool:
            return stopping["flag"] or session.t_s >= end_t - 1e-12

        mode = "real time" if args.realtime else "lockstep"
        print(
            f"sitl-sim: UDP 127.0.0.1:{port}, system {args.sysid}, vehicle {vehicle.name}, scenario "
            f"{scenario.name if scenario else '(none: landed at origin)'}, {mode}, "
            f"exchange {args.rate:g} Hz, physics {args.physics_rate:g} Hz, "
            f"speed {'max' if speed == 0 else f'{speed:g}'}{', paused' if args.paused else ''}"
            + (f", CPU {cpu}" if cpu is not None else "")
            + (f", SCHED_FIFO {args.rt_priority}" if args.rt_priority is not None else "")
            + ("" if auth is None else f", HIL key {auth.fingerprint} from {key_source}"),
            file=sys.stderr,
            flush=True,
        )
        stopping["in_loop"] = True
        if stopping["flag"]:
            return 0
        run = run_realtime if args.realtime else run_lockstep
        try:
            stats = run(link, session, MonotonicClock(), stop, truth_every=truth_every)
        finally:
            link.close()
        print(
            f"sitl-sim: stopped at t = {session.t_s:.3f} s: {stats.exchanges} exchanges, "
            f"real-time factor {stats.real_time_factor:.2f}, {stats.resends} re-sends, "
            f"{stats.stale} stale replies, {link.stats['dropped']} dropped datagrams/frames, "
            f"{link.stats['strangers']} strangers' frames, {link.stats['shed']} clients' datagrams shed "
            f"(over {CLIENT_FRAMES_PER_S:g} frames/s), {link.stats['lists_refused']} parameter lists refused, "
            f"{link.stats['peer_switches']} HIL peer switches, {link.stats['peer_refused']} peers refused "
            f"(not authenticated), {link.stats['changes_refused']} changes refused (not from the autopilot)",
            file=sys.stderr,
            flush=True,
        )
        return 0
    except (SystemExit, KeyboardInterrupt) as exc:
        code = getattr(exc, "code", 0)
        return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())
