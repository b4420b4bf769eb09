"""MAVLink 2 signing on the autopilot's ground links (GCS and API; the HIL link stays unsigned):
the key, the outgoing timestamps, the check of every received frame, SETUP_SIGNING, and the
rejection counters and reports. No sockets: the ground links call it.

- No key (no ``--signing-key``, or its FILE still empty): nothing is signed or checked.
- With a key: every frame the ground links send is signed (link_id = the link's number), and
  from ground stations only correctly signed frames with a fresh timestamp are accepted
  (:class:`sitl_common.signing.StreamVerifier`: the signature is checked before the stream's
  timestamp is committed). Unsigned HEARTBEAT and RADIO_STATUS are accepted, as PX4 does
  (counted as ``unsigned_accepted``), and dropped there: they make no peer, do not count for
  the GCS-loss failsafe and are not forwarded. Everything else is rejected and counted by
  reason (``rejected_unsigned``, ``rejected_bad_signature``, ``rejected_replay``,
  ``rejected_old_stream``); :meth:`GroundSigning.report` says when to tell the operator
  (STATUSTEXT at most once per :data:`REPORT_EVERY_S` per sender address, and at most
  :data:`REPORTS_PER_WINDOW` reports per window in all, so that many addresses cannot turn
  the reports into a flood).
- Outgoing timestamps come from the wall clock (never simulated time: lockstep runs faster
  than real time, and a receiver rejects a new stream more than 60 s behind its own clock),
  guarded to increase by at least one per frame.
- A stream seen for the first time must be newer than this process's start (and at most 60 s
  behind the wall clock): a signed frame captured before a restart and replayed to the
  restarted autopilot is rejected as an old stream.
- SETUP_SIGNING (256, never forwarded, no ACK: the answer is a STATUSTEXT): with
  ``--signing-key FILE`` and no key in FILE yet, the first one is accepted (trust on first use)
  and written to FILE (mode 0600) only while disarmed, only within ``tofu_window_s`` of wall
  time after the start (``--signing-tofu S``, 60 s by default, 0 = never) and only from a
  heartbeating peer of the link; the sender's address is in the notice. Its initial_timestamp
  moves our outgoing clock at most :data:`sitl_common.signing.INITIAL_TIMESTAMP_AHEAD_S` ahead
  of the wall clock (never to the 48-bit maximum); afterwards a change (a new key, or all-zero key and timestamp
  0 = remove it, which empties FILE) is accepted only signed with the current key and never
  while armed. Without ``--signing-key`` it is refused with the reason.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common import signing as sg

UNSIGNED_ALLOWED = frozenset({mavlink2.MAVLINK_MSG_ID_HEARTBEAT, mavlink2.MAVLINK_MSG_ID_RADIO_STATUS})
UNSIGNED_ACCEPTED = "unsigned, accepted"  # verdict: an allowed unsigned message
REPORT_EVERY_S = 10.0
REPORTS_PER_WINDOW = 8
TOFU_WINDOW_S = 60.0  # default of --signing-tofu: trust on first use only this long after the start
_MAX_REPORTED = 256
_COUNTER = {
    sg.UNSIGNED: "rejected_unsigned",
    sg.BAD_SIGNATURE: "rejected_bad_signature",
    sg.REPLAY: "rejected_replay",
    sg.OLD_STREAM: "rejected_old_stream",
}


SigningClock = sg.SigningClock  # (where it lived before: the simulator signs the HIL link with it too)


class GroundSigning:
    """The signing state shared by the ground links (module docstring).

    Args:
        key_file: ``--signing-key FILE`` or None (signing off; SETUP_SIGNING refused).
        unix_us: the wall clock [us since the epoch].
        key: the key already read from ``key_file`` (:meth:`from_file` reads it).
        tofu_until_s: the monotonic wall time [s] after which an empty FILE takes no
            SETUP_SIGNING any more (trust on first use closed); inf: no limit.
    """

    def __init__(
        self,
        key_file: str | Path | None,
        unix_us: Callable[[], int],
        key: bytes | None = None,
        tofu_until_s: float = math.inf,
    ):
        self.key_file = None if key_file is None else Path(key_file)
        self.clock = SigningClock(unix_us)
        self.start_ts = sg.timestamp_of_unix_us(unix_us())  # no new stream older than this
        self.tofu_until_s = float(tofu_until_s)
        self.key: bytes | None = None
        self.verifier: sg.StreamVerifier | None = None
        self.stats = {name: 0 for name in _COUNTER.values()}
        self.stats.update(unsigned_accepted=0, setup_signing_accepted=0, setup_signing_refused=0)
        self._reported: collections.OrderedDict[tuple, float] = collections.OrderedDict()
        self._report_times: collections.deque = collections.deque()
        self._rejected_by: dict[tuple, int] = {}
        if key is not None:
            self._set_key(key)

    @classmethod
    def from_file(
        cls, key_file: str | Path, unix_us: Callable[[], int], tofu_until_s: float = math.inf
    ) -> GroundSigning:
        """The state for ``--signing-key key_file`` (KeyFileError, OSError when unreadable)."""
        return cls(key_file, unix_us, sg.load_key(key_file), tofu_until_s)

    @property
    def active(self) -> bool:
        """A key is set: everything is signed and checked."""
        return self.key is not None

    def _set_key(self, key: bytes | None) -> None:
        self.key = None if key is None else bytes(key)
        self.verifier = None if self.key is None else sg.StreamVerifier(self.key, not_before_ts=self.start_ts)

    # ------------------------------------------------------------------ frames
    def check(self, frame, mid: int) -> str:
        """The verdict on one received frame: :data:`sitl_common.signing.OK` (go on),
        :data:`UNSIGNED_ACCEPTED` (an allowed unsigned message: counted, goes no further) or a
        rejection reason (counted). Always OK without a key."""
        if self.verifier is None:
            return sg.OK
        verdict = self.verifier.verify(frame, self.clock.now())
        if verdict == sg.UNSIGNED and mid in UNSIGNED_ALLOWED:
            self.stats["unsigned_accepted"] += 1
            return UNSIGNED_ACCEPTED
        if verdict != sg.OK:
            self.stats[_COUNTER[verdict]] += 1
        return verdict

    def sign(self, data: bytes, link_id: int) -> bytes:
        """``data`` (whole frames) as it goes out on the ground link ``link_id``."""
        if self.key is None:
            return data
        return sg.sign_datagram(data, self.key, link_id, self.clock.next)

    @property
    def rejected(self) -> int:
        return sum(self.stats[name] for name in _COUNTER.values())

    def report(self, addr: tuple, wall_s: float) -> int | None:
        """A frame from ``addr`` was rejected: the number rejected from it so far when the
        operator should be told now (module docstring), else None."""
        n = self._rejected_by.get(addr, 0) + 1
        if len(self._rejected_by) >= _MAX_REPORTED and addr not in self._rejected_by:
            self._rejected_by.clear()
        self._rejected_by[addr] = n
        last = self._reported.get(addr)
        if last is not None and wall_s - last < REPORT_EVERY_S:
            return None
        times = self._report_times
        while times and wall_s - times[0] >= REPORT_EVERY_S:
            times.popleft()
        if len(times) >= REPORTS_PER_WINDOW:
            return None
        times.append(wall_s)
        self._reported[addr] = wall_s
        self._reported.move_to_end(addr)
        while len(self._reported) > _MAX_REPORTED:
            self._reported.popitem(last=False)
        return n

    # ------------------------------------------------------------------ SETUP_SIGNING
    def setup(
        self, msg, signed: bool, armed: bool, from_peer: bool = True, wall_s: float = -math.inf
    ) -> tuple[bool, str]:
        """Handle one SETUP_SIGNING (module docstring): (accepted, text for the operator).
        ``signed``: it passed :meth:`check` with the current key; ``from_peer``: its sender
        heartbeats on the link; ``wall_s``: monotonic wall time [s]."""
        key = bytes(int(b) & 0xFF for b in msg.secret_key)
        initial_ts = int(msg.initial_timestamp)
        remove = not any(key) and initial_ts == 0
        if self.key_file is None:
            return self._refused("SETUP_SIGNING refused: no --signing-key FILE")
        if len(key) != sg.KEY_BYTES:
            return self._refused("SETUP_SIGNING refused: the key is not 32 bytes")
        if self.key is None:
            if remove:
                return self._refused("SETUP_SIGNING: no key to remove")
            # (the sender's address goes to stderr: ground_link; texts stay one STATUSTEXT)
            if armed:
                return self._refused("SETUP_SIGNING refused while armed")
            if wall_s > self.tofu_until_s:
                return self._refused("SETUP_SIGNING refused: first use window closed")
            if not from_peer:
                return self._refused("SETUP_SIGNING refused: sender sends no heartbeat")
            how = "set (trust on first use)"
        else:
            if not signed:
                return self._refused("SETUP_SIGNING refused: not signed with the key")
            if armed:
                return self._refused("SETUP_SIGNING refused while armed")
            how = "removed (next SETUP_SIGNING sets one)" if remove else "changed by SETUP_SIGNING"
        try:
            sg.save_key(self.key_file, None if remove else key)
        except OSError as exc:
            return self._refused(f"SETUP_SIGNING refused: cannot write {self.key_file}: {exc.strerror or exc}")
        self._set_key(None if remove else key)
        if not remove:
            self.clock.advance_to(initial_ts)
        self.stats["setup_signing_accepted"] += 1
        # (texts of at most 50 characters: one STATUSTEXT, shown whole by every client)
        return True, f"signing: key {how}" if remove else f"signing: key {sg.fingerprint(key)} {how}"

    def _refused(self, text: str) -> tuple[bool, str]:
        self.stats["setup_signing_refused"] += 1
        return False, text
