"""MAVLink routing between the autopilot's links (the MAVLink routing rules; system S is ours):

- a message with no target, or target (0, 0), is for us and is forwarded to every other link;
- target (S, 0) is for us and is forwarded to the links where a system-S component was seen;
- target (0, C) with C a component (not 0) is for component C of every system: ours when C is
  the autopilot's, and forwarded to the links where a component C was seen (so (0, 25) reaches
  the simulator alone: one handler, one COMMAND_ACK);
- a target seen on some link goes there only; (S, autopilot component) is ours only.

Every (system, component) target thus has at most one handler in this system: the autopilot
for (0 or S, 0 or 1), the simulator for (0 or S, 25) (its broadcast commands, component 0, are
only the ones the autopilot leaves to it: ``autopilot.mavlink.commands``), nobody here else.

The simulator (S, 25) is pre-seeded on the simulator link and pinned there (a ground station
claiming to be it cannot draw its traffic), so ground stations reach its SIM_* parameters and
commands through us. The HIL messages are never forwarded. The table of who was seen where
holds at most :data:`MAX_SEEN` senders; a new one beyond that evicts the least recently heard
(genuine senders heartbeat, so they come back at once; with a signing key only signed frames
reach the router, so only key holders can fill it).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil import AUTOPILOT_COMPONENT_ID, HIL_MESSAGE_IDS, SIM_COMPONENT_ID

MAX_SEEN = 64
TARGETED_IDS = frozenset(mid for mid, cls in mavlink2.mavlink_map.items() if "target_system" in cls.fieldnames)


class Router:
    """Who was seen where, and where each message goes.

    Args:
        system_id: ours.
        links: every link (the simulator's first); ``sim``: the simulator's.
        log: called with each forwarded frame that goes to a ground link (once per frame).

    A message may come with a reply view of its link (``via``: the link itself, see
    :class:`autopilot.mavlink.ground_link.ReplyTo`): routing is per link.
    """

    def __init__(self, system_id: int, links: list, sim, log: Callable[[bytes], None]):
        self.system_id = int(system_id)
        self.links = list(links)
        self.log = log
        self.pinned = {(self.system_id, SIM_COMPONENT_ID): sim}
        self.seen: OrderedDict[tuple, object] = OrderedDict(self.pinned)
        self.forwarded = 0
        self.evicted = 0

    def route(self, msg, link) -> bool:
        """Note the sender, forward ``msg`` where the rules say; True when it is also for us.
        A message from ourselves (looped back) is neither."""
        link = getattr(link, "via", link)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        sysid = self.system_id
        if src == (sysid, AUTOPILOT_COMPONENT_ID):
            return False
        self._note(src, link)
        mid = msg.get_msgId()
        tsys = getattr(msg, "target_system", 0) if mid in TARGETED_IDS else 0
        tcomp = getattr(msg, "target_component", 0) if mid in TARGETED_IDS else 0
        if not (tsys == sysid and tcomp == AUTOPILOT_COMPONENT_ID) and mid not in HIL_MESSAGE_IDS:
            self._forward(msg.get_msgbuf(), link, tsys, tcomp)
        return (tsys == 0 or tsys == sysid) and (tcomp == 0 or tcomp == AUTOPILOT_COMPONENT_ID)

    def _note(self, src: tuple, link) -> None:
        pinned = self.pinned.get(src)
        if pinned is not None:
            return
        seen = self.seen
        if src in seen:
            seen.move_to_end(src)
        seen[src] = link
        if len(seen) > MAX_SEEN + len(self.pinned):
            for key in seen:
                if key not in self.pinned:
                    del seen[key]
                    self.evicted += 1
                    break

    def _forward(self, buf: bytes, src_link, tsys: int, tcomp: int) -> None:
        if tsys == 0 and tcomp == 0:
            targets = [lk for lk in self.links if lk is not src_link]
        elif tsys == 0:  # component tcomp of any system: where such a component was seen
            targets = list(
                {id(lk): lk for (_s, c), lk in self.seen.items() if c == tcomp and lk is not src_link}.values()
            )
        elif tcomp == 0:
            targets = list(
                {id(lk): lk for (s, _c), lk in self.seen.items() if s == tsys and lk is not src_link}.values()
            )
        else:
            link = self.seen.get((tsys, tcomp))
            targets = [] if link is None or link is src_link else [link]
        if not targets:
            return
        logged = False
        for link in targets:
            link.send(buf)
            if link.gcs_side and not logged:
                self.log(buf)
                logged = True
        self.forwarded += 1
