"""``sitl-gcs compare RUN... --out FILE.html``: runs side by side in one self-contained HTML file
(tracks, errors over time, metric and claim tables), which opens offline. RUN: a report folder
(``sitl-gcs scenario --report DIR``), a folder of reports (``--controller all``, ``--all``: each
one a run), a ``run_log.npz`` or a ``.tlog``. See :mod:`gcs_tools.view.compare`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from gcs_tools.commands._common import EXIT_OK, UsageError, guarded


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n")[0].split(": ", 1)[-1]
    p.add_argument("runs", nargs="+", metavar="RUN", help="report folder, folder of reports, run_log.npz or .tlog")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.html", help="the HTML file to write")
    p.add_argument("--title", default=None, help="the page's title (default: the run, or 'N runs compared')")


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from gcs_tools.view.compare import load_runs, write_html

        if args.out.suffix.lower() not in (".html", ".htm"):
            raise UsageError(f"--out {args.out}: an .html file")
        runs = [r for path in args.runs for r in load_runs(path)]
        path = write_html(runs, args.out, args.title)
        for k, r in enumerate(runs):
            err.write(f"compare: {k + 1}. {r.label} ({r.source}, {len(r.log)} rows)\n")
        out.write(f"comparison of {len(runs)} runs: {path}\n")
        return EXIT_OK

    return guarded("compare", body, out, err)


__all__ = ["add_arguments", "run"]
