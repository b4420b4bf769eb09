"""Three vehicles in one live view in headless Chromium: ``sitl-gcs fleet 3`` in real time (each
autopilot streams LOCAL_POSITION_NED at its default 50 Hz), ``sitl-gcs view`` joined to the three
GCS links.

Criteria: the page shows the three vehicles (a card each) and receives each one's 50 Hz (at
least 45 rows per second of vehicle time over the last 2 s); over 5 s the page's own
latest-telemetry age (sampled by the page every 0.1 s: now minus the receive time of the newest
row it holds) stays under 0.2 s for 90 % of the samples of every vehicle; no console error.
"""

from __future__ import annotations

import re
import socket
import statistics
import sys
import time

import pytest

from .browser import Watched, browser, screenshot
from .harness import Proc
from .view_helpers import start_view

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # ~30 s: six processes and a browser

FLEET_START_S = 90.0  # six processes starting at once on a loaded 2-core machine
MEASURE_S = 5.0


def test_three_vehicles_at_50_hz_keep_the_page_lag_low(tmp_path):
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the fleet's shared ground-station port
    sink.bind(("127.0.0.1", 0))
    argv = [sys.executable, "-m", "gcs_tools", "fleet", "3", "--free-ports", "--speed", "1",
            "--gcs-port", str(sink.getsockname()[1]), "--log-dir", str(tmp_path / "fleet")]  # fmt: skip
    fleet = Proc("fleet", argv, tmp_path)
    view = None
    try:
        fleet.wait_stderr("Ctrl-C stops them all", FLEET_START_S)
        ports = re.findall(r"system \d \(instance \d\): .*?GCS link 127\.0\.0\.1:(\d+)", fleet.stderr_text())
        assert len(ports) == 3, fleet.stderr_text()
        view = start_view(tmp_path, [f"udpout:127.0.0.1:{p}" for p in ports])
        with browser(tmp_path / "profile") as ctx:
            w = Watched(ctx)
            page = w.page
            page.goto(view.page_url)
            deadline = time.monotonic() + FLEET_START_S
            while page.evaluate("() => Object.keys(window.sitlView.shown).length") < 3:
                assert time.monotonic() < deadline, "the page did not show three vehicles"
                assert fleet.alive, fleet.tail()
                time.sleep(0.2)
            assert page.locator(".card").count() == 3
            time.sleep(1.0)  # the first pushes carry the history: measure the steady state
            page.evaluate(
                "() => { for (const k in window.sitlView.lagSamples) window.sitlView.lagSamples[k].length = 0; }"
            )
            time.sleep(MEASURE_S)
            lags = page.evaluate("() => window.sitlView.lagSamples")
            rates = page.evaluate(
                """() => Object.fromEntries([1, 2, 3].map((s) => {
                     const t = window.sitlView.times(s);
                     const t1 = t[t.length - 1], n = t.filter((x) => x > t1 - 2).length;
                     return [s, (n - 1) / 2]; }))"""
            )
            screenshot(page, "view-fleet.png", tmp_path)
            assert not w.errors, w.errors
        report = []
        for s in ("1", "2", "3"):
            a = sorted(lags[s])
            assert len(a) >= 20, f"system {s}: {len(a)} lag samples in {MEASURE_S} s"
            p90 = a[int(0.9 * (len(a) - 1))]
            report.append(f"system {s}: median {statistics.median(a):.3f} s, 90 % {p90:.3f} s, max {a[-1]:.3f} s, "
                          f"{rates[s]:.1f} rows/s")  # fmt: skip
            assert rates[s] >= 45, f"system {s} reached the page at {rates[s]} rows per second of its time"
            assert p90 < 0.2, report
        print("page lag (latest-telemetry age):", "; ".join(report))
    finally:
        if view is not None:
            view.stop()
        fleet.stop()
        sink.close()
