"""``sitl-autopilot`` / ``python -m autopilot``: the autopilot process (MAVLink 2 over UDP).

Ports (each plus ``-i N``, like PX4 instances, except the ground station's 14550, which every
instance shares): simulator 127.0.0.1:4560 (we send, it answers), GCS link local 18570 -> 14550,
API link local 14580 -> 14540. System id N + 1 unless ``--sysid``. See :mod:`autopilot.mavlink.node`
for routing and telemetry, :mod:`autopilot.vehicle.commander` for modes and failsafes.
"""

from __future__ import annotations

import argparse
import faulthandler
import signal
import socket
import sys
import time

from autopilot.laws.controllers.registry import CTRL_TYPE_NAMES, ctrl_type_of
from autopilot.laws.types import OutputKind
from sitl_common.cli_args import add_process_tuning
from sitl_common.geodesy import DEFAULT_HOME

MIN_LOG_MB = 0.01  # 10 kB: far above one record (<= 288 bytes)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sitl-autopilot",
        description="Quadrotor autopilot (the paper's controller and its baselines) speaking MAVLink 2 over UDP.",
    )
    p.add_argument("--rate", type=float, default=250.0, help="control rate [Hz] (default 250, PX4's lockstep rate)")
    p.add_argument(
        "-i",
        "--instance",
        type=int,
        default=0,
        help="instance N: adds N to every port but the ground station's (14550, shared, as PX4 instances do) "
        "and makes the system id N + 1",
    )
    p.add_argument(
        "--sysid",
        type=int,
        default=None,
        metavar="N",
        help="MAVLink system id 1..255 (default: instance + 1); the simulator must use the same one",
    )
    p.add_argument("--sim-port", type=int, default=4560, help="simulator UDP port on 127.0.0.1 (default 4560)")
    p.add_argument("--gcs-port", type=int, default=14550, help="GCS UDP port to send to (default 14550)")
    p.add_argument("--gcs-local-port", type=int, default=18570, help="local GCS link port (default 18570)")
    p.add_argument("--api-port", type=int, default=14540, help="API (MAVSDK) UDP port to send to (default 14540)")
    p.add_argument("--api-local-port", type=int, default=14580, help="local API link port (default 14580)")
    p.add_argument(
        "--gcs-host",
        default="127.0.0.1",
        metavar="IPV4",
        help="default destination of the GCS link (default 127.0.0.1); another address makes "
        "the GCS link listen on all interfaces, for a ground station on another machine, VM or "
        "container host (give --signing-key too: without it anyone who reaches the port commands the vehicle)",
    )
    p.add_argument(
        "--signing-key",
        metavar="FILE",
        help="MAVLink 2 signing on the GCS and API links with the key in FILE (64 hex characters, "
        "`sitl-gcs keygen FILE`); a missing or empty FILE takes the first SETUP_SIGNING (trust on first use)",
    )
    p.add_argument(
        "--signing-tofu",
        type=float,
        default=60.0,
        metavar="S",
        help="with an empty --signing-key FILE: accept the first SETUP_SIGNING (trust on first use) only "
        "within S wall seconds of the start, only while disarmed and only from a heartbeating peer "
        "(default 60; 0 = never; inf = any time)",
    )
    p.add_argument(
        "--hil-key",
        metavar="FILE",
        default=None,
        help="the HIL pair's secret (64 hex characters; the simulator gets the same FILE): only the "
        "simulator holding it is listened to. Default: $SITL_HIL_KEY, else unauthenticated (warned)",
    )
    p.add_argument("--params", metavar="FILE", help="YAML of NAME: value to load at start")
    p.add_argument(
        "--save-params",
        metavar="FILE",
        help="write the parameters here at exit and on MAV_CMD_PREFLIGHT_STORAGE param1=1",
    )
    p.add_argument(
        "--controller",
        metavar="NAME|MODULE:CLASS",
        help=f"controller (sets CTRL_TYPE; default: CTRL_TYPE): one of {', '.join(sorted(CTRL_TYPE_NAMES.values()))}, "
        "an installed plugin's name (entry points of difftraj_sitl.controllers) or package.module:Class "
        "(docs/plugins.md)",
    )
    p.add_argument(
        "--output",
        choices=[k.value for k in OutputKind],
        default=OutputKind.MOTORS.value,
        help="actuator layout sent to the simulator (default motors)",
    )
    p.add_argument(
        "--vehicle",
        metavar="YAML",
        help="vehicle file for the controller's geometry (default config/vehicles/paper_quad.yaml)",
    )
    p.add_argument(
        "--home",
        nargs=3,
        type=float,
        metavar=("LAT", "LON", "ALT"),
        default=DEFAULT_HOME,
        help="geodetic origin of local NED [deg, deg, m AMSL] (default %(default)s)",
    )
    p.add_argument("--log-dir", default="logs", help="directory of the .tlog (default ./logs)")
    p.add_argument("--no-log", action="store_true", help="write no .tlog")
    p.add_argument(
        "--log-max-mb",
        type=float,
        default=None,
        metavar="N",
        help="start a new .tlog (same naming scheme) before one would exceed N MB (10^6 bytes; "
        f"fractions allowed, at least {MIN_LOG_MB:g}); default: one file",
    )
    p.add_argument(
        "--log-max-total-mb",
        type=float,
        default=None,
        metavar="N",
        help="with --log-max-mb: at each new .tlog delete this run's oldest ones so that its files "
        "total at most N MB (at least twice --log-max-mb); default: keep every file",
    )
    p.add_argument("--no-lockstep", action="store_true", help="run on the wall clock, not simulated time")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="exit after S wall-clock seconds (sitl-sim --duration counts simulated seconds)",
    )
    add_process_tuning(p, "the simulator port", "sitl-sim")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    # imports here so that --help stays fast
    from autopilot.core import Autopilot
    from autopilot.laws.controllers import plugins
    from autopilot.laws.model import load_model
    from autopilot.loop import Runner, SystemClock
    from autopilot.mavlink.node import AutopilotNode
    from autopilot.mavlink.signing import GroundSigning
    from autopilot.mavlink.tlog import TlogWriter, tlog_path
    from autopilot.mavlink.transport import Link
    from autopilot.param_table import make_param_store
    from sitl_common.cli_args import hil_auth_from_args
    from sitl_common.params import ParamError
    from sitl_common.signing import KeyFileError, fingerprint, loose_permissions
    from sitl_common.vehicle_config import DEFAULT_VEHICLE, ConfigError

    n = args.instance
    if n < 0 or n > 1000:
        print(f"sitl-autopilot: -i {n}: instance must be in 0..1000", file=sys.stderr)
        return 2
    if args.sysid is None:
        args.sysid = n + 1  # PX4: MAV_SYS_ID = instance + 1
    if not 1 <= args.sysid <= 255:
        print(f"sitl-autopilot: --sysid {args.sysid}: must be in 1..255", file=sys.stderr)
        return 2
    if args.log_max_mb is not None and not (MIN_LOG_MB <= args.log_max_mb < 1e9):
        print(f"sitl-autopilot: --log-max-mb {args.log_max_mb:g}: must be at least {MIN_LOG_MB:g}", file=sys.stderr)
        return 2
    if args.log_max_total_mb is not None and (
        args.log_max_mb is None or not (2 * args.log_max_mb <= args.log_max_total_mb < 1e9)
    ):
        print(
            f"sitl-autopilot: --log-max-total-mb {args.log_max_total_mb:g}: needs --log-max-mb and at least twice it",
            file=sys.stderr,
        )
        return 2
    try:
        plugins.load_entry_points()  # before the parameter table: plugins' PARAMS and codes are in it
        controller = plugins.resolve(args.controller) if args.controller else None
        vehicle = load_model(args.vehicle or DEFAULT_VEHICLE)
        params = make_param_store()
        if args.params:
            params.load_yaml(args.params)
        if controller:
            params.set("CTRL_TYPE", ctrl_type_of(controller))
        autopilot = Autopilot(
            vehicle,
            params,
            rate_hz=args.rate,
            output_kind=args.output,
            lockstep=not args.no_lockstep,
            home_alt_amsl_m=args.home[2],
            params_file=args.params,
            save_file=args.save_params,
            clock=time.perf_counter,
        )
    except (ConfigError, ParamError, ValueError, OSError) as exc:
        print(f"sitl-autopilot: {exc}", file=sys.stderr)
        return 2

    host = "127.0.0.1"
    try:
        gcs_host = socket.inet_ntoa(socket.inet_aton(args.gcs_host))
    except OSError:
        print(f"sitl-autopilot: --gcs-host {args.gcs_host!r} is not an IPv4 address", file=sys.stderr)
        return 2
    gcs_bind = host if gcs_host.startswith("127.") else "0.0.0.0"  # noqa: S104 (asked for a remote GCS)
    if not args.signing_tofu >= 0.0:
        print(f"sitl-autopilot: --signing-tofu {args.signing_tofu:g}: must be >= 0 (seconds)", file=sys.stderr)
        return 2
    pair = hil_auth_from_args(
        "sitl-autopilot", args.hil_key, SystemClock.unix_us, "whatever answers from the simulator's port is believed"
    )
    if pair is None:
        return 2
    hil_auth, hil_key_source = pair
    signing = None
    if args.signing_key:
        try:
            signing = GroundSigning.from_file(
                args.signing_key, SystemClock.unix_us, SystemClock.monotonic() + args.signing_tofu
            )
        except (KeyFileError, OSError) as exc:
            print(f"sitl-autopilot: --signing-key: {exc}", file=sys.stderr)
            return 2
        if signing.active and loose_permissions(args.signing_key):
            print(f"sitl-autopilot: warning: {args.signing_key} is readable by others (chmod 600 it)", file=sys.stderr)
    elif gcs_bind != host:
        print(
            f"sitl-autopilot: warning: --gcs-host {gcs_host} without --signing-key: anyone who can send a UDP "
            f"datagram to port {args.gcs_local_port + n} of this machine can command the vehicle (README, Security)",
            file=sys.stderr,
        )
    links = []
    for name, bind, peer in (
        ("sim", (host, 0), (host, args.sim_port + n)),
        # every instance sends to the same ground-station port: that is how one QGroundControl sees a fleet
        ("gcs", (gcs_bind, args.gcs_local_port + n), (gcs_host, args.gcs_port)),
        ("api", (host, args.api_local_port + n), (host, args.api_port + n)),
    ):
        try:
            links.append(Link(name, bind, peer, gcs_side=name != "sim", system_id=args.sysid, connect=name == "sim"))
        except OSError as exc:
            for lk in links:
                lk.close()
            print(
                f"sitl-autopilot: cannot open the {name} link's UDP port {bind[0]}:{bind[1]}: {exc.strerror}"
                + (f" (another autopilot runs there? give this one -i {n + 1})" if exc.errno == 98 else ""),
                file=sys.stderr,
            )
            return 2
    sim, gcs, api = links
    tlog = None
    if not args.no_log:
        max_bytes = None if args.log_max_mb is None else int(args.log_max_mb * 1e6)
        max_total = None if args.log_max_total_mb is None else int(args.log_max_total_mb * 1e6)
        try:
            tlog = TlogWriter(
                tlog_path(args.log_dir, n, SystemClock.local_time()),
                max_bytes=max_bytes,
                next_path=lambda: tlog_path(args.log_dir, n, SystemClock.local_time()),
                max_total_bytes=max_total,
            )
        except OSError as exc:
            print(f"sitl-autopilot: cannot write a log in {args.log_dir}: {exc}", file=sys.stderr)
            return 2
    clock = SystemClock
    node = AutopilotNode(
        autopilot,
        sim,
        [gcs, api],
        clock.unix_us,
        clock.monotonic,
        home=args.home,
        tlog=tlog,
        instance=n,
        system_id=args.sysid,
        signing=signing,
        hil_auth=hil_auth,
    )
    from sitl_common.process_tuning import gc_after_startup, pin_cpu, set_rt_priority, tighten_timer_slack

    try:
        cpu = pin_cpu(args.cpu, args.sim_port + n)
        set_rt_priority(args.rt_priority)
    except (ValueError, OSError) as exc:
        print(f"sitl-autopilot: {exc}", file=sys.stderr)
        if tlog is not None:
            tlog.close()
        node.close()
        return 2
    if not autopilot.lockstep:
        tighten_timer_slack()
    runner = Runner(autopilot, node, clock)
    faulthandler.register(signal.SIGUSR1)  # `kill -USR1 <pid>` prints every thread's stack
    # SIGTERM, SIGINT and SIGHUP (a closed terminal; unless started under nohup) end the loop:
    # the tlog is flushed and closed, the parameters saved. A file over RLIMIT_FSIZE must fail the
    # write (EFBIG: logging stops, the vehicle flies on), not kill the process (SIGXFSZ's default).
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        if not (sig == signal.SIGHUP and signal.getsignal(sig) == signal.SIG_IGN):
            signal.signal(sig, runner.request_stop)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    print(
        f"sitl-autopilot: system {args.sysid}, sim 127.0.0.1:{args.sim_port + n} from {sim.address[1]}, "
        f"gcs {gcs.address[1]}->{gcs_host}:{args.gcs_port}, api {api.address[1]}->{args.api_port + n}, "
        f"{args.rate:g} Hz "
        f"{'lockstep' if autopilot.lockstep else 'wall clock'}, log {tlog.path if tlog else 'off'}"
        + (f", CPU {cpu}" if cpu is not None else "")
        + (
            ""
            if signing is None
            else f", signing key {fingerprint(signing.key)}"
            if signing.key is not None
            else f", signing: no key in {args.signing_key} yet (the first SETUP_SIGNING sets it)"
        )
        + (f", SCHED_FIFO {args.rt_priority}" if args.rt_priority is not None else "")
        + ("" if hil_auth is None else f", HIL key {hil_auth.fingerprint} from {hil_key_source}"),
        file=sys.stderr,
        flush=True,
    )
    gc_after_startup()  # after the warm-up and the sockets: the loop collects by itself from here
    try:
        stats = runner.run(args.duration)
    finally:
        if tlog is not None:
            problem = tlog.close()
            if problem:
                print(f"sitl-autopilot: {problem} ({tlog.path})", file=sys.stderr)
            print(
                f"sitl-autopilot: tlog {tlog.messages} records in {len(tlog.paths)} file(s), {tlog.lost} lost"
                + (f", {tlog.deleted} oldest file(s) deleted (--log-max-total-mb)" if tlog.deleted else "")
                + (f" ({tlog.error})" if tlog.error else ""),
                file=sys.stderr,
            )
        node.close()
        if args.save_params:
            try:
                params.save_yaml(args.save_params)
            except OSError as exc:
                print(f"sitl-autopilot: cannot save parameters: {exc}", file=sys.stderr)
    drops = node.dropped
    t = runner.timing.summary()
    print(
        f"sitl-autopilot: {stats['steps']} control steps, {stats['overruns']} overruns, "
        f"{stats['control_errors']} control errors, {drops} malformed datagrams dropped, "
        f"step period p50 {t['p50_us']:.0f} us p99 {t['p99_us']:.0f} us max {t['max_us']:.0f} us "
        f"({t['missed']} missed deadlines), "
        f"{node.stats['handler_errors']} handler errors, "
        f"{node.stats['sim_strangers']} strangers' datagrams/frames on the sim link, "
        f"{stats['time_past'] + stats['time_future']} HIL times out of range; "
        + ", ".join(f"{k} {v}" for k, v in node.security_stats().items())
        + "; links "
        + ", ".join(
            f"{lk.name} rx {lk.stats['rx']} tx {lk.stats['tx']} send errors {lk.stats['send_errors']}"
            for lk in node.links
        ),
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
