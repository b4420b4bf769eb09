"""What every MAVLink command shares: the ``--connect`` option, error reporting, signals.

A command module exposes ``add_arguments(parser)`` and ``run(args, out=None, err=None) -> int``
(``gcs_tools.cli`` hooks them in). ``run`` never lets a traceback out: operator errors
(unreachable autopilot, rejected command, bad file) print one line ``sitl-gcs <cmd>: error: ...``
and return a non-zero status (2 bad input, 1 the operation failed, 130 interrupted).
"""
from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
from typing import Callable, TextIO

from gcs_tools.link import DEFAULT_URL

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(ValueError):
    """Bad arguments detected after parsing (exit 2)."""


def add_connect(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", default=DEFAULT_URL, metavar="URL",
                   help=f"pymavlink URL of the autopilot's GCS link (default {DEFAULT_URL})")
    p.add_argument("--timeout", type=positive_float, default=10.0, metavar="S",
                   help="how long to wait for the autopilot's heartbeat [s] (default 10)")


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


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


def guarded(name: str, body: Callable[[TextIO, TextIO], int], out: TextIO | None, err: TextIO | None) -> int:
    """Run ``body(out, err)``; map every expected failure to one line and an exit status."""
    from autopilot.params import ParamError
    from gcs_tools.link import LinkError
    from gcs_tools.processes import ProcessError
    from gcs_tools.run_log import RunLogError
    from simulator.vehicle_config import ConfigError

    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    try:
        with sigterm_as_interrupt():
            return int(body(out, err))
    except KeyboardInterrupt:
        err.write(f"\nsitl-gcs {name}: interrupted\n")
        return EXIT_INTERRUPTED
    except (UsageError, ConfigError, ParamError, RunLogError) as exc:
        err.write(f"sitl-gcs {name}: error: {exc}\n")
        return EXIT_USAGE
    except (LinkError, ProcessError) as exc:
        err.write(f"sitl-gcs {name}: error: {exc}\n")
        return EXIT_FAILED
    except OSError as exc:
        err.write(f"sitl-gcs {name}: error: {exc}\n")
        return EXIT_FAILED
    except Exception as exc:  # a bug: still one line, with the type, never a traceback
        err.write(f"sitl-gcs {name}: error: {type(exc).__name__}: {exc}\n")
        return EXIT_FAILED
