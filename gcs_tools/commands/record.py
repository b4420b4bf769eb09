"""``sitl-gcs record FILE``: record the autopilot's link to ``FILE`` (.tlog) and a CSV beside it.

Every message received (and every one this tool sends) goes to the .tlog, the format mavlogdump
and ``sitl-gcs plot`` read. ``--rate HZ`` asks for the run-log telemetry at that rate first
(SET_MESSAGE_INTERVAL). At the end (``--duration`` or Ctrl-C) the .tlog becomes a run log and
``FILE`` with suffix ``.csv`` is written (one row per control step; none when nothing flew).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TextIO

from gcs_tools.commands._common import EXIT_OK, add_connect, guarded, open_link, positive_float
from gcs_tools.link import LinkError, TlogSink


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    p.add_argument(
        "file",
        type=Path,
        metavar="FILE",
        help="the .tlog to write (the CSV beside it, suffix .csv, needs control steps in flight)",
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        default=None,
        metavar="S",
        help="stop after S wall seconds (default: until Ctrl-C)",
    )
    p.add_argument(
        "--rate",
        type=positive_float,
        default=None,
        metavar="HZ",
        help="request the run-log telemetry at this rate first (e.g. the control rate)",
    )
    add_connect(p)


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from gcs_tools.link.flight import request_high_rate
        from gcs_tools.log_to_runlog import tlog_to_runlog
        from gcs_tools.run_log import RunLogError

        path: Path = args.file
        if path.suffix != ".tlog":
            path = path.with_suffix(path.suffix + ".tlog") if path.suffix else path.with_suffix(".tlog")
        with open_link(args, "record", err) as link:
            link.tlog = TlogSink(path)
            try:  # its PARAM_VALUE in the log names the controller in the figures' titles
                link.param_get("CTRL_TYPE", retries=0)
            except LinkError:
                pass
            if args.rate:
                request_high_rate(link, args.rate)
            end = math.inf if args.duration is None else link.clock() + args.duration
            err.write(f"recording to {path} ({'Ctrl-C' if args.duration is None else f'{args.duration:g} s'})\n")
            try:
                while link.clock() < end:
                    link.pump(min(0.2, max(0.0, end - link.clock())))
            except KeyboardInterrupt:
                pass
            n = link.tlog.messages
        out.write(f"{path}: {n} messages\n")
        try:
            log = tlog_to_runlog(path)
        except RunLogError as exc:
            err.write(f"no CSV (it has a row per control step flown; the .tlog is complete): {exc}\n")
            return EXIT_OK
        csv = log.save_csv(path.with_suffix(".csv"))
        out.write(f"{csv}: {len(log)} rows\n")
        return EXIT_OK

    return guarded("record", body, out, err)


__all__ = ["add_arguments", "run"]
