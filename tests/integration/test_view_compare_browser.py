"""``sitl-gcs compare`` of four runs, opened in headless Chromium with every network request
refused, and a report's own ``report.html``.

The runs: the four controllers of ``circle-wind-mass`` (mass change at 5 s) flown in process for
5.5 s each, written as reports (so each has its ``report.html``). Criteria: ``sitl-gcs compare``
exits 0 and names the four runs; the file opens from disk with no request beyond itself (the
page would fail to draw without its inline scripts), no console error, four runs drawn, the
metric table with a column per run, the claim table present, the mass change marked as an event
of each run; a report's ``report.html`` draws its one run the same way, the comparison's own ``report.html``
the four.
"""

from __future__ import annotations

import io
import json

import pytest

from gcs_tools.cli import main

from .browser import Watched, browser, screenshot

pytestmark = pytest.mark.browser
CONTROLLERS = ("paper", "paper-adaptive", "lee", "pid")


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    err = io.StringIO()
    argv = ["scenario", "circle-wind-mass", "--in-process", "--controller", ",".join(CONTROLLERS),
            "--duration", "5.5", "--report", str(root), "--no-plots"]  # fmt: skip
    assert main(argv, io.StringIO(), err) == 0, err.getvalue()
    return root


def _open_offline(ctx, path):
    w = Watched(ctx)
    w.page.route("**/*", lambda route: route.continue_() if route.request.url.startswith("file://") else route.abort())
    w.page.goto(path.as_uri())
    w.page.wait_for_function("() => window.sitlCompare && window.sitlCompare.drawn", timeout=15000)
    return w


def test_compare_four_runs_offline(reports, tmp_path):
    out_file = tmp_path / "compare.html"
    out, err = io.StringIO(), io.StringIO()
    assert main(["compare", str(reports), "--out", str(out_file)], out, err) == 0, err.getvalue()
    assert "comparison of 4 runs" in out.getvalue()
    assert all(f"circle-wind-mass / {c} " in err.getvalue() for c in CONTROLLERS), err.getvalue()
    text = out_file.read_text()
    assert "<script src" not in text and "http://" not in text and "https://" not in text
    with browser(tmp_path / "profile") as ctx:
        w = _open_offline(ctx, out_file)
        page = w.page
        assert page.evaluate("() => window.sitlCompare.runs") == 4
        assert page.locator("table.metrics tr").first.locator("th").count() == 1 + 4
        assert page.locator("table.claims tr").count() > 1
        runs = json.loads(page.inner_text("#runs"))
        for r in runs:
            assert any(e[1] == "mass 4 -> 6 kg" and abs(e[0] - 5.0) < 0.01 for e in r["events"]), r["events"]
        screenshot(page, "compare.png", tmp_path)
        assert [u for u in w.requests if not u.startswith("file://")] == []
        assert not w.errors, w.errors
        assert page.evaluate("() => window.sitlCompare.errors") == []

        w = _open_offline(ctx, reports / "circle-wind-mass" / "lee" / "report.html")
        assert w.page.evaluate("() => window.sitlCompare.runs") == 1
        assert not w.errors, w.errors
        w = _open_offline(ctx, reports / "report.html")  # the comparison's own: the four overlaid
        assert w.page.evaluate("() => window.sitlCompare.runs") == 4
        assert not w.errors, w.errors


def test_compare_refuses_what_is_not_a_run(tmp_path):
    err = io.StringIO()
    assert main(["compare", str(tmp_path), "--out", str(tmp_path / "x.html")], io.StringIO(), err) == 2
    assert "no report in it" in err.getvalue()
    (tmp_path / "notes.txt").write_text("hello")
    err = io.StringIO()
    assert main(["compare", str(tmp_path / "notes.txt"), "--out", str(tmp_path / "x.html")], io.StringIO(), err) == 2
    assert "expected a report folder" in err.getvalue()
