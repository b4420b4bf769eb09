"""Authentication of the HIL pair (simulator <-> autopilot): MAVLink 2 signing of the HIL link
with a secret only the pair holds. Both processes import it; no sockets, the clock is injected.

The pair secret (32 bytes) comes from a file (``--hil-key FILE``: 64 hexadecimal characters,
as ``sitl-gcs keygen`` writes) or from the environment variable :data:`ENV_VAR` (the same 64
characters), never from the command line (``ps`` shows command lines to every user). Whoever
starts the pair generates it (:mod:`gcs_tools.processes` and the tests' harness put a fresh one
in both children's environment); a user starting the two by hand writes one file and gives both
``--hil-key FILE``. Without a secret the pair runs unauthenticated (pinned by address only), as
before, and both processes say so on stderr.

With a secret:
- the simulator signs every frame it sends (:meth:`HilAuth.sign`; link id :data:`HIL_LINK_ID`,
  timestamps from the wall clock, at least one more per frame), and adopts a new HIL peer only
  on a correctly signed, fresh HEARTBEAT of (system, component 1) (:meth:`HilAuth.check`);
- the autopilot signs its HEARTBEATs to the simulator and takes from the simulator link only
  correctly signed, fresh frames (:meth:`HilAuth.open`: the rest are dropped and counted); what
  it forwards to the ground links is the unsigned frame (:func:`sitl_common.signing.strip_signature`),
  signed again there with the ground key when one is set.
Replays: each receiver keeps the newest timestamp per stream and refuses a new stream older
than its own start (:class:`sitl_common.signing.StreamVerifier`), so a frame captured before
either process restarted is refused by the restarted one.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping

from sitl_common import signing as sg

ENV_VAR = "SITL_HIL_KEY"
HIL_LINK_ID = 0  # signing link id of both directions (the streams differ by component: 1 and 25)
_HEADER = 10
_IFLAG_SIGNED = 0x01


def load_pair_key(path: str | None, environ: Mapping[str, str] = os.environ) -> tuple[bytes | None, str]:
    """The pair secret and where it came from: ``path`` (``--hil-key FILE``) when given, else
    :data:`ENV_VAR`, else (None, "none"). KeyFileError (naming the source) for a malformed
    secret or an empty / missing FILE, OSError when FILE cannot be read."""
    if path is not None:
        key = sg.load_key(path)
        if key is None:
            raise sg.KeyFileError(f"{path}: no HIL key in it (write one: sitl-gcs keygen {path})")
        return key, str(path)
    text = environ.get(ENV_VAR)
    if text is None or not text.strip():
        return None, "none"
    return sg.parse_key(text, f"${ENV_VAR}"), f"${ENV_VAR}"


class HilAuth:
    """The signing state of one end of the HIL pair (module docstring).

    Args:
        key: the pair secret (32 bytes).
        unix_us: the wall clock [us since the epoch]; its reading now is this end's start (no
            new stream older than it is accepted).
    """

    def __init__(self, key: bytes, unix_us: Callable[[], int]):
        self.key = bytes(key)
        self.clock = sg.SigningClock(unix_us)
        self.verifier = sg.StreamVerifier(self.key, not_before_ts=sg.timestamp_of_unix_us(unix_us()))
        self.stats = {
            "hil_signed_ok": 0,
            "hil_unsigned": 0,
            "hil_bad_signature": 0,
            "hil_replay": 0,
            "hil_old_stream": 0,
        }
        self._counter = {
            sg.OK: "hil_signed_ok", sg.UNSIGNED: "hil_unsigned", sg.BAD_SIGNATURE: "hil_bad_signature",
            sg.REPLAY: "hil_replay", sg.OLD_STREAM: "hil_old_stream",
        }  # fmt: skip

    @property
    def fingerprint(self) -> str:
        return sg.fingerprint(self.key)

    @property
    def rejected(self) -> int:
        st = self.stats
        return st["hil_unsigned"] + st["hil_bad_signature"] + st["hil_replay"] + st["hil_old_stream"]

    def sign(self, data) -> bytes:
        """Every unsigned MAVLink 2 frame of ``data`` signed with the pair secret."""
        return sg.sign_datagram(data, self.key, HIL_LINK_ID, self.clock.next)

    def check(self, frame) -> str:
        """The verdict on one whole frame (:class:`sitl_common.signing.StreamVerifier`), counted."""
        verdict = self.verifier.verify(frame, self.clock.now())
        self.stats[self._counter[verdict]] += 1
        return verdict

    def open(self, data) -> bytes:
        """The frames of one received datagram that are correctly signed and fresh, each as the
        unsigned frame, back to back (b"" when none is). Everything else (unsigned frames, bad
        signatures, replays, bytes that are not whole frames) is dropped and counted."""
        n = len(data)
        out = []
        i = 0
        verify = self.verifier.verify
        now = self.clock.now()
        stats = self.stats
        while i < n:
            if data[i] != 0xFD or n - i < _HEADER + 2:
                stats["hil_unsigned"] += 1  # MAVLink 1 or garbage: never signed
                break
            end = i + _HEADER + data[i + 1] + 2 + (sg.SIGNATURE_BLOCK if data[i + 2] & _IFLAG_SIGNED else 0)
            if end > n:
                stats["hil_unsigned"] += 1
                break
            frame = data[i:end]
            verdict = verify(frame, now)
            if verdict == sg.OK:
                stats["hil_signed_ok"] += 1
                try:
                    out.append(sg.strip_signature(frame))
                except ValueError:  # an unknown message id: nothing we could use
                    stats["hil_bad_signature"] += 1
            else:
                stats[self._counter[verdict]] += 1
            i = end
        return out[0] if len(out) == 1 else b"".join(out)


__all__ = ["ENV_VAR", "HIL_LINK_ID", "HilAuth", "load_pair_key"]
