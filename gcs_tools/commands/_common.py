"""What every MAVLink command shares: the ``--connect``, ``-i``, ``--sysid`` and ``--signing-key``
options, error reporting, signals.

A command module exposes ``add_arguments(parser)`` and ``run(args, out=None, err=None) -> int``
(``gcs_tools.cli`` hooks them in). ``run`` never lets a traceback out: operator errors
(unreachable autopilot, rejected command, bad file) print one line ``sitl-gcs <cmd>: error: ...``
and return a non-zero status (2 bad input, 1 the operation failed, 130 interrupted).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
from collections.abc import Callable
from typing import TextIO

from gcs_tools.link import DEFAULT_URL, autopilot_url
from gcs_tools.usage import UsageError, load_signing_key
from sitl_common.cli_args import positive_float

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def add_connect(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--connect",
        default=None,
        metavar="URL",
        help=f"pymavlink URL of the autopilot (default {DEFAULT_URL}, its GCS link's own port: this tool "
        "joins it as a peer, beside QGroundControl, MAVProxy and other sitl-gcs tools; udpin:127.0.0.1:14550 "
        "listens where the autopilot sends by default, as QGroundControl does, and excludes them)",
    )
    p.add_argument(
        "-i",
        "--instance",
        type=int,
        default=0,
        metavar="N",
        help="the autopilot started with -i N (default 0): its GCS link's port 18570 + N",
    )
    p.add_argument(
        "--sysid",
        type=sysid_arg,
        default=None,
        metavar="N",
        help="the vehicle's MAVLink system id (default: the only vehicle heard; -i N starts system N + 1)",
    )
    p.add_argument(
        "--timeout",
        type=positive_float,
        default=10.0,
        metavar="S",
        help="how long to wait for the autopilot's heartbeat [s] (default 10)",
    )
    add_signing_key(p, argparse.SUPPRESS)


def add_signing_key(p: argparse.ArgumentParser, default=None) -> None:
    """``--signing-key FILE``: MAVLink 2 signing with the key in FILE (``sitl-gcs keygen``).
    ``sitl-gcs`` takes it before the command too; the command's own (default SUPPRESS) wins."""
    p.add_argument(
        "--signing-key",
        default=default,
        metavar="FILE",
        help="sign everything sent and accept only frames signed with the key in FILE (64 hex "
        "characters, `sitl-gcs keygen FILE`); the autopilot needs --signing-key with the same key",
    )


def connect_url(args) -> str:
    """``--connect``, else the GCS link of the autopilot instance ``-i N``."""
    url = getattr(args, "connect", None)
    if url:
        return url
    instance = int(getattr(args, "instance", 0) or 0)
    if not 0 <= instance <= 1000:
        raise UsageError(f"-i {instance}: instance must be in 0..1000")
    return autopilot_url(instance)


def open_link(args, name: str, err: TextIO, component: int | None = None):
    """The link of a command to the autopilot (``--connect`` / ``-i``, ``--timeout``,
    ``--signing-key``); after a second without it, one line says what it waits for.
    ``component``: our component id (default 190, a GCS)."""
    from gcs_tools.link import GCS_COMPONENT, open_autopilot

    def waiting(text: str) -> None:
        err.write(f"sitl-gcs {name}: {text}\n")
        err.flush()

    return open_autopilot(
        connect_url(args),
        args.timeout,
        signing_key_of(args),
        waiting=waiting,
        component=component or GCS_COMPONENT,
        sysid=getattr(args, "sysid", None),
    )


def signing_key_of(args) -> bytes | None:
    """The key of ``--signing-key`` (None without it); UsageError for a missing, empty or
    malformed file."""
    return load_signing_key(getattr(args, "signing_key", None))


def int_in(lo: int, hi: int, what: str) -> Callable[[str], int]:
    """An argparse type: an integer in ``lo..hi``, else an error naming ``what``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r}: {what} must be in {lo}..{hi}")
        return v

    return parse


sysid_arg = int_in(1, 255, "a system id")


def parse_params(items) -> dict[str, float]:
    """``--param NAME=VALUE`` items -> {NAME (upper case): float VALUE}; UsageError naming the item."""
    params = {}
    for text in items:
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"--param {text!r}: expected NAME=VALUE")
        try:
            v = float(value)
        except ValueError:
            raise UsageError(f"--param {text!r}: {value!r} is not a number") from None
        if not math.isfinite(v):
            raise UsageError(f"--param {text!r}: value must be finite")
        params[name.upper()] = v
    return params


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} must be finite")
    return v


def nonneg_float(text: str) -> float:
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_as_interrupt():
    """SIGTERM behaves like Ctrl-C inside the block (so ``finally`` clean-up runs)."""
    try:
        old = signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def failure(exc: Exception) -> tuple[str, int]:
    """The one-line message and exit status for an exception a command lets out: bad input
    (arguments, configuration, parameters, logs) is 2, a failed operation 1; an unexpected
    exception (a bug) keeps its type name in the message."""
    from gcs_tools.link import LinkError
    from gcs_tools.processes import ProcessError
    from gcs_tools.run_log import RunLogError
    from gcs_tools.runners.inprocess import RunError
    from sitl_common.params import ParamError
    from sitl_common.vehicle_config import ConfigError

    if isinstance(exc, (UsageError, ConfigError, ParamError, RunError, RunLogError)):
        return str(exc), EXIT_USAGE
    if isinstance(exc, (LinkError, ProcessError, OSError)):
        return str(exc), EXIT_FAILED
    return f"{type(exc).__name__}: {exc}", EXIT_FAILED


def guarded(name: str, body: Callable[[TextIO, TextIO], int], out: TextIO | None, err: TextIO | None) -> int:
    """Run ``body(out, err)``; map every expected failure to one line and an exit status."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    try:
        with sigterm_as_interrupt():
            return int(body(out, err))
    except KeyboardInterrupt:
        err.write(f"\nsitl-gcs {name}: interrupted\n")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (`sitl-gcs param list | head`): not an error
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), out.fileno())  # so the exit's flush is quiet
        return EXIT_OK
    except Exception as exc:  # never a traceback
        text, code = failure(exc)
        err.write(f"sitl-gcs {name}: error: {text}\n")
        return code
