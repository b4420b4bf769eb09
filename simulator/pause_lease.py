"""Who paused the simulation, and whether that client is still there. Pure: wall times [s] are
arguments (the loop reads the clock).

A pause taken by MAV_CMD_DO_PAUSE_CONTINUE param1 = 0 belongs to the (system, component) that
sent it. Every ground station (QGroundControl, MAVProxy, MAVSDK, ``sitl-gcs``) sends a HEARTBEAT
once per second, which the autopilot forwards to the simulator; once the owner's heartbeats
have stopped for :data:`PAUSE_LEASE_S` of wall time, the pause has expired (the loop resumes
and says so). A client that never heartbeats (a bare script) keeps its pause until a
``continue`` (param1 = 1, e.g. ``sitl-gcs resume``): its silence says nothing. A pause without
an owner (``sitl-sim --paused``, diverged physics) never expires. A heartbeat seen before the
pause counts only if it is at most :data:`PAUSE_LEASE_S` old: a tool that paused and was killed
before its next heartbeat is released all the same.

Heartbeats are remembered for at most :data:`MAX_STATIONS` senders (least recently heard
forgotten first), so no sender can grow the table.
"""

from __future__ import annotations

from collections import OrderedDict

PAUSE_LEASE_S = 3.0  # wall time without the owner's heartbeat before its pause expires
MAX_STATIONS = 16


class PauseLease:
    """The owner of the current pause and the latest heartbeat of each station (module docstring)."""

    def __init__(self, lease_s: float = PAUSE_LEASE_S, max_stations: int = MAX_STATIONS):
        self.lease_s = float(lease_s)
        self.max_stations = int(max_stations)
        self.owner: tuple[int, int] | None = None
        self._heard: OrderedDict[tuple[int, int], float] = OrderedDict()

    def heartbeat(self, src: tuple[int, int], wall_s: float) -> None:
        """A HEARTBEAT of ``src`` = (system, component) arrived at ``wall_s``."""
        heard = self._heard
        if src in heard:
            heard.move_to_end(src)
        heard[src] = wall_s
        while len(heard) > self.max_stations:
            heard.popitem(last=False)

    def paused_by(self, src: tuple[int, int], wall_s: float) -> None:
        """``src`` paused the simulation at ``wall_s``: it owns the pause from now on."""
        self.owner = src
        last = self._heard.get(src)
        if last is not None and wall_s - last > self.lease_s:
            del self._heard[src]  # an old heartbeat proves nothing about the sender now

    def release(self) -> None:
        """The pause ended (a continue, from anyone, or expiry)."""
        self.owner = None

    def expired(self, wall_s: float) -> bool:
        """The owner heartbeats, and its latest heartbeat is more than the lease old."""
        if self.owner is None:
            return False
        last = self._heard.get(self.owner)
        return last is not None and wall_s - last > self.lease_s
