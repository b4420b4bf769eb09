"""The mission protocol (MAVLink's mission microservice) for the mission the commander flies
(:mod:`autopilot.vehicle.mission`).

Upload: MISSION_COUNT, then the vehicle asks for each item with MISSION_REQUEST_INT and the
ground station answers MISSION_ITEM_INT (or the older MISSION_ITEM); a whole valid mission is
handed to the commander and answered MISSION_ACK ACCEPTED; anything wrong ends the transfer
with the MISSION_ACK error that says what (UNSUPPORTED for a command we do not fly,
UNSUPPORTED_FRAME, INVALID_PARAM5_X for a point that is not one, DENIED when the commander
refuses: flying the mission, an item too far or too low, NO_SPACE beyond
:data:`~autopilot.vehicle.mission.MAX_ITEMS`) and a STATUSTEXT with the reason. One transfer at a
time; a new MISSION_COUNT restarts it, and one silent for :data:`UPLOAD_TIMEOUT_S` (wall) is
forgotten. Download: MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT /
MISSION_REQUEST -> MISSION_ITEM_INT (the items as they were uploaded). MISSION_CLEAR_ALL,
MISSION_SET_CURRENT; MISSION_CURRENT on every change and once per wall second,
MISSION_ITEM_REACHED as items are reached. Fences and rally points (mission_type 1, 2) go through
the same transfer, each kept as its own list (decoded by :mod:`autopilot.mavlink.fence_items`,
given to the commander's geofence, :mod:`autopilot.vehicle.geofence`); MISSION_CLEAR_ALL clears
the type it names (ALL: every list). Other mission types: only an empty upload is accepted.

Items: NAV_WAYPOINT (param1 hold [s], param2 acceptance radius [m], param4 yaw [deg]),
NAV_LOITER_TIME (param1 time [s]), NAV_TAKEOFF (z: the altitude), NAV_LAND (x/y 0 or unset:
where it is), NAV_RETURN_TO_LAUNCH, DO_CHANGE_SPEED (param1 type, param2 m/s); points in the
frames of :func:`autopilot.mavlink.nav_commands.point_ned` (MISSION_ITEM_INT: lat/lon x 1e7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink import fence_items
from autopilot.mavlink.nav_commands import INT32_UNSET, point_ned
from autopilot.mavlink.service_port import HandlerLink, NodePort
from autopilot.ports import MissionPort
from autopilot.vehicle.geofence import MAX_FENCE_ITEMS, MAX_RALLY_POINTS
from autopilot.vehicle.mission import MAX_ITEMS, ItemKind, MissionItem

UPLOAD_TIMEOUT_S = 5.0
CURRENT_PERIOD_S = 1.0  # MISSION_CURRENT at least this often (wall), as PX4 streams it
_MISSION = mavlink2.MAV_MISSION_TYPE_MISSION
_FENCE = mavlink2.MAV_MISSION_TYPE_FENCE
_RALLY = mavlink2.MAV_MISSION_TYPE_RALLY
_MAX_ITEMS = {_MISSION: MAX_ITEMS, _FENCE: MAX_FENCE_ITEMS, _RALLY: MAX_RALLY_POINTS}
_NAMES = {_MISSION: "mission", _FENCE: "fence", _RALLY: "rally points"}
_KINDS = {
    mavlink2.MAV_CMD_NAV_WAYPOINT: ItemKind.WAYPOINT,
    mavlink2.MAV_CMD_NAV_LOITER_TIME: ItemKind.LOITER_TIME,
    mavlink2.MAV_CMD_NAV_TAKEOFF: ItemKind.TAKEOFF,
    mavlink2.MAV_CMD_NAV_LAND: ItemKind.LAND,
    mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH: ItemKind.RTL,
    mavlink2.MAV_CMD_DO_CHANGE_SPEED: ItemKind.SPEED,
}


@dataclass
class _Upload:
    partner: tuple
    link: object
    count: int
    wall_s: float
    items: list = field(default_factory=list)
    raw: list = field(default_factory=list)
    mission_type: int = _MISSION


def _opt(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


class MissionProtocol:
    """Args: ``host`` (:class:`~autopilot.ports.MissionPort`), ``node`` (``mav``, ``send_msg``,
    ``statustext``, ``wall_s``, ``ltp``)."""

    def __init__(self, host: MissionPort, node: NodePort):
        self.host = host
        self.node = node
        self.raw: list[tuple] = []  # the stored mission as uploaded, for the download
        self.raw_other: dict[int, list[tuple]] = {_FENCE: [], _RALLY: []}  # the fence, the rally points
        self._up: _Upload | None = None
        self._current_wall = -math.inf

    def handlers(self) -> dict:
        return {
            mavlink2.MAVLINK_MSG_ID_MISSION_COUNT: self.on_count,
            mavlink2.MAVLINK_MSG_ID_MISSION_ITEM_INT: lambda m, lk: self._on_item(m, lk, True),
            mavlink2.MAVLINK_MSG_ID_MISSION_ITEM: lambda m, lk: self._on_item(m, lk, False),
            mavlink2.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self.on_request_list,
            mavlink2.MAVLINK_MSG_ID_MISSION_REQUEST_INT: self.on_request,
            mavlink2.MAVLINK_MSG_ID_MISSION_REQUEST: self.on_request,
            mavlink2.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: self.on_clear,
            mavlink2.MAVLINK_MSG_ID_MISSION_SET_CURRENT: self.on_set_current,
            mavlink2.MAVLINK_MSG_ID_MISSION_ACK: lambda m, lk: None,  # the end of a download: nothing to do
        }

    # ------------------------------------------------------------------ helpers
    def _for_us(self, msg) -> bool:
        return msg.target_system == self.node.system_id

    def _ack(self, msg, result: int, link, mission_type: int = _MISSION, reason: str = "") -> None:
        mav = self.node.mav
        self.node.send_msg(
            mav.mission_ack_encode(msg.get_srcSystem(), msg.get_srcComponent(), result, mission_type), link
        )
        if reason:
            self.node.statustext(reason, link=link)

    def _request(self, up: _Upload, seq: int) -> None:
        self.node.send_msg(self.node.mav.mission_request_int_encode(*up.partner, seq, up.mission_type), up.link)

    def _stored(self, mission_type: int) -> list:
        """The stored items of ``mission_type`` as uploaded (empty for the types not kept)."""
        return self.raw if mission_type == _MISSION else self.raw_other.get(mission_type, [])

    # ------------------------------------------------------------------ upload
    def on_count(self, msg, link: HandlerLink) -> None:
        if not self._for_us(msg):
            return
        n = int(msg.count)
        mt = msg.mission_type
        if mt not in _MAX_ITEMS:
            ok = n == 0
            result = mavlink2.MAV_MISSION_ACCEPTED if ok else mavlink2.MAV_MISSION_UNSUPPORTED
            self._ack(msg, result, link, mt, "" if ok else f"mission type {mt} unsupported")
            return
        if n > _MAX_ITEMS[mt]:
            self._ack(
                msg, mavlink2.MAV_MISSION_NO_SPACE, link, mt, f"{_NAMES[mt]} of {n} items: at most {_MAX_ITEMS[mt]}"
            )
            return
        if n == 0:
            self._finish(msg, link, [], [], mt)
            return
        self._up = _Upload((msg.get_srcSystem(), msg.get_srcComponent()), link, n, self.node.wall_s(), mission_type=mt)
        self._request(self._up, 0)

    def _on_item(self, msg, link, scaled: bool) -> None:
        up = self._up
        if up is None or not self._for_us(msg) or (msg.get_srcSystem(), msg.get_srcComponent()) != up.partner:
            return
        if msg.mission_type != up.mission_type:
            return
        wall = self.node.wall_s()
        if wall - up.wall_s > UPLOAD_TIMEOUT_S:
            self._up = None
            return
        up.wall_s = wall
        if msg.seq != len(up.items):
            self._request(up, len(up.items))  # a repeat or a gap: ask again for the one we need
            return
        item = self._decode_any(msg, scaled, up.mission_type)
        if fence_items.is_refusal(item):
            self._up = None
            self._ack(msg, item[0], link, up.mission_type, reason=item[1])
            return
        up.items.append(item)
        up.raw.append(self._raw(msg, scaled))
        if len(up.items) < up.count:
            self._request(up, len(up.items))
            return
        self._up = None
        self._finish(msg, link, up.items, up.raw, up.mission_type)

    def _decode_any(self, msg, scaled: bool, mission_type: int):
        if mission_type == _MISSION:
            return self._decode(msg, scaled)
        home_down = float(self.host.home_ned_m[2])
        decode = fence_items.decode_fence_item if mission_type == _FENCE else fence_items.decode_rally_point
        return decode(msg, scaled, self.node.ltp, home_down)

    def _finish(self, msg, link, items: list, raw: list, mission_type: int = _MISSION) -> None:
        h = self.host
        setter = {_MISSION: h.set_mission, _FENCE: h.set_fence, _RALLY: h.set_rally}[mission_type]
        d = setter(items)
        if d.accepted:
            if mission_type == _MISSION:
                self.raw = raw
            else:
                self.raw_other[mission_type] = raw
            self._ack(msg, mavlink2.MAV_MISSION_ACCEPTED, link, mission_type)
            if items:
                self.node.statustext(f"{_NAMES[mission_type]}: {len(items)} items", mavlink2.MAV_SEVERITY_INFO, link)
        else:
            self._ack(msg, mavlink2.MAV_MISSION_DENIED, link, mission_type, reason=d.reason)

    @staticmethod
    def _raw(msg, scaled: bool) -> tuple:
        x, y = msg.x, msg.y
        if not scaled:  # MISSION_ITEM: degrees or metres as floats; stored as MISSION_ITEM_INT has them
            k = 1e4 if msg.frame == mavlink2.MAV_FRAME_LOCAL_NED else 1e7
            x = int(round(x * k)) if math.isfinite(x) and abs(x * k) < 2**31 else INT32_UNSET
            y = int(round(y * k)) if math.isfinite(y) and abs(y * k) < 2**31 else INT32_UNSET
        return (msg.frame, msg.command, msg.autocontinue, msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)

    def _decode(self, msg, scaled: bool):
        """The :class:`MissionItem` of one MISSION_ITEM(_INT), or (MAV_MISSION_RESULT, reason)."""
        seq = msg.seq
        kind = _KINDS.get(msg.command)
        if kind is None:
            return mavlink2.MAV_MISSION_UNSUPPORTED, f"mission item {seq}: command {msg.command} unsupported"
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if any(math.isinf(v) for v in p) or math.isinf(msg.z):
            return mavlink2.MAV_MISSION_INVALID, f"mission item {seq}: a parameter is infinite"
        if kind is ItemKind.RTL:
            return MissionItem(kind)
        if kind is ItemKind.SPEED:
            return MissionItem(kind, speed_type=_opt(p[0]), speed_m_s=_opt(p[1]))
        x, y = msg.x, msg.y
        if scaled:
            unset = (
                x == INT32_UNSET
                or y == INT32_UNSET
                or (x == 0 and y == 0 and kind in (ItemKind.TAKEOFF, ItemKind.LAND))
            )
        else:
            unset = not (math.isfinite(x) and math.isfinite(y)) or (
                x == 0 and y == 0 and kind in (ItemKind.TAKEOFF, ItemKind.LAND)
            )
        home_down = float(self.host.home_ned_m[2])
        point = point_ned(
            msg.frame, scaled, None if unset else x, None if unset else y, _opt(msg.z), self.node.ltp, home_down
        )
        if isinstance(point, str):
            code = (
                mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
                if point.startswith("frame")
                else mavlink2.MAV_MISSION_INVALID_PARAM5_X
            )
            return code, f"mission item {seq}: {point}"
        hold = (_opt(p[0]) or 0.0) if kind in (ItemKind.WAYPOINT, ItemKind.LOITER_TIME) else 0.0
        radius = (_opt(p[1]) or 0.0) if kind is ItemKind.WAYPOINT else 0.0
        yaw_deg = _opt(p[3]) if kind is not ItemKind.LOITER_TIME else None
        return MissionItem(kind, tuple(point), hold, None if yaw_deg is None else math.radians(yaw_deg), radius)

    # ------------------------------------------------------------------ download, clear, current
    def on_request_list(self, msg, link: HandlerLink) -> None:
        if not self._for_us(msg):
            return
        n = len(self._stored(msg.mission_type))
        mav = self.node.mav
        self.node.send_msg(
            mav.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(), n, msg.mission_type), link
        )

    def on_request(self, msg, link: HandlerLink) -> None:
        if not self._for_us(msg):
            return
        stored = self._stored(msg.mission_type)
        if not 0 <= msg.seq < len(stored):
            self._ack(msg, mavlink2.MAV_MISSION_INVALID_SEQUENCE, link, msg.mission_type)
            return
        frame, command, auto, p1, p2, p3, p4, x, y, z = stored[msg.seq]
        current = int(msg.seq == self.host.mission_current and msg.mission_type == _MISSION)
        mav = self.node.mav
        self.node.send_msg(
            mav.mission_item_int_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), msg.seq, frame, command, current, auto,
                p1, p2, p3, p4, x, y, z, msg.mission_type,
            ),
            link,
        )  # fmt: skip

    def on_clear(self, msg, link: HandlerLink) -> None:
        if not self._for_us(msg):
            return
        mt = msg.mission_type
        cmd = self.host
        if mt in (_MISSION, mavlink2.MAV_MISSION_TYPE_ALL):
            cmd.clear_mission()
            self.raw = []
        if mt in (_FENCE, mavlink2.MAV_MISSION_TYPE_ALL):
            cmd.set_fence([])
            self.raw_other[_FENCE] = []
        if mt in (_RALLY, mavlink2.MAV_MISSION_TYPE_ALL):
            cmd.set_rally([])
            self.raw_other[_RALLY] = []
        self._ack(msg, mavlink2.MAV_MISSION_ACCEPTED, link, msg.mission_type)

    def on_set_current(self, msg, link: HandlerLink) -> None:
        if not self._for_us(msg):
            return
        d = self.host.set_mission_current(int(msg.seq))
        if d.reason:
            self.node.statustext(d.reason, link=link)

    def flush(self) -> None:
        """MISSION_CURRENT / MISSION_ITEM_REACHED for what the commander did, to every ground
        link; MISSION_CURRENT also once per wall second."""
        h = self.host
        events = h.pop_mission_events()
        mav = self.node.mav
        total = h.mission_size
        send_current = False
        for kind, seq in events:
            if kind == "reached":
                self.node.send_msg(mav.mission_item_reached_encode(seq))
            else:
                send_current = True
        wall = self.node.wall_s()
        if send_current or wall - self._current_wall >= CURRENT_PERIOD_S:
            self._current_wall = wall
            self.node.send_msg(mav.mission_current_encode(min(h.mission_current, 0xFFFF), total))
