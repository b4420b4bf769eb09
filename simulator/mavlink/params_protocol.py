"""The MAVLink parameter protocol on the simulator's SIM_* table (component 25).

``PARAM_REQUEST_LIST``, ``PARAM_REQUEST_READ`` (by name, or by index when param_index >= 0),
``PARAM_SET``; every answer is a ``PARAM_VALUE`` (REAL32, param_count and param_index from the
table). A rejected set echoes the unchanged value and sends a STATUSTEXT with the reason.
Accepted: target (our system, 25), or broadcast (0 = any system, component 0); a broadcast read
or set of a name that is not ours is ignored silently (it is for another component). With a
pair secret a set from anyone but the HIL peer is refused (the link's ``refuse_change``). At
most :data:`PARAM_LISTS_PER_S` lists are sent per second of wall time (one request answers
len(params) datagrams): a flood of requests cannot take the loop's time.
"""

from __future__ import annotations

from typing import Any

from simulator.mavlink.ports import Address, LinkPort, SessionPort
from sitl_common.param_messages import param_lookup, param_name, param_value_fields
from sitl_common.params import ParamError
from sitl_common.token_bucket import TokenBucket

PARAM_LISTS_PER_S, PARAM_LISTS_BURST = 2.0, 4.0


class SimParamProtocol:
    """The protocol over ``session.params`` / ``session.set_param``, answering through ``link``.
    ``stats`` (shared with the link) counts ``lists_refused``."""

    def __init__(self, session: SessionPort, link: LinkPort, stats: dict[str, int]):
        self.session = session
        self.link = link
        self.stats = stats
        self.lists = TokenBucket(PARAM_LISTS_PER_S, PARAM_LISTS_BURST)

    def _send(self, index: int, addr: Address) -> None:
        fields = param_value_fields(self.session.params, index, ints_bytewise=False)  # SIM_* go as REAL32
        self.link.reply_msg(self.link.mav.param_value_encode(*fields), addr)

    def on_list(self, msg: Any, addr: Address, now_s: float) -> None:
        if not self.link.targets_us(msg.target_system, msg.target_component):
            return
        if not self.lists.allows(now_s):
            self.stats["lists_refused"] += 1  # the requester asks again (QGC, MAVProxy do)
            return
        self.lists.spend()
        for i in range(len(self.session.params)):
            self._send(i, addr)

    def on_read(self, msg: Any, addr: Address) -> None:
        link = self.link
        if not link.targets_us(msg.target_system, msg.target_component):
            return
        try:
            index = param_lookup(self.session.params, msg.param_index, msg.param_id)
        except ParamError as exc:
            if msg.target_component == link.component_id:
                link.send_statustext(f"{exc}", to=addr)
            return
        self._send(index, addr)

    def on_set(self, msg: Any, addr: Address) -> None:
        link = self.link
        if not link.targets_us(msg.target_system, msg.target_component):
            return
        name = param_name(msg.param_id)
        params = self.session.params
        if name not in params:
            if msg.target_component == link.component_id:
                link.send_statustext(f"unknown parameter {name!r}", to=addr)
            return
        if link.refuse_change(f"PARAM_SET {name}", addr):
            self._send(params.index(name), addr)  # the value still in force
            return
        try:
            self.session.set_param(name, msg.param_value)
        except ParamError as exc:
            link.send_statustext(f"rejected {exc}", to=addr)
        self._send(params.index(name), addr)  # the value now in force
