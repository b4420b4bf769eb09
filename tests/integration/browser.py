"""Headless Chromium for the view tests: Debian's ``/usr/bin/chromium`` driven by Playwright
(never a downloaded browser), with the flags that keep it off the network, a fresh profile per
test, and every console error and page error collected.

Without Chromium or Playwright the test is skipped with the reason, except in CI (``CI=true``,
where ``.ci/run`` installs Chromium): there it fails.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _unavailable(why: str):
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{why}: in CI the browser tests must run (.ci/run installs chromium)")
    pytest.skip(f"{why} (apt-get install -y chromium; pip install playwright)")


@contextlib.contextmanager
def browser(profile_dir: Path):
    """A Playwright browser context on Debian's Chromium with a fresh profile in ``profile_dir``."""
    if not CHROMIUM.exists():
        _unavailable(f"{CHROMIUM} is not installed")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("the playwright package is not installed")
    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(profile_dir), executable_path=str(CHROMIUM), headless=True, args=ARGS
        )
        try:
            yield ctx
        finally:
            ctx.close()


class Watched:
    """A page with its console errors and uncaught exceptions in :attr:`errors`."""

    def __init__(self, ctx):
        self.page = ctx.new_page()
        self.errors: list[str] = []
        self.page.on(
            "console", lambda m: self.errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None
        )
        self.page.on("pageerror", lambda exc: self.errors.append(f"page error: {exc}"))
        self.requests: list[str] = []
        self.page.on("request", lambda r: self.requests.append(r.url))


def screenshot(page, name: str, tmp_path: Path) -> Path:
    """The page as PNG in ``tmp_path``, and in ``$VIEW_SCREENSHOT_DIR`` when set (docs/img)."""
    path = tmp_path / name
    page.screenshot(path=str(path), full_page=True)
    out = os.environ.get("VIEW_SCREENSHOT_DIR")
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / name).write_bytes(path.read_bytes())
    return path
