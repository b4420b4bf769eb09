"""``sitl-gcs view [-i N | --fleet N | --connect URL ...] [--port P]``: a live web page of the
vehicle(s), served on 127.0.0.1 (no CDN: every script is served by this tool).

Each vehicle is joined as a peer of its GCS link (``udpout:`` to 18570 + instance, like every
``sitl-gcs`` tool, beside QGroundControl and the others); ``--fleet N`` joins instances 0..N-1
(``sitl-gcs fleet N``), ``--connect URL`` (repeatable) any links. The page shows the vehicles in
top and side views with their tracks and the asked x_d, attitude, errors and rotor speeds
against the vehicle's time with events marked, mode, armed state, battery, link, PAUSED and the
vehicle's texts. Its buttons (arm, take-off, land, RTL, pause, resume) send the commands of
``sitl-gcs arm`` / ``takeoff`` / ``land`` / ``rtl`` / ``resume`` and only with the token in the
URL printed at start (``--read-only``: no buttons). Through SSH: ``ssh -L P:127.0.0.1:P host``,
then open the printed URL on your machine (docs/view.md). See :mod:`gcs_tools.view`.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import secrets
import threading
import time
from typing import TextIO

from gcs_tools.commands._common import (
    EXIT_OK,
    UsageError,
    add_signing_key,
    guarded,
    int_in,
    positive_float,
    signing_key_of,
    sysid_arg,
)

DEFAULT_PORT = 8765
_port = int_in(0, 65535, "a TCP port (0: any free one)")
_instance = int_in(0, 1000, "an instance")
_fleet = int_in(1, 64, "the fleet size")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    which = p.add_mutually_exclusive_group()
    which.add_argument("-i", "--instance", type=_instance, default=None, metavar="N",
                       help="the autopilot started with -i N (default 0): its GCS link 18570 + N")  # fmt: skip
    which.add_argument("--fleet", type=_fleet, default=None, metavar="N",
                       help="instances 0..N-1 (sitl-gcs fleet N): one view of all of them")  # fmt: skip
    which.add_argument("--connect", action="append", default=None, metavar="URL",
                       help="a pymavlink URL of a vehicle's link (repeatable: one vehicle each)")  # fmt: skip
    p.add_argument("--sysid", type=sysid_arg, default=None, metavar="N",
                   help="with one --connect or -i: the vehicle's system id (default: the one heard)")  # fmt: skip
    p.add_argument("--port", type=_port, default=DEFAULT_PORT, metavar="P",
                   help=f"the page's TCP port (default {DEFAULT_PORT}; 0: any free one)")  # fmt: skip
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                   help="address to serve on (default 127.0.0.1: this machine only; use an SSH tunnel)")  # fmt: skip
    p.add_argument("--read-only", action="store_true", help="no command buttons (every command refused)")
    p.add_argument("--timeout", type=positive_float, default=10.0, metavar="S",
                   help="how long to wait for each vehicle's heartbeat [s] (default 10)")  # fmt: skip
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="stop after S wall seconds (default: until Ctrl-C)")  # fmt: skip
    add_signing_key(p, argparse.SUPPRESS)


def link_urls(args) -> list[str]:
    """The links to open: ``--connect`` URLs, the fleet's instances, or ``-i N``'s (default 0)."""
    from gcs_tools.link import autopilot_url

    if args.connect:
        return list(args.connect)
    if args.fleet:
        return [autopilot_url(i) for i in range(args.fleet)]
    return [autopilot_url(args.instance or 0)]


def open_links(args, err: TextIO) -> list:
    """One link per URL (each waits for its vehicle's heartbeat); a vehicle heard twice is an error."""
    from gcs_tools.link import PAUSER_COMPONENT, open_autopilot

    urls = link_urls(args)
    if args.sysid is not None and len(urls) > 1:
        raise UsageError("--sysid picks the vehicle of one link; with several, each link's own vehicle is shown")
    key = signing_key_of(args)
    links = []

    def waiting(text: str) -> None:
        err.write(f"sitl-gcs view: {text}\n")
        err.flush()

    try:
        for url in urls:
            # the pause button's owner: the simulator keeps our pause while this component heartbeats
            link = open_autopilot(url, args.timeout, key, waiting=waiting, component=PAUSER_COMPONENT, sysid=args.sysid)
            links.append(link)
            if [x.system_id for x in links].count(link.system_id) > 1:
                raise UsageError(f"system {link.system_id} is heard on two links ({url}): give each vehicle once")
    except BaseException:
        for link in links:
            link.close()
        raise
    return links


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from gcs_tools.view.links import LinkWorker
        from gcs_tools.view.server import ViewServer
        from gcs_tools.view.state import ViewState

        if args.bind in ("", "0.0.0.0", "::"):
            raise UsageError(f"--bind {args.bind!r}: give the one address to serve on (requests must name it as Host)")
        links = open_links(args, err)
        state = ViewState()
        workers = {link.system_id: LinkWorker(link, state) for link in links}
        token = None if args.read_only else secrets.token_urlsafe(24)
        try:
            server = ViewServer((args.bind, args.port), state, workers, token)
        except OSError as exc:
            for w in workers.values():
                w.stop()
            raise UsageError(f"cannot serve on {args.bind}:{args.port}: {exc}") from None
        host = "127.0.0.1" if args.bind in ("127.0.0.1", "localhost") else args.bind
        url = f"http://{host}:{server.port}/" + (f"?token={token}" if token else "")
        for link in links:
            err.write(f"sitl-gcs view: system {link.system_id} on {link.url}\n")
        if args.bind not in ("127.0.0.1", "localhost"):
            err.write(f"sitl-gcs view: serving on {args.bind}, not only this machine: anyone with the token commands\n")
        out.write(f"sitl-gcs view: open {url}\n")
        out.write(
            f"sitl-gcs view: from another machine: ssh -L {server.port}:127.0.0.1:{server.port} HOST, "
            "then the same URL\n"
        )
        out.flush()
        thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True)
        for w in workers.values():
            w.start()
        thread.start()
        end = math.inf if args.duration is None else time.monotonic() + args.duration
        try:
            while time.monotonic() < end:
                time.sleep(min(0.2, max(0.0, end - time.monotonic())))
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the way to stop a view
            pass
        finally:
            with contextlib.suppress(Exception):
                server.close()
            for w in workers.values():
                w.stop()
        return EXIT_OK

    return guarded("view", body, out, err)


__all__ = ["add_arguments", "run", "link_urls", "DEFAULT_PORT"]
