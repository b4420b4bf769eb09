"""Publish sweep reports into the documentation (``make sweeps``).

::

    python -m gcs_tools.sweep.publish reports/sweeps/attitude-recovery reports/sweeps/circle-robustness
    python -m gcs_tools.sweep.publish --insert-only      # what `make results` does after rewriting results.md

Each report directory is copied to ``docs/sweeps/<name>/`` (summary.md, the figures, results.csv;
not the .jsonl or .parquet), ``docs/sweeps/section.md`` is written from their summaries (the
per-controller success table, the figures, a link to the whole summary), and that section is put
into ``docs/results.md`` between :data:`BEGIN` and :data:`END` (appended when the markers are not
there: ``make results`` regenerates the rest of that file from reports/all and then re-inserts it).
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

from sitl_common.vehicle_config import REPO_ROOT

DOCS = REPO_ROOT / "docs"
SWEEP_DOCS = DOCS / "sweeps"
SECTION = SWEEP_DOCS / "section.md"
RESULTS = DOCS / "results.md"
BEGIN = "<!-- BEGIN SWEEPS: make sweeps (python -m gcs_tools.sweep.publish); do not edit by hand -->"
END = "<!-- END SWEEPS -->"
COPIED = ("summary.md", "results.csv", "*.png")


def _part(text: str, title: str) -> list[str]:
    """The lines of ``## title`` of a summary up to the next heading."""
    lines = text.splitlines()
    try:
        start = lines.index(f"## {title}") + 1
    except ValueError:
        return []
    out = []
    for line in lines[start:]:
        if line.startswith("## "):
            break
        out.append(line)
    return out


def copy_report(report: Path) -> Path:
    """``report`` into docs/sweeps/<its name>/; returns the new directory."""
    dest = SWEEP_DOCS / report.name
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for pattern in COPIED:
        for path in report.glob(pattern):
            shutil.copy2(path, dest / path.name)
    return dest


def section(dirs: list[Path]) -> str:
    lines = [
        "## Sweeps beyond the paper (`make sweeps`)",
        "",
        "Monte-Carlo sweeps with `sitl-gcs sweep` (files in `config/sweeps/`, format and discussion in "
        "[sweeps.md](sweeps.md)); each row of a sweep's table is one in-process run. Whole summaries, "
        "per grid point and with quantiles, and the tables as CSV: linked below; what they show: "
        "[sweeps.md](sweeps.md#what-the-two-sweeps-show).",
        "",
    ]
    for d in dirs:
        text = (d / "summary.md").read_text(encoding="utf-8")
        title = text.splitlines()[0].lstrip("# ").strip()
        rel = d.relative_to(DOCS).as_posix()
        facts = [line for line in text.splitlines()[1:] if line.startswith("- ")]
        lines += [f"### {title}", "", *facts]
        lines += _part(text, "Success rate per controller")
        for fig in _part(text, "Figures"):
            m = re.match(r"!\[(.*)\]\((.*)\)", fig)
            if m:
                lines.append(f"![{m.group(1)}]({rel}/{m.group(2)})")
        lines += [
            "",
            f"Whole summary: [{rel}/summary.md]({rel}/summary.md); table: [{rel}/results.csv]({rel}/results.csv).",
            "",
        ]
    return "\n".join(lines).rstrip() + "\n"


def insert(results: Path = RESULTS, section_file: Path = SECTION) -> None:
    """Put ``section_file`` into ``results`` between the markers (replace, or append)."""
    if not section_file.is_file():
        return
    body = section_file.read_text(encoding="utf-8")
    text = results.read_text(encoding="utf-8") if results.is_file() else ""
    block = f"{BEGIN}\n\n{body}\n{END}\n"
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1].lstrip("\n")
        text = head + block + tail
    else:
        text = text.rstrip("\n") + "\n\n" + block
    results.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gcs_tools.sweep.publish", description=__doc__.split("\n")[0])
    p.add_argument("reports", nargs="*", type=Path, help="sweep report directories (sitl-gcs sweep --report DIR)")
    p.add_argument("--insert-only", action="store_true", help="only re-insert docs/sweeps/section.md")
    args = p.parse_args(argv)
    if not args.insert_only:
        if not args.reports:
            p.error("give the sweep report directories, or --insert-only")
        missing = [str(r) for r in args.reports if not (r / "summary.md").is_file()]
        if missing:
            sys.stderr.write(f"no summary.md in {', '.join(missing)}\n")
            return 2
        dirs = [copy_report(r) for r in args.reports]
        SECTION.write_text(section(dirs), encoding="utf-8")
    insert()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
