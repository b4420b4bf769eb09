"""Makes docs/img/view.png and docs/img/compare.png (docs/view.md), by hand:
``.venv/bin/python docs/img/screenshots.py`` (needs /usr/bin/chromium and playwright, as the
browser tests do; about a minute).

view.png: ``sitl-gcs fleet 3`` in real time, ``sitl-gcs view`` on its three GCS links, each
vehicle flying ``sitl-gcs circle --stream`` (2 m, 0.8-1.0 rad/s) and system 1's mass raised to 5 kg on the way
(an event on the time axis), shot 40 s in. compare.png: ``sitl-gcs compare`` of the four
controllers of ``circle-wind-mass`` flown in process.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from integration.browser import browser  # noqa: E402  (Debian's Chromium, the tests' flags)

OUT = ROOT / "docs" / "img"
GCS = [sys.executable, "-m", "gcs_tools"]


def _wait_for(proc: subprocess.Popen, path: Path, pattern: str, timeout_s: float) -> re.Match:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = re.search(pattern, path.read_text() if path.exists() else "")
        if m:
            return m
        if proc.poll() is not None:
            raise SystemExit(f"{proc.args[3]} exited: {path.read_text()[-2000:]}")
        time.sleep(0.2)
    raise SystemExit(f"no {pattern!r} in {path} within {timeout_s} s")


def live_view(tmp: Path) -> None:
    fleet_err = tmp / "fleet.err"
    fleet = subprocess.Popen(
        [*GCS, "fleet", "3", "--free-ports", "--speed", "1", "--log-dir", str(tmp / "fleet")],
        stdout=subprocess.DEVNULL, stderr=fleet_err.open("w"), cwd=ROOT,
    )  # fmt: skip
    procs = [fleet]
    try:
        _wait_for(fleet, fleet_err, "Ctrl-C stops them all", 120)
        ports = re.findall(r"GCS link 127\.0\.0\.1:(\d+)", fleet_err.read_text())
        urls = [f"udpout:127.0.0.1:{p}" for p in ports]
        view_out = tmp / "view.out"
        view = subprocess.Popen(
            [*GCS, "view", "--port", "0", *[a for u in urls for a in ("--connect", u)]],
            stdout=view_out.open("w"), stderr=subprocess.DEVNULL, cwd=ROOT,
        )  # fmt: skip
        procs.append(view)
        page_url = _wait_for(view, view_out, r"open (http://\S+)", 60).group(1)
        for k, url in enumerate(urls):
            circle = ["circle", "--connect", url, "--radius", "2", "--omega", str(0.8 + 0.1 * k), "--duration", "60"]
            procs.append(
                subprocess.Popen(
                    [*GCS, *circle, "--stream"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT
                )
            )
        with browser(tmp / "profile") as ctx:
            page = ctx.new_page()
            page.set_viewport_size({"width": 1400, "height": 1000})
            page.goto(page_url)
            time.sleep(20)
            subprocess.run([*GCS, "inject", "mass", "5", "--connect", urls[0]], cwd=ROOT, check=True)
            time.sleep(20)
            page.screenshot(path=str(OUT / "view.png"), full_page=True)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(60)


def comparison(tmp: Path) -> None:
    report = tmp / "runs"
    subprocess.run([*GCS, "scenario", "circle-wind-mass", "--in-process", "--controller", "all",
                    "--report", str(report), "--no-plots"], cwd=ROOT, check=True)  # fmt: skip
    html = tmp / "compare.html"
    subprocess.run([*GCS, "compare", str(report), "--out", str(html)], cwd=ROOT, check=True)
    with browser(tmp / "profile2") as ctx:
        page = ctx.new_page()
        page.set_viewport_size({"width": 1400, "height": 1000})
        page.goto(html.as_uri())
        page.wait_for_function("() => window.sitlCompare && window.sitlCompare.drawn")
        page.screenshot(path=str(OUT / "compare.png"), full_page=True)


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as d:
        live_view(Path(d))
        comparison(Path(d))
    print(f"wrote {OUT / 'view.png'} and {OUT / 'compare.png'}")
