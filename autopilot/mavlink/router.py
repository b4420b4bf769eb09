"""MAVLink routing between the autopilot's links (the MAVLink routing rules; system S is ours):

- a message with no target or target_system 0 is for us and is forwarded to every other link;
- target (S, 0) is for us and is forwarded to the links where a system-S component was seen;
- a target seen on some link goes there only; (S, autopilot component) is ours only.

The simulator (S, 25) is pre-seeded on the simulator link, so ground stations reach its SIM_*
parameters and commands through us. The HIL messages are never forwarded.
"""

from __future__ import annotations

from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil import AUTOPILOT_COMPONENT_ID, HIL_MESSAGE_IDS, SIM_COMPONENT_ID

TARGETED_IDS = frozenset(mid for mid, cls in mavlink2.mavlink_map.items() if "target_system" in cls.fieldnames)


class Router:
    """Who was seen where, and where each message goes.

    Args:
        system_id: ours.
        links: every link (the simulator's first); ``sim``: the simulator's.
        log: called with each forwarded frame that goes to a ground link (once per frame).
    """

    def __init__(self, system_id: int, links: list, sim, log: Callable[[bytes], None]):
        self.system_id = int(system_id)
        self.links = list(links)
        self.log = log
        self.seen: dict[tuple, object] = {(self.system_id, SIM_COMPONENT_ID): sim}
        self.forwarded = 0

    def route(self, msg, link) -> bool:
        """Note the sender, forward ``msg`` where the rules say; True when it is also for us.
        A message from ourselves (looped back) is neither."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        sysid = self.system_id
        if src == (sysid, AUTOPILOT_COMPONENT_ID):
            return False
        self.seen[src] = link
        mid = msg.get_msgId()
        tsys = getattr(msg, "target_system", 0) if mid in TARGETED_IDS else 0
        tcomp = getattr(msg, "target_component", 0) if mid in TARGETED_IDS else 0
        if not (tsys == sysid and tcomp == AUTOPILOT_COMPONENT_ID) and mid not in HIL_MESSAGE_IDS:
            self._forward(msg.get_msgbuf(), link, tsys, tcomp)
        return tsys == 0 or (tsys == sysid and tcomp in (0, AUTOPILOT_COMPONENT_ID))

    def _forward(self, buf: bytes, src_link, tsys: int, tcomp: int) -> None:
        if tsys == 0:
            targets = [lk for lk in self.links if lk is not src_link]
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
