"""The live view in a real browser (headless Chromium, Playwright; tests/integration/browser.py):
one simulator + autopilot pair in real time, ``sitl-gcs view`` as a peer of its GCS link.

Criteria: the page loads with no console error and fetches nothing but the tool's own URLs; the
position it shows is the autopilot's LOCAL_POSITION_NED of the same time stamp (within 0.1 m;
the test's own peer hears them) and is at most 0.5 s of vehicle time behind the newest
LOCAL_POSITION_NED the test has heard, in 90 % of 20 looks (the rest on a loaded machine within
1 s); the page's own latest-telemetry age is reported; a button pressed on a page opened without
the token is refused (403, said on the page) and the vehicle stays disarmed; the same button on
the page with the token arms it (the page shows ARMED).
"""

from __future__ import annotations

import statistics
import time

import pytest

from .browser import Watched, browser, screenshot
from .harness import ARMED_FLAG
from .view_helpers import heard_positions, start_view

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # ~20 s: a real-time pair and a browser

SHOWN = "() => { const e = document.querySelector('#vehicle-1 .v-pos'); return e && e.dataset.t ? " \
    "{t: +e.dataset.t, x: +e.dataset.x, y: +e.dataset.y, z: +e.dataset.z} : null; }"  # fmt: skip


def _wait(cond, timeout_s: float, what: str, pump=None):
    deadline = time.monotonic() + timeout_s
    while True:
        got = cond()
        if got:
            return got
        assert time.monotonic() < deadline, f"{what} not within {timeout_s} s"
        if pump is not None:
            pump(0.05)
        else:
            time.sleep(0.05)


def test_live_view_in_chromium(rig_factory, tmp_path):
    rig = rig_factory(sim_args=("--speed", "1"))
    heard = heard_positions(rig)
    view = start_view(tmp_path, [f"udpout:127.0.0.1:{rig.ports.gcs_local}"])
    try:
        with browser(tmp_path / "profile") as ctx:
            w = Watched(ctx)
            page = w.page
            page.goto(view.page_url)
            _wait(lambda: page.evaluate(SHOWN), 30.0, "a position on the page", rig.gcs.drain)
            behind, matched = [], 0
            for _ in range(20):
                rig.gcs.drain(0.1)
                shown = page.evaluate(SHOWN)
                rig.gcs.link.pump(0.0)  # what has arrived meanwhile: the newest telemetry
                newest = max(heard) * 1e-3
                behind.append(newest - shown["t"])
                ms = round(shown["t"] * 1000)
                if ms in heard:
                    err = max(abs(a - b) for a, b in zip((shown["x"], shown["y"], shown["z"]), heard[ms]))
                    assert err < 0.1, f"the page shows {shown}, the autopilot said {heard[ms]}"
                    matched += 1
            behind.sort()
            print(f"page behind the telemetry [s of vehicle time]: median {statistics.median(behind):.3f}, "
                  f"90 % {behind[17]:.3f}, max {behind[-1]:.3f}")  # fmt: skip
            assert matched >= 15, f"only {matched} of 20 shown positions were heard by the test"
            assert behind[17] < 0.5 and behind[-1] < 1.0, behind
            lag = page.evaluate("() => window.sitlView.lagSamples[1]")
            assert lag, "the page reports no latest-telemetry age"
            print(f"page's latest-telemetry age [s]: median {statistics.median(lag):.3f} over {len(lag)} samples")
            _wait(lambda: page.evaluate("() => window.sitlView.draws") > 0, 10.0, "a drawing")
            rig.gcs.drain(1.0)  # a second more of track for the screenshot
            screenshot(page, "view.png", tmp_path)
            assert not w.errors, w.errors
            own = view.base.rstrip("/")
            assert all(u.startswith(own) or u.startswith("data:") for u in w.requests), w.requests

            # without the token: the button is refused and nothing happens
            bare = Watched(ctx).page
            bare.goto(view.base)
            bare.click("#vehicle-1 button[data-command=arm]")
            _wait(lambda: "refused (403)" in bare.inner_text("#vehicle-1 .answer"), 15.0, "the refusal on the page")
            rig.gcs.drain(0.5)
            assert not rig.gcs.heartbeat().base_mode & ARMED_FLAG, "a command without the token armed the vehicle"

            # with it: the vehicle arms
            page.click("#vehicle-1 button[data-command=arm]")
            _wait(lambda: "ACCEPTED" in page.inner_text("#vehicle-1 .answer"), 15.0, "arm ACCEPTED on the page")
            rig.gcs.wait_armed(True, timeout=10.0)
            _wait(lambda: page.inner_text("#vehicle-1 .v-armed") == "ARMED", 10.0, "ARMED on the page", rig.gcs.drain)
    finally:
        view.stop()
