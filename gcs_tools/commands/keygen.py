"""``sitl-gcs keygen FILE [--force]``: a new MAVLink 2 signing key.

Writes 32 random bytes (``secrets``) as 64 hexadecimal characters and a newline to FILE, mode
0600, and prints the key's fingerprint (never the key). Refuses to overwrite an existing FILE
unless ``--force``. Give the same FILE to ``sitl-autopilot --signing-key`` and to the
``sitl-gcs`` commands (``--signing-key``); MAVProxy and QGroundControl take a passphrase
instead: start the autopilot with an empty FILE and send ``signing setup PASSPHRASE`` from
MAVProxy (trust on first use; the autopilot saves sha256(PASSPHRASE) in FILE).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from gcs_tools.commands._common import EXIT_FAILED, EXIT_OK, guarded


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=Path, metavar="FILE", help="where to write the key (mode 0600)")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        from sitl_common.signing import fingerprint, write_new_key

        try:
            key = write_new_key(args.file, force=args.force)
        except FileExistsError as exc:
            err.write(f"sitl-gcs keygen: error: {exc}\n")
            return EXIT_FAILED
        out.write(f"wrote a new signing key to {args.file} (mode 0600, fingerprint {fingerprint(key)})\n")
        return EXIT_OK

    return guarded("keygen", body, out, err)
