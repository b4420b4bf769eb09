"""The MAVLink parameter protocol on the autopilot's parameters (component 1).

PARAM_REQUEST_LIST is answered by a cursor (who asked, the next index), never by a copy of the
list: :meth:`ParamProtocol.burst` (wall-clock housekeeping) sends at most :data:`PARAM_BURST`
PARAM_VALUEs per call over all cursors in turn, so any number of requests costs the loop the
same. At most :data:`LISTS_PER_LINK` lists are in flight per link; a sender (address) may start
one at most once per :data:`LIST_REPEAT_S` of wall time (a repeat within it is ignored, the one
in flight goes on); a request on a full link takes the slot of a list sent to a non-peer when
it comes from a ground-station peer, else it is refused with a STATUSTEXT (clients ask again).
PARAM_REQUEST_READ (by name, or by index when param_index >= 0), PARAM_SET.
Integer parameters travel bytewise as PX4's (``sitl_common.px4``). A rejected set echoes the
unchanged value to the sender with a STATUSTEXT naming the reason of the most likely reading of
the value (bytewise for an integer type); an accepted one goes to every ground link.
"""

from __future__ import annotations

from collections import OrderedDict

from autopilot.mavlink.service_port import HandlerLink, NodePort
from autopilot.ports import ParameterPort
from sitl_common.hil import AUTOPILOT_COMPONENT_ID
from sitl_common.param_messages import param_lookup, param_value_fields
from sitl_common.params import ParamError
from sitl_common.px4 import param_set_candidates

PARAM_BURST = 20  # PARAM_VALUEs per burst() over every list in flight
LISTS_PER_LINK = 2  # parameter lists in flight per link
LIST_REPEAT_S = 1.0  # a sender starts a list at most once per this wall time [s]
MAX_LIST_SENDERS = 64  # senders whose last list start is remembered


class _Cursor:
    """A list in flight: where it goes (``link``: a reply view or a link) and the next index."""

    __slots__ = ("link", "key", "next_index")

    def __init__(self, link, key):
        self.link = link
        self.key = key
        self.next_index = 0


class ParamProtocol:
    """Args: ``host`` (``params``, ``set_param``), ``node`` (``mav``, ``send_msg``, ``statustext``)."""

    def __init__(self, host: ParameterPort, node: NodePort):
        self.host = host
        self.node = node
        self._cursors: list[_Cursor] = []
        self._started: OrderedDict[tuple, float] = OrderedDict()  # sender key -> wall time [s]
        self.stats = {"lists_started": 0, "lists_refused": 0, "lists_repeated": 0}

    def value_msg(self, index: int):
        return self.node.mav.param_value_encode(*param_value_fields(self.host.params, index))

    @staticmethod
    def _key(link: HandlerLink) -> tuple:
        """(the link, the sender's address): a reply view names both, a plain link itself."""
        return (id(link.via), link.addr)

    def on_list(self, msg, link: HandlerLink) -> None:
        if msg.target_system not in (0, self.node.system_id):
            return
        key = self._key(link)
        now = self.node.wall_s()
        last = self._started.get(key)
        if last is not None and now - last < LIST_REPEAT_S:
            self.stats["lists_repeated"] += 1  # the list in flight (or just sent) answers it
            return
        base = key[0]
        on_link = [c for c in self._cursors if c.key[0] == base]
        mine = next((c for c in on_link if c.key == key), None)
        if mine is not None:
            mine.next_index = 0  # asked again: from the start, still one list
        else:
            if len(on_link) >= LISTS_PER_LINK:
                victim = None
                if link.is_peer:
                    victim = next((c for c in on_link if not c.link.is_peer), None)
                if victim is None:
                    self.stats["lists_refused"] += 1
                    self.node.statustext("parameter lists busy on this link: ask again", link=link)
                    return
                self._cursors.remove(victim)
                self.stats["lists_refused"] += 1
            self._cursors.append(_Cursor(link, key))
        self.stats["lists_started"] += 1
        self._started[key] = now
        self._started.move_to_end(key)
        while len(self._started) > MAX_LIST_SENDERS:
            self._started.popitem(last=False)

    @property
    def lists_in_flight(self) -> int:
        return len(self._cursors)

    def burst(self) -> None:
        """At most PARAM_BURST PARAM_VALUEs, one per list in flight in turn."""
        n = len(self.host.params)
        sent = 0
        while self._cursors and sent < PARAM_BURST:
            for cursor in list(self._cursors):
                if sent >= PARAM_BURST:
                    break
                self.node.send_msg(self.value_msg(cursor.next_index), cursor.link)
                sent += 1
                cursor.next_index += 1
                if cursor.next_index >= n:
                    self._cursors.remove(cursor)

    def _lookup(self, msg) -> int | None:
        try:
            return param_lookup(self.host.params, getattr(msg, "param_index", -1), msg.param_id)
        except ParamError:
            return None

    def on_read(self, msg, link: HandlerLink) -> None:
        i = self._lookup(msg)
        if i is None:
            if msg.target_component == AUTOPILOT_COMPONENT_ID:
                self.node.statustext(f"unknown parameter {msg.param_id!r} / index {msg.param_index}", link=link)
            return
        self.node.send_msg(self.value_msg(i), link)

    def on_set(self, msg, link: HandlerLink) -> None:
        params = self.host.params
        name = msg.param_id
        try:
            index = params.index(name)
        except ParamError:
            if msg.target_component == AUTOPILOT_COMPONENT_ID:
                self.node.statustext(f"unknown parameter {name!r}", link=link)
            return
        first_reason = None
        for candidate in param_set_candidates(msg.param_value, msg.param_type):
            reason = self.host.set_param(name, candidate)
            if reason is None:
                self.node.send_msg(self.value_msg(index))  # every ground link sees the change
                return
            first_reason = first_reason or reason
        self.node.statustext(f"param {name} rejected: {first_reason}"[:150], link=link)
        self.node.send_msg(self.value_msg(index), link)
