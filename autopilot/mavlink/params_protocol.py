"""The MAVLink parameter protocol on the autopilot's parameters (component 1).

PARAM_REQUEST_LIST (answered in bursts of :data:`PARAM_BURST` per poll, so a list request never
stalls the loop), PARAM_REQUEST_READ (by name, or by index when param_index >= 0), PARAM_SET.
Integer parameters travel bytewise as PX4's (``sitl_common.px4``). A rejected set echoes the
unchanged value to the sender with a STATUSTEXT naming the reason of the most likely reading of
the value (bytewise for an integer type); an accepted one goes to every ground link.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil import AUTOPILOT_COMPONENT_ID
from sitl_common.params import ParamError
from sitl_common.px4 import encode_param_value, param_set_candidates

PARAM_BURST = 20  # PARAM_VALUEs per poll while a list is being sent


class ParamProtocol:
    """Args: ``host`` (``params``, ``set_param``), ``node`` (``mav``, ``send_msg``, ``statustext``)."""

    def __init__(self, host, node):
        self.host = host
        self.node = node
        self._queue: list = []  # (link, index)

    def value_msg(self, index: int):
        params = self.host.params
        name = params.name_at(index)
        is_int = params.spec(name).type == "int"
        return self.node.mav.param_value_encode(
            name.encode("ascii"),
            encode_param_value(params[name], is_int),
            mavlink2.MAV_PARAM_TYPE_INT32 if is_int else mavlink2.MAV_PARAM_TYPE_REAL32,
            len(params),
            index,
        )

    def on_list(self, msg, link) -> None:
        if msg.target_system not in (0, self.node.system_id):
            return
        self._queue = [q for q in self._queue if q[0] is not link]
        self._queue.extend((link, i) for i in range(len(self.host.params)))
        self.burst()

    def burst(self) -> None:
        for _ in range(min(PARAM_BURST, len(self._queue))):
            link, i = self._queue.pop(0)
            self.node.send_msg(self.value_msg(i), link)

    def _lookup(self, msg) -> int | None:
        params = self.host.params
        try:
            if getattr(msg, "param_index", -1) >= 0:
                params.name_at(msg.param_index)
                return int(msg.param_index)
            return params.index(msg.param_id)
        except ParamError:
            return None

    def on_read(self, msg, link) -> None:
        i = self._lookup(msg)
        if i is None:
            if msg.target_component == AUTOPILOT_COMPONENT_ID:
                self.node.statustext(f"unknown parameter {msg.param_id!r} / index {msg.param_index}", link=link)
            return
        self.node.send_msg(self.value_msg(i), link)

    def on_set(self, msg, link) -> None:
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
