"""Command-line pieces both processes (and ``sitl-gcs``) share: argument types, the process
tuning options (``--cpu``, ``--rt-priority``) and the HIL pair key (``--hil-key``) with its
warning. No sockets; the clock of the key's signing state is the caller's."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from sitl_common.hil_auth import HilAuth


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


def add_process_tuning(p: argparse.ArgumentParser, auto_from: str, paired_with: str) -> None:
    """``--cpu N|auto`` and ``--rt-priority N`` (:mod:`sitl_common.process_tuning`). ``auto_from``:
    what 'auto' picks the CPU from ("the UDP port"); ``paired_with``: the other process's name."""
    p.add_argument(
        "--cpu",
        default=None,
        metavar="N|auto",
        help=f"pin the process to CPU N; 'auto' picks the CPU from {auto_from}, as "
        f"{paired_with} --cpu auto does, so that a lockstep pair shares one CPU "
        "(fastest on virtual machines; default: no pinning)",
    )
    p.add_argument(
        "--rt-priority",
        type=int,
        default=None,
        metavar="N",
        help="run under SCHED_FIFO priority N (needs the permission; default: normal scheduling)",
    )


def hil_auth_from_args(
    prog: str, path: str | None, unix_us: Callable[[], int], unauthenticated: str, err: TextIO | None = None
) -> tuple[HilAuth | None, str] | None:
    """The HIL pair's signing state from ``--hil-key FILE`` / ``$SITL_HIL_KEY``
    (:func:`sitl_common.hil_auth.load_pair_key`) and where the key came from. Without a key a
    warning on ``err`` says what that means (``unauthenticated``). None (the error said on
    ``err``) when the key cannot be read: the process exits 2."""
    from sitl_common.hil_auth import HilAuth, load_pair_key  # here: --help stays fast
    from sitl_common.signing import KeyFileError

    err = sys.stderr if err is None else err
    try:
        key, source = load_pair_key(path)
    except (KeyFileError, OSError) as exc:
        print(f"{prog}: error: --hil-key: {exc}", file=err)
        return None
    if key is None:
        print(
            f"{prog}: warning: no HIL key (--hil-key FILE or $SITL_HIL_KEY): {unauthenticated} (README, Security)",
            file=err,
        )
        return None, source
    return HilAuth(key, unix_us), source
