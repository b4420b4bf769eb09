"""Every relative link of README.md and docs/**/*.md resolves (issue 24: the README became a front
door and the manual moved to docs/, so a moved heading or page must not leave a dead link).

A link ``[text](target)`` or image ``![alt](target)`` outside code is checked when its target has
no URL scheme: the path, relative to the page, names an existing file or directory, and an
``#anchor`` (on another page or the same one) is the GitHub slug of one of that page's headings.
Pure: reads the files, nothing else. Also the front door's own promises: at most ~200 lines, the
two set-up commands ``make demo`` and ``make test`` once each, and every page of docs/ reachable
from it by links.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").rglob("*.md"))]

FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.S | re.M)
CODE_SPAN = re.compile(r"(`+)(.+?)\1", re.S)
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$", re.M)
SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")
# A generated fragment whose text is inserted into another page (gcs_tools/sweep/publish.py puts
# docs/sweeps/section.md into docs/results.md): its links are read where they are shown.
FRAGMENTS = {ROOT / "docs" / "sweeps" / "section.md": ROOT / "docs" / "results.md"}


def _prose(text: str) -> str:
    """The page without fenced blocks (headings and links inside them are code)."""
    return FENCE.sub("", text)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: the rendered text (code spans' content, links' text),
    lower case, every character but letters, digits, '-', '_' and spaces dropped, spaces -> '-'."""
    text = CODE_SPAN.sub(lambda m: m.group(2), heading)
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"[*_]{1,3}(\S.*?\S|\S)[*_]{1,3}", r"\1", text)  # emphasis markers
    text = text.strip().lower()
    text = "".join(ch for ch in text if ch.isalnum() or ch in "-_ ")
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Every heading anchor of the page, duplicates numbered as GitHub does (-1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for m in HEADING.finditer(_prose(page.read_text(encoding="utf-8"))):
        base = slug(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(page: Path) -> list[str]:
    """The targets of the page's links and images outside code."""
    text = CODE_SPAN.sub("code", _prose(page.read_text(encoding="utf-8")))
    return [m.group(1) for m in LINK.finditer(text)]


def broken(page: Path) -> list[str]:
    """The page's relative links that name no file, or no heading of their page."""
    bad = []
    for target in links(page):
        if SCHEME.match(target):
            continue  # http(s), mailto: not checked (no network in the unit tier)
        path_part, _, anchor = target.partition("#")
        shown_in = FRAGMENTS.get(page, page)
        dest = (shown_in.parent / path_part).resolve() if path_part else shown_in
        if not dest.exists():
            bad.append(f"{target}: no such file {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}")
        elif anchor and (dest.suffix != ".md" or anchor not in anchors(dest)):
            bad.append(f"{target}: no heading #{anchor} in {dest.name}")
    return bad


def test_the_slug_is_githubs():
    assert slug("Sweeps (`sitl-gcs sweep`, on Dask)") == "sweeps-sitl-gcs-sweep-on-dask"
    assert slug("Torque disturbances, weak motors and when to fail (issue 19)") == (
        "torque-disturbances-weak-motors-and-when-to-fail-issue-19"
    )
    assert slug("HIL trust: an authenticated pair, pinned peers, sane times, bounded work") == (
        "hil-trust-an-authenticated-pair-pinned-peers-sane-times-bounded-work"
    )
    assert slug("The `.tlog` (`autopilot/mavlink/tlog.py`)") == "the-tlog-autopilotmavlinktlogpy"


def test_a_dead_link_is_found(tmp_path):
    """The checker is not vacuous: a missing file, a missing heading and one inside code."""
    (tmp_path / "other.md").write_text("# Other page\n\n## A heading\n\n```sh\n# not a heading\n```\n")
    page = tmp_path / "page.md"
    page.write_text(
        "# Title\n\n[ok](other.md#a-heading) [ok](#title) `[code](nowhere.md)`\n"
        "[gone](missing.md) [no heading](other.md#not-a-heading) [fenced](other.md#not-a-heading-1)\n"
        "```sh\n[in a block](nowhere.md)\n```\n"
    )
    assert [b.split(":")[0] for b in broken(page)] == [
        "missing.md",
        "other.md#not-a-heading",
        "other.md#not-a-heading-1",
    ]


def test_duplicate_headings_are_numbered(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("# Runs\n\n## Runs\n\n### Runs\n")
    assert anchors(page) == {"runs", "runs-1", "runs-2"}


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_every_relative_link_resolves(page):
    assert broken(page) == []


def test_a_fragment_is_shown_where_its_links_are_read():
    for fragment, page in FRAGMENTS.items():
        assert fragment.read_text(encoding="utf-8").strip() in page.read_text(encoding="utf-8")


def test_the_front_door():
    """README.md is a front door (issue 24): short, the two set-up commands once each, in one block."""
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    blocks = re.findall(r"```(?:sh|bash)\n(.*?)```", text, re.S)
    commands = [line.split("#")[0].strip() for block in blocks for line in block.splitlines()]
    assert [c for c in commands if c] == ["make demo", "make test"]


def _linked_pages(page: Path) -> set[Path]:
    out = set()
    for target in links(page):
        path_part = target.partition("#")[0]
        if path_part and not SCHEME.match(target):
            dest = (page.parent / path_part).resolve()
            if dest.suffix == ".md" and dest.is_file():
                out.add(dest)
    return out


def test_every_docs_page_is_reachable_from_the_readme():
    """Each page of docs/ (top level) is linked from the README or from a page it links to; a new
    page wants its line in the README's "What it offers" (or a link from the page it extends)."""
    reached, todo = {README.resolve()}, [README.resolve()]
    while todo:
        for dest in _linked_pages(todo.pop()) - reached:
            reached.add(dest)
            todo.append(dest)
    pages = {p.resolve() for p in (ROOT / "docs").glob("*.md")}
    assert sorted(p.name for p in pages - reached) == []
