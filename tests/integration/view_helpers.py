"""Starting ``sitl-gcs view`` as a real process for the view tests: its own TCP port (0: the
kernel's pick), the URL and token it prints, and small HTTP helpers (stdlib only, 127.0.0.1)."""

from __future__ import annotations

import json
import re
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

from .harness import Proc

START_S = 60.0  # the view's start (imports, the vehicles' heartbeats) on a loaded machine
_URL = re.compile(r"open (http://127\.0\.0\.1:(\d+)/)(?:\?token=([\w-]+))?")


class View:
    """A running ``sitl-gcs view`` (``base`` its URL, ``token`` or None)."""

    def __init__(self, proc: Proc, base: str, token: str | None):
        self.proc, self.base, self.token = proc, base, token

    @property
    def page_url(self) -> str:
        return self.base + (f"?token={self.token}" if self.token else "")

    def get(self, path: str, host: str | None = None) -> tuple[int, bytes, str]:
        req = urllib.request.Request(self.base + path.lstrip("/"))
        if host is not None:
            req.add_header("Host", host)
        return _open(req)

    def post(self, body: bytes, token: str | None = None, content_type: str = "application/json", timeout=30.0):
        req = urllib.request.Request(self.base + "api/command", data=body, method="POST")
        req.add_header("Content-Type", content_type)
        if token is not None:
            req.add_header("X-View-Token", token)
        status, data, _ = _open(req, timeout)
        return status, json.loads(data)

    def stop(self) -> int | None:
        return self.proc.stop()


def _open(req, timeout: float = 30.0) -> tuple[int, bytes, str]:
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, r.read(), r.headers.get("Content-Type", "")
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read(), exc.headers.get("Content-Type", "")


def heard_positions(rig) -> dict[int, tuple[float, float, float]]:
    """The autopilot's LOCAL_POSITION_NED as this test's ground station hears it, by
    time_boot_ms: (x, y, z) [m], filled while the station receives."""
    heard: dict[int, tuple[float, float, float]] = {}

    def note(m) -> None:
        if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcComponent() == 1:
            heard[m.time_boot_ms] = (m.x, m.y, m.z)

    rig.gcs.observers.append(note)
    return heard


def start_view(log_dir: Path, urls: list[str], *extra: str, name: str = "view") -> View:
    argv = [sys.executable, "-m", "gcs_tools", "view", "--port", "0", "--timeout", "30"]
    for url in urls:
        argv += ["--connect", url]
    proc = Proc(name, argv + list(extra), log_dir)
    deadline = time.monotonic() + START_S
    while True:
        m = _URL.search(proc.stdout_text())
        if m:
            return View(proc, m.group(1), m.group(3))
        if not proc.alive or time.monotonic() > deadline:
            out = proc.tail()
            proc.stop()
            raise AssertionError(f"sitl-gcs view did not print its URL within {START_S} s:\n{out}")
        time.sleep(0.1)


def sse_events(view: View, timeout: float = 30.0):
    """The JSON documents of the page's event stream, one by one."""
    with urllib.request.urlopen(view.base + "api/stream", timeout=timeout) as r:
        for line in r:
            if line.startswith(b"data: "):
                yield json.loads(line[6:])
