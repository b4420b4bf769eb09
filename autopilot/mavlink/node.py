"""The autopilot's MAVLink node: its links, and the services that answer on them.

Identity: system S (1 unless ``--sysid``), component 1, HEARTBEAT type QUADROTOR, autopilot PX4
(so clients decode PX4's custom_mode: :mod:`autopilot.mavlink.modes`).

Links (:mod:`autopilot.mavlink.transport`):
- ``sim``: to the simulator's port from an ephemeral local port, a connected UDP socket (the
  kernel drops every other sender's datagrams), pinned: it takes datagrams only from the address
  it was started with (its default peer) and frames only from (our system, component 25), and
  sends only there; other datagrams and frames are counted (``stats['sim_strangers']``) and
  dropped unparsed, and nothing is ever sent back to them. The simulator learns our address
  from our packets, so the 1 Hz HEARTBEAT goes here too (also while it is absent). With the
  pair secret (``hil_auth``, :mod:`sitl_common.hil_auth`) that HEARTBEAT is signed with it
  (the simulator adopts no one else) and only correctly signed, fresh frames of the simulator
  are taken (the rest counted in ``hil_auth.stats`` and dropped).
- ``gcs``: local gcs_local_port, default destination gcs_port (QGC, MAVProxy).
- ``api``: local api_local_port, default destination api_port (MAVSDK).
The two ground links are :class:`~autopilot.mavlink.ground_link.GroundLink`: telemetry to
the default destination and to each ground-station peer (an address that heartbeats to the
link), replies to the sender that asked, MAVLink 2 signing when a key is set
(:mod:`~autopilot.mavlink.signing`), at most ``max_n`` frames per link per poll.

Services: the HIL adapter (:mod:`~autopilot.mavlink.hil`), routing (:mod:`~autopilot.mavlink.router`),
telemetry (:mod:`~autopilot.mavlink.telemetry`), parameters (:mod:`~autopilot.mavlink.params_protocol`),
commands (:mod:`~autopilot.mavlink.commands`), PING/TIMESYNC/FTP
(:mod:`~autopilot.mavlink.microservices`), missions (:mod:`~autopilot.mavlink.mission_protocol`),
the ``.tlog`` (:mod:`~autopilot.mavlink.tlog`).

HIL hot path: ODOMETRY / HIL_SENSOR are decoded and HIL_ACTUATOR_CONTROLS packed by
:mod:`sitl_common.hil_codec` (struct; frames byte-identical to pymavlink's); one simulator
datagram may hold several whole frames; broadcast frames from the simulator (its heartbeat,
truth, texts) are forwarded undecoded (after a CRC check: a bad one is dropped and counted),
together, with one tlog record each. A datagram that is
not only whole unsigned MAVLink 2 frames goes to pymavlink. Everything on the ground links is
pymavlink. Every datagram is parsed on its own; malformed input is counted and never raises; at
most ``max_n`` datagrams per poll on the simulator link. On the sim link the work per poll is
also bounded by frames: at most ``MAX_SIM_MESSAGES_PER_POLL`` frames of the simulator's datagrams
(the rest of a datagram beyond it is dropped unparsed, ``stats['sim_over_budget']``) and at most
``MAX_SIM_STRANGERS_PER_POLL`` strangers' datagrams skipped.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink import modes, standard_modes, telemetry
from autopilot.mavlink.battery import MSGID_BATTERY_STATUS, report_of
from autopilot.mavlink.commands import Commands
from autopilot.mavlink.failure_relay import FailureRelay
from autopilot.mavlink.ground_link import GroundLink, ground_links, security_stats
from autopilot.mavlink.hil import HilDecoder
from autopilot.mavlink.manual_control import ManualControl
from autopilot.mavlink.microservices import Microservices
from autopilot.mavlink.mission_protocol import MissionProtocol
from autopilot.mavlink.params_protocol import ParamProtocol
from autopilot.mavlink.router import TARGETED_IDS, Router
from autopilot.mavlink.signing import GroundSigning
from autopilot.mavlink.tlog import TlogWriter
from autopilot.mavlink.transport import Link
from autopilot.ports import AutopilotPort
from sitl_common import failures as F
from sitl_common.datagram import DatagramParser
from sitl_common.error_log import ErrorLog
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane
from sitl_common.hil import (
    AUTOPILOT_COMPONENT_ID,
    DEFAULT_SYSTEM_ID,
    HIL_MESSAGE_IDS,
    MSGID_HIL_SENSOR,
    MSGID_ODOMETRY,
    SIM_COMPONENT_ID,
    codecs,
)
from sitl_common.hil_auth import HilAuth
from sitl_common.hil_codec import split_frames
from sitl_common.signing import frame_crc_ok
from sitl_common.statustext import StatusTextChunker

MSGID_HIL_GPS = mavlink2.MAVLINK_MSG_ID_HIL_GPS
MAX_DATAGRAMS = 32
MAX_SIM_MESSAGES_PER_POLL = 64  # frames of the simulator per read_sim(): an exchange has two, truth six
MAX_SIM_STRANGERS_PER_POLL = 64  # strangers' datagrams skipped per read_sim() looking for the simulator's
GROUND_FRAMES_PER_POLL = 16  # MAVLink frames (not datagrams) per ground link per poll
STATUSTEXT_REPEAT_S = 1.0  # the same text at most once per this wall time
TELEMETRY_DATAGRAM_BYTES = 1400  # telemetry frames per datagram up to this (below a 1500-byte MTU)
HEARTBEAT_FLOOR_S = 1.0


class AutopilotNode:
    """Everything MAVLink of the autopilot (module docstring).

    Args:
        host: the autopilot (:class:`autopilot.core.Autopilot`) through its ports
            (:class:`autopilot.ports.AutopilotPort`); the services get the ports they need.
        sim: the simulator link; gcs_links: the ground-side links (gcs, api).
        unix_us: wall clock for tlog stamps [us since the epoch]; wall_s: monotonic wall clock [s]
            (both injected by the loop, the only clock reader).
        home: (lat [deg], lon [deg], alt AMSL [m]) of the local NED origin.
        tlog: a :class:`TlogWriter` or None.
        system_id: our MAVLink system (the simulator must use the same).
        signing: the ground links' :class:`GroundSigning` (``--signing-key``); None: no signing.
        hil_auth: the HIL pair's :class:`~sitl_common.hil_auth.HilAuth` (``--hil-key``); None:
            the simulator link is pinned by address only.
    """

    def __init__(
        self,
        host: AutopilotPort,
        sim: Link,
        gcs_links: list,
        unix_us: Callable[[], int],
        wall_s: Callable[[], float],
        home=DEFAULT_HOME,
        tlog: TlogWriter | None = None,
        instance: int = 0,
        system_id: int = DEFAULT_SYSTEM_ID,
        signing: GroundSigning | None = None,
        hil_auth: HilAuth | None = None,
    ):
        if not 1 <= int(system_id) <= 255:
            raise ValueError(f"system id must be in 1..255, got {system_id}")
        self.system_id = int(system_id)
        self.host = host
        self.sim = sim
        self.hil_auth = hil_auth
        self.signing = GroundSigning(None, unix_us) if signing is None else signing
        self.gcs_links = ground_links(
            gcs_links, self.signing, self.system_id, self._announce, lambda: self.host.armed,
            telemetry.Streams, telemetry.FLOOR_PERIODS * float(host.period_s),
        )  # fmt: skip
        self.links = [sim] + self.gcs_links
        self.unix_us = unix_us
        self.wall_s = wall_s
        self.ltp = LocalTangentPlane.at(home)
        self.tlog = tlog
        self.instance = int(instance)
        self.mav = mavlink2.MAVLink(None, srcSystem=self.system_id, srcComponent=AUTOPILOT_COMPONENT_ID)
        self.stats = {
            "dropped": 0, "handler_errors": 0, "hil_sensor": 0, "statustext": 0, "sim_strangers": 0,
            "sim_over_budget": 0,
        }  # fmt: skip
        self.sim_address = tuple(sim.default_peer)  # pinned: the simulator we were started with
        self._sim_parser = DatagramParser(self.system_id, AUTOPILOT_COMPONENT_ID)
        self.router = Router(self.system_id, self.links, sim, self._log)
        self.encoder = telemetry.Encoder(self.mav)
        self.hil = HilDecoder(home)
        hil = codecs(self.system_id, AUTOPILOT_COMPONENT_ID)
        self._c_actuators = hil["HIL_ACTUATOR_CONTROLS"]
        self._c_odom, self._c_sensor = hil["ODOMETRY"], hil["HIL_SENSOR"]  # decode only
        self.params_protocol = ParamProtocol(host, self)
        self.commands = Commands(host, self)
        self.failure_relay = FailureRelay(host, self)  # MAV_CMD_INJECT_FAILURE -> the simulator
        self.commands.relays[F.MAV_CMD_INJECT_FAILURE] = self.failure_relay.on_command
        services = Microservices(host, self)
        self.mission = MissionProtocol(host, self)
        self._handlers = {
            mavlink2.MAVLINK_MSG_ID_HEARTBEAT: self.commands.on_heartbeat,
            mavlink2.MAVLINK_MSG_ID_COMMAND_LONG: self.commands.on_command,
            mavlink2.MAVLINK_MSG_ID_COMMAND_INT: self.commands.on_command,
            mavlink2.MAVLINK_MSG_ID_SET_MODE: self.commands.on_set_mode,
            mavlink2.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self.commands.on_setpoint,
            mavlink2.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: self.commands.on_attitude_target,
            mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self.params_protocol.on_list,
            mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self.params_protocol.on_read,
            mavlink2.MAVLINK_MSG_ID_PARAM_SET: self.params_protocol.on_set,
            MSGID_BATTERY_STATUS: self.on_battery,
            mavlink2.MAVLINK_MSG_ID_COMMAND_ACK: self.failure_relay.on_ack,
            **services.handlers(),
            **ManualControl(host, self).handlers(),
            **self.mission.handlers(),
        }
        self.errors = ErrorLog("sitl-autopilot")
        self._text_sent: dict[str, float] = {}
        self._texts = StatusTextChunker()
        self._heartbeat_version = -1
        self._last_hb_wall = -math.inf

    @property
    def dropped(self) -> int:
        """Malformed datagrams, strangers' datagrams on the sim link and rejected HIL states
        (not finite, without pose, out-of-range time), on every link."""
        st, hs = self.stats, self.host.stats
        return (
            st["dropped"] + st["sim_strangers"] + st["sim_over_budget"] + self._sim_parser.dropped
            + self.hil.dropped + self.hil.no_pose + self.hil.gps_dropped
            + hs.get("time_past", 0) + hs.get("time_future", 0)
            + sum(lk.dropped for lk in self.links) + sum(lk.over_budget for lk in self.gcs_links)
            + (0 if self.hil_auth is None else self.hil_auth.rejected)
        )  # fmt: skip

    # ------------------------------------------------------------------ packing / sending
    def _pack(self, msg) -> bytes:
        return self.encoder.message(msg)

    def _log(self, buf: bytes) -> None:
        if self.tlog is not None:
            self.tlog.write(self.unix_us(), buf)

    def _send_batch(self, bufs: list, links=None) -> None:
        """Whole frames to every ground link (or ``links``), as few datagrams as fit
        TELEMETRY_DATAGRAM_BYTES (signing adds 13 bytes per frame: a 1500-byte MTU still holds)."""
        chunk: list[bytes] = []
        size = 0
        for buf in bufs:
            if chunk and size + len(buf) > TELEMETRY_DATAGRAM_BYTES:
                self._send_joined(chunk, links)
                chunk, size = [], 0
            chunk.append(buf)
            size += len(buf)
        if chunk:
            self._send_joined(chunk, links)

    def _send_joined(self, chunk: list, links=None) -> None:
        data = chunk[0] if len(chunk) == 1 else b"".join(chunk)
        for link in self.gcs_links if links is None else links:
            link.send(data)

    def send_msg(self, msg, link: Link | None = None) -> None:
        """A pymavlink message to ``link``, or to every ground link; logged when it goes to a ground link."""
        self.send_frame(self._pack(msg), link)

    def send_frame(self, buf: bytes, link: Link | None = None) -> None:
        """A packed frame to ``link``, or to every ground link; logged when it goes to a ground link."""
        if link is not None and not link.gcs_side:
            link.send(buf)
            return
        for lk in self.gcs_links if link is None else (link,):
            lk.send(buf)
        self._log(buf)

    def statustext(
        self, text: str, severity: int = mavlink2.MAV_SEVERITY_WARNING, link: Link | None = None, throttle: bool = True
    ) -> None:
        """STATUSTEXT (chunked by 50 characters) to the ground links. With ``throttle`` (rejection
        reasons, which a bad stream repeats at its rate) the same text goes out at most once per
        STATUSTEXT_REPEAT_S of wall time; state changes are never throttled."""
        if throttle:
            now = self.wall_s()
            last = self._text_sent.get(text)
            if last is not None and now - last < STATUSTEXT_REPEAT_S:
                return
            if len(self._text_sent) > 256:
                self._text_sent.clear()
            self._text_sent[text] = now
        self.stats["statustext"] += 1
        for chunk, tid, seq in self._texts.chunks(text):
            self.send_msg(self.mav.statustext_encode(severity, chunk, tid, seq), link)

    def _announce(self, text: str, severity: int, link=None) -> None:
        """The ground links' notices (peers, signing): never throttled by text (they rate-limit
        themselves)."""
        self.statustext(text, severity, link=link, throttle=False)

    # ------------------------------------------------------------------ HIL (hot path)
    def read_sim(self, max_n: int = MAX_DATAGRAMS) -> list:
        """Handle pending simulator datagrams (at most ``max_n`` of them and
        MAX_SIM_MESSAGES_PER_POLL frames); returns [(time_usec, VehicleState | None, specific
        force | None)], one per HIL_SENSOR (:meth:`HilDecoder.sensor`)."""
        out: list = []
        sim = self.sim
        pinned = self.sim_address
        budget = MAX_SIM_MESSAGES_PER_POLL
        n = strangers = 0
        while n < max_n and budget > 0:
            got = sim.recv(1)  # one at a time: the budget decides whether to read another
            if not got:
                break
            data, addr = got[0]
            if addr != pinned:  # not the simulator we were started with: drop it unread
                strangers += 1
                if strangers >= MAX_SIM_STRANGERS_PER_POLL:
                    break
                continue
            n += 1
            if self.hil_auth is not None:
                data = self.hil_auth.open(data)  # only the simulator's signed, fresh frames, unsigned again
                if not data:  # (throttled: the same text at most once per STATUSTEXT_REPEAT_S)
                    self.statustext("HIL: simulator frames not signed with our key")
                    continue
            budget -= self._sim_datagram(data, out, budget)
        if strangers:
            self.stats["sim_strangers"] += strangers
        return out

    def _sim_datagram(self, data: bytes, out: list, budget: int) -> int:
        """One datagram of the simulator, at most ``budget`` frames of it; returns the frames
        looked at."""
        # Whole unsigned MAVLink 2 frames (the simulator's way: one exchange's state, or one
        # instant's truth, per datagram): the HIL state is decoded by the struct codec, other
        # ids are peeked at so that what we do not need is never decoded.
        frames = split_frames(data, budget)
        if frames is None:
            return self._read_sim_slow(data, out, budget)
        hil = self.hil
        stats = self.stats
        n = len(data)
        if frames[-1][2] != n:  # frames beyond the budget: dropped unparsed
            stats["sim_over_budget"] += 1
        single = len(frames) == 1 and frames[0][2] == n
        sys_id = self.system_id
        forward = None
        for mid, start, end in frames:
            if data[start + 5] != sys_id or data[start + 6] != SIM_COMPONENT_ID:
                stats["sim_strangers"] += 1  # from the simulator's address but not the simulator
                continue
            if mid == MSGID_HIL_SENSOR or mid == MSGID_ODOMETRY:
                frame = data if single else data[start:end]
                values = (self._c_sensor if mid == MSGID_HIL_SENSOR else self._c_odom).unpack(frame)
                if values is None:  # bad CRC
                    stats["dropped"] += 1
                    continue
                if mid == MSGID_ODOMETRY:
                    hil.odometry(values)
                    if self.host.estimating:  # EST_TYPE 1: the truth, for log_to_runlog
                        self._log(frame)
                else:
                    stats["hil_sensor"] += 1
                    out.append(hil.sensor(values))
            elif mid == MSGID_HIL_GPS:  # for the estimator (EST_TYPE 1 only): checked by the HIL adapter
                if self.host.estimating:
                    for msg in self._sim_parser.parse(data if single else data[start:end]):
                        hil.gps(msg)
            elif mid in HIL_MESSAGE_IDS:
                continue
            elif mid == MSGID_BATTERY_STATUS:  # a few per simulated second: reported as ours, not forwarded
                for msg in self._sim_parser.parse(data if single else data[start:end]):
                    self.on_battery(msg, self.sim)
            elif mid not in TARGETED_IDS:  # broadcast to the ground links, undecoded
                frame = data if single else data[start:end]
                if not frame_crc_ok(frame):
                    stats["dropped"] += 1
                    continue
                if forward is None:
                    forward = []
                forward.append(frame)
            else:
                for msg in self._sim_parser.parse(data if single else data[start:end]):
                    self._dispatch(msg, self.sim)
        if forward:
            self.router.forwarded += len(forward)
            for frame in forward:
                self._log(frame)  # one tlog record per message
            self._send_joined(forward)
        return len(frames)

    def _read_sim_slow(self, data: bytes, out: list, budget: int = MAX_SIM_MESSAGES_PER_POLL) -> int:
        """A datagram that is not only whole unsigned MAVLink 2 frames: pymavlink's parser, at
        most ``budget`` frames; returns the frames looked at."""
        msgs, used, cut = self._sim_parser.parse_bounded(data, max(1, budget))
        self.stats["sim_over_budget"] += cut
        sys_id = self.system_id
        for msg in msgs:
            if msg.get_srcSystem() != sys_id or msg.get_srcComponent() != SIM_COMPONENT_ID:
                self.stats["sim_strangers"] += 1
                continue
            mid = msg.get_msgId()
            if mid == MSGID_ODOMETRY:
                self.hil.odometry(self._c_odom.values_of(msg))
            elif mid == MSGID_HIL_SENSOR:
                self.stats["hil_sensor"] += 1
                out.append(self.hil.sensor(self._c_sensor.values_of(msg)))
            elif mid == MSGID_HIL_GPS:
                if self.host.estimating:
                    self.hil.gps(msg)
            elif mid not in HIL_MESSAGE_IDS:
                self._dispatch(msg, self.sim)
        return used

    def on_battery(self, msg, link) -> None:
        """The simulator's BATTERY_STATUS (battery 0; from anyone else: ignored) to the core."""
        if link is self.sim and msg.id == 0:
            try:
                self.host.on_battery(report_of(msg), self.wall_s())
            except Exception as exc:  # as any handler's (the fast path calls it outside _dispatch)
                self.handler_error(msg.get_type(), exc)

    def send_actuators(self, time_usec: int, controls, flags: int) -> None:
        """The one HIL_ACTUATOR_CONTROLS answering the HIL_SENSOR of ``time_usec``."""
        mav = self.mav
        seq = mav.seq
        mav.seq = (seq + 1) & 0xFF
        mode = modes.base_mode(self.host.armed)
        self.sim.send(self._c_actuators.pack(seq, time_usec, flags, *controls, mode))

    # ------------------------------------------------------------------ ground side
    def poll_gcs(self, max_n: int = GROUND_FRAMES_PER_POLL, links=None) -> int:
        """Read and handle at most ``max_n`` MAVLink frames per ground link (frames, not
        datagrams: a datagram's remaining frames wait for the next poll, see
        :attr:`GroundLink.pending`); returns how many valid messages were read. What a message
        may do is the link's call (:meth:`GroundLink.admit`: signing, peers); the handlers get
        a :class:`~autopilot.mavlink.ground_link.ReplyTo` of the sender."""
        count = 0
        wall = self.wall_s()
        for link in self.gcs_links if links is None else links:
            for msg, addr in link.receive(max_n, wall):
                count += 1
                reply = link.admit(msg, addr, wall)
                if reply is None:
                    continue
                self._log(msg.get_msgbuf())
                self._dispatch(msg, reply)
        return count

    def ground_pending(self) -> bool:
        """A ground link holds frames of a datagram read earlier and may read them now (poll it
        without waiting)."""
        wall = self.wall_s()
        return any(link.pending and link.ready(wall) for link in self.gcs_links)

    def _dispatch(self, msg, link: Link) -> None:
        """Route one message by the MAVLink rules and handle it when it is for us."""
        if self.router.route(msg, link):
            handler = self._handlers.get(msg.get_msgId())
            if handler is not None:
                try:
                    handler(msg, link)
                except Exception as exc:  # a handler bug must not stop the loop: count it, say a fixed text
                    self.handler_error(msg.get_type(), exc)
                    self.statustext(f"internal error on {msg.get_type()}", link=link)
        self.flush_events()

    def handler_error(self, what: str, exc: BaseException) -> None:
        """A handler's exception: counted (``stats['handler_errors']``), its traceback on stderr
        (at most once per 10 s per ``what``), never sent: the sender gets a fixed reason."""
        self.stats["handler_errors"] += 1
        self.errors.report(what, exc, self.wall_s())

    # ------------------------------------------------------------------ periodic
    def flush_events(self) -> None:
        """Commander events -> STATUSTEXT; HEARTBEAT and EXTENDED_SYS_STATE right after every
        visible change (clients wait for the mode and the landed state)."""
        h = self.host
        for level, text in h.pop_events():
            self.statustext(text, modes.MAV_SEVERITY[level], throttle=False)
        self.mission.flush()
        if h.mode_version != self._heartbeat_version:
            self.send_heartbeat()
            for mid in (mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, standard_modes.MSGID_CURRENT_MODE):
                for buf in self.build(mid) or ():
                    self.send_frame(buf)

    def request_heartbeat(self) -> None:
        """A HEARTBEAT at the next :meth:`flush_events` (REQUEST_MESSAGE 0)."""
        self._heartbeat_version = -1

    def send_heartbeat(self) -> None:
        h = self.host
        self._heartbeat_version = h.mode_version
        self._last_hb_wall = self.wall_s()
        buf = self._pack(
            self.mav.heartbeat_encode(
                mavlink2.MAV_TYPE_QUADROTOR,
                mavlink2.MAV_AUTOPILOT_PX4,
                modes.base_mode(h.armed),
                modes.px4_mode(h.flight_state, h.offboard_shown),
                modes.system_status(h.health, h.motor_lost),
            )
        )
        self.sim.send(buf if self.hil_auth is None else self.hil_auth.sign(buf))
        for link in self.gcs_links:
            link.send(buf)
        self._log(buf)

    def snapshot(self) -> telemetry.Snapshot:
        h = self.host
        r = h.report()
        return telemetry.Snapshot(
            h.now_s,
            self.unix_us(),
            r.state,
            r.command,
            r.trajectory,
            r.home_ned_m,
            self.ltp,
            r.armed,
            r.sensors_ok,  # SYS_STATUS: sensors unhealthy while the state is bad
            modes.MAV_LANDED_STATE[r.landed_state],
            h.stats,
            self.dropped,
            self.instance,
            r.max_speed_rad_s,
            modes.px4_mode(r.flight_state, r.offboard_shown),
            r.battery,
            r.battery_level,
            r.estimator,
            r.orbit,
            r.fence,
            r.motor_lost,
        )

    def build(self, mid: int) -> tuple | None:
        """The frames of message ``mid`` now (empty when there is nothing to say yet), None when
        no builder exists for it."""
        builder = telemetry.BUILDERS.get(mid)
        return None if builder is None else builder(self.encoder, self.snapshot())

    def send_telemetry(self, now_s: float) -> None:
        """Every stream due at the autopilot time ``now_s`` [s].

        Called once per exchange: until the earliest stream of a link is due it costs one
        comparison per link. Each ground link has its own schedule (SET_MESSAGE_INTERVAL is per
        link); a message due on several links is built once. The messages of one call go out
        together, several frames per datagram (up to :data:`TELEMETRY_DATAGRAM_BYTES`, as PX4
        batches its streams): one send per link instead of one per message. The tlog gets one
        record per message. A due HEARTBEAT goes out first, once, on every link."""
        hb = mavlink2.MAVLINK_MSG_ID_HEARTBEAT
        dues = []
        heartbeat = False
        for link in self.gcs_links:
            streams = link.streams
            due = streams.due(now_s)
            if not due:
                if now_s >= streams.next_due_s:
                    streams.refresh()
                continue
            if hb in due:
                streams.sent(hb, now_s)
                heartbeat = True
            dues.append((link, due))
        if heartbeat:  # first, in its own datagram, as before the streams were per link
            self.send_heartbeat()
        built: dict[int, tuple] = {}
        snap = None
        for link, due in dues:
            streams = link.streams
            batch: list[bytes] = []
            for mid in due:
                if mid == hb:
                    continue
                frames = built.get(mid)
                if frames is None:
                    if snap is None:
                        snap = self.snapshot()
                    frames = built[mid] = telemetry.BUILDERS[mid](self.encoder, snap)
                    for buf in frames:
                        self._log(buf)
                if not frames:
                    # nothing yet (no state, no command): the stream stays due, so the first message
                    # goes out at once (e.g. the command of a step run again at the same time on arming)
                    if mid in telemetry.NOT_DUE_WHEN_EMPTY:  # maybe never (no battery): not every exchange
                        streams.sent(mid, now_s)
                    continue
                streams.sent(mid, now_s)
                batch.extend(frames)
            if batch:
                self._send_batch(batch, (link,))
            streams.refresh()

    def send_loop_timing(self, report: dict, jitter: bool = True) -> None:
        """The control loop's timing of the last second as NAMED_VALUE_FLOAT to the ground links
        (``time_boot_ms`` = autopilot clock): LOOP_P50, LOOP_P99, LOOP_MAX = step period [us]
        (wall time between control step starts), LOOP_JIT99 = p99 of |period - 1/rate| [us]
        (wall-clock mode only: in lockstep the period follows the simulator), LOOP_OVR =
        deadlines missed in that second, LOOP_LOAD = busy share of the wall time [%]."""
        t = int(math.floor(self.host.now_s * 1000.0 + 1e-6)) & 0xFFFFFFFF
        pairs = [("LOOP_P50", report["p50_us"]), ("LOOP_P99", report["p99_us"]), ("LOOP_MAX", report["max_us"])]
        if jitter:
            pairs.append(("LOOP_JIT99", report["jit99_us"]))
        pairs += [("LOOP_OVR", float(report["missed"])), ("LOOP_LOAD", 100.0 * report["load"])]
        bufs = []
        for name, value in pairs:
            buf = self._pack(self.mav.named_value_float_encode(t, name.encode("ascii"), float(value)))
            self._log(buf)
            bufs.append(buf)
        self._send_batch(bufs)

    @property
    def streams(self) -> telemetry.Streams:
        """The first ground link's telemetry schedule (each link has its own)."""
        return self.gcs_links[0].streams

    def reset_streams(self, now_s: float) -> None:
        for link in self.gcs_links:
            link.streams.reset(now_s)

    def security_stats(self) -> dict:
        """Counters of the ground links' trust (:func:`autopilot.mavlink.ground_link.security_stats`)."""
        out = security_stats(self.signing, self.gcs_links, self.router)
        if self.hil_auth is not None:
            out.update(self.hil_auth.stats)
        return out

    def housekeeping(self) -> None:
        """Wall-clock duties: pending PARAM_VALUEs, events, and HEARTBEAT + SYS_STATUS at least
        once per wall second: the streams run on the autopilot clock, which stands still without
        a simulator and while it is paused, and is slow below real time; ground stations drop a
        vehicle after a few seconds without a heartbeat (MAVSDK ~3 s)."""
        self.params_protocol.burst()
        wall = self.wall_s()
        for link in self.gcs_links:
            link.expire(wall)
        self.failure_relay.expire()
        if wall - self._last_hb_wall >= HEARTBEAT_FLOOR_S:
            self.send_heartbeat()
            for buf in self.build(mavlink2.MAVLINK_MSG_ID_SYS_STATUS) or ():
                self.send_frame(buf)
        self.flush_events()

    def close(self) -> None:
        for link in self.links:
            link.close()


__all__ = ["AutopilotNode", "GroundLink", "Link", "TlogWriter", "SIM_COMPONENT_ID"]
