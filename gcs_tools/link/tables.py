"""The ground station's tables of what the network sent, each with a bound: anyone who can send a
UDP datagram to ``sitl-gcs`` decides what arrives, so no table may grow with it.

- :class:`LatestTable`: the newest message per (type, system, component). Types are bounded by
  the dialect (pymavlink decodes only the messages it knows); senders are not (65536 (system,
  component) pairs), so at most :data:`MAX_SOURCES` senders are kept besides the vehicle's own
  (the autopilot and the simulator, never evicted); a new sender beyond that evicts the one
  heard from least recently, with all its messages.
- :class:`StatusTexts`: the newest :data:`MAX_STATUSTEXTS` STATUSTEXTs; the chunks of one long
  text (MAVLink 2 ``id``, ``chunk_seq``) are joined up to :data:`MAX_TEXT_CHARS` characters (the
  protocol allows 256 chunks of 50; a sender repeating one id must not grow one entry forever).
  ``len()`` counts every text ever added, so that "the texts since position n"
  (:meth:`StatusTexts.since`) stays right after old ones were dropped.
- the tracks ``sitl-gcs circle`` records: :class:`Track`, at most :data:`MAX_TRACK_SAMPLES`.
- :class:`VehicleTable`: the vehicles heard (system id -> the address their heartbeats came
  from), at most :data:`MAX_VEHICLES`, the one heard least recently forgotten first.
"""

from __future__ import annotations

import collections
from collections.abc import Iterable

MAX_SOURCES = 32  # (system, component) senders kept in LatestTable besides the pinned ones
MAX_STATUSTEXTS = 200  # texts kept
MAX_TEXT_CHARS = 2000  # characters of one (chunked) text: 40 chunks of 50
MAX_TRACK_SAMPLES = 200_000  # ~67 min of a 50 Hz stream
MAX_VEHICLES = 32  # systems kept in VehicleTable


class LatestTable(dict):
    """``{(type, system, component): message}`` with at most :data:`MAX_SOURCES` unpinned
    (system, component) senders (module docstring). ``pinned``: senders never evicted."""

    def __init__(self, pinned: Iterable[tuple[int, int]] = (), max_sources: int = MAX_SOURCES):
        super().__init__()
        self.pinned = frozenset(pinned)
        self.max_sources = int(max_sources)
        self._sources: collections.OrderedDict = collections.OrderedDict()  # sender -> its keys, LRU order
        self.evicted = 0  # senders forgotten

    def __setitem__(self, key, msg) -> None:
        src = key[1:]
        keys = self._sources.get(src)
        if keys is None:
            if src not in self.pinned and len(self._sources) - self._pinned_seen() >= self.max_sources:
                self._evict_one()
            keys = self._sources[src] = set()
        else:
            self._sources.move_to_end(src)
        keys.add(key)
        super().__setitem__(key, msg)

    def _pinned_seen(self) -> int:
        return sum(1 for s in self.pinned if s in self._sources)

    def _evict_one(self) -> None:
        for src in self._sources:
            if src not in self.pinned:
                for key in self._sources.pop(src):
                    super().pop(key, None)
                self.evicted += 1
                return

    @property
    def sources(self) -> list[tuple[int, int]]:
        """The senders kept, least recently heard first."""
        return list(self._sources)


class StatusTexts:
    """The newest STATUSTEXTs as (component, severity, text, id) (module docstring)."""

    def __init__(self, maxlen: int = MAX_STATUSTEXTS, max_chars: int = MAX_TEXT_CHARS):
        self._items: collections.deque = collections.deque(maxlen=maxlen)
        self.max_chars = int(max_chars)
        self.total = 0

    def add(self, component: int, severity: int, text: str, sid: int) -> None:
        """One STATUSTEXT; a chunk of the text just before it (same ``sid`` != 0 and component) is
        appended to it, up to ``max_chars``."""
        last = self._items[-1] if self._items else None
        if sid and last is not None and last[3] == sid and last[0] == component:
            if len(last[2]) < self.max_chars:
                self._items[-1] = (last[0], last[1], (last[2] + text)[: self.max_chars], sid)
            return
        self._items.append((component, severity, text[: self.max_chars], sid))
        self.total += 1

    def since(self, position: int) -> list:
        """The texts added at or after ``position`` (a ``len()`` taken earlier) that are still
        kept; a negative ``position`` counts from the newest (``since(-3)``: the last three)."""
        items = list(self._items)
        if position < 0:
            return items[position:]
        first = self.total - len(items)  # the position of the oldest text kept
        return items[max(0, position - first) :]

    def __len__(self) -> int:
        return self.total

    def __bool__(self) -> bool:
        return bool(self._items)

    def __iter__(self):
        return iter(self._items)

    def __getitem__(self, index):
        return self._items[index]


class Track(collections.deque):
    """A bounded record of samples (the newest :data:`MAX_TRACK_SAMPLES`)."""

    def __init__(self, maxlen: int = MAX_TRACK_SAMPLES):
        super().__init__(maxlen=maxlen)


class VehicleTable(collections.OrderedDict):
    """``{system id: address}`` of the vehicles heard (a component-1 HEARTBEAT that is not a
    ground station's), least recently heard first; at most :data:`MAX_VEHICLES` (anyone can
    claim any system id: the table must not grow with them)."""

    def __init__(self, max_vehicles: int = MAX_VEHICLES):
        super().__init__()
        self.max_vehicles = int(max_vehicles)

    def heard(self, system: int, address: str) -> None:
        if system in self:
            self.move_to_end(system)
        elif len(self) >= self.max_vehicles:
            self.popitem(last=False)
        self[system] = address

    def describe(self) -> str:
        """'system 1 at 127.0.0.1:18570, system 2 at 127.0.0.1:18571' (by system id)."""
        return ", ".join(f"system {s} at {a}" for s, a in sorted(self.items()))
