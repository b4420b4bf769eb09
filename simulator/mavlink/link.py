"""The simulator's MAVLink 2 endpoint over UDP (:class:`SimLink`): the services of ``simulator.mavlink`` on one session.

Identity: system 1, component 25 (``MAV_COMP_ID_USER1``; MAVLink has no simulator id).
HEARTBEAT type ``MAV_TYPE_ONBOARD_CONTROLLER``, autopilot ``MAV_AUTOPILOT_INVALID`` so that no
client mistakes it for the vehicle.

Peers (UDP, one bound socket, no configured destination):
- the HIL peer (the autopilot) is pinned: one source address, adopted only by a ``HEARTBEAT``
  from (the configured system, component 1) when there is no peer yet or the current one has
  been silent (no valid message from its address) for at least ``PEER_SILENCE_S`` of wall time.
  A restarted autopilot on a new port is so followed at its first heartbeat after the old one
  fell silent. The peer receives every exchange's state, truth and heartbeats; the autopilot
  must therefore write first (its 1 Hz HEARTBEAT to the sim port). ``HIL_ACTUATOR_CONTROLS`` is
  taken only from the peer's address and from (system, component 1).
- with a pair secret (``auth``, :mod:`sitl_common.hil_auth`) the adopting HEARTBEAT must be
  signed with it and fresh, whatever the silence: a stranger without the secret never becomes
  the peer; every frame we send is signed with it. Without one the pair is pinned by address
  only (a stranger may take over after PEER_SILENCE_S; the simulator warns at start).
- the autopilot a silence-switch displaced gets the role back at its first (authenticated)
  HEARTBEAT, without waiting for the new peer to fall silent (a SIGSTOPped autopilot that
  resumes is not locked out). Every switch is said in a STATUSTEXT to everyone (the autopilot
  forwards it to its ground links) and on stderr, with both addresses.
- with a pair secret, nothing state-changing is taken from anyone but the HIL peer: PARAM_SET,
  DO_PAUSE_CONTINUE, the schedule command and INJECT_FAILURE from a client are refused (the
  value echoed unchanged / COMMAND_ACK DENIED, a STATUSTEXT says to go through the autopilot,
  which checks the ground links' signatures); reads stay open.
- a stranger is any other sender of a component-1 message or of ``HIL_ACTUATOR_CONTROLS``: its
  frames are counted in ``stats['strangers']`` and dropped, it never becomes a client, and
  nothing is sent back to it.
- every other sender is a client (ground tools): it gets answers to its requests, heartbeats,
  truth and ``ODOMETRY``/``HIL_STATE_QUATERNION`` at the truth rate (never ``HIL_SENSOR``),
  until 5 s of silence; at most ``MAX_CLIENTS``.

HIL link (the contract: :mod:`sitl_common.hil`; the values: :mod:`simulator.hil_values`): per
exchange ``ODOMETRY`` and ``HIL_SENSOR`` with one ``time_usec``, back to back in one datagram
(``HIL_GPS`` between them when a GPS fix is due: SIM_GPS_RATE, additional traffic); the reply
is one ``HIL_ACTUATOR_CONTROLS`` echoing it. Tools get ``ODOMETRY`` and ``HIL_STATE_QUATERNION``
at the truth rate instead. These messages are packed / unpacked by
:mod:`sitl_common.hil_codec` (struct, byte-identical to pymavlink's frames); a reply that is not
one whole unsigned frame per datagram goes through pymavlink as everything else does.

Truth for plots: ``NAMED_VALUE_FLOAT`` from component 25 (all names of one instant in one
datagram), ``time_boot_ms`` = simulated ms, names
in ``simulator.session.TRUTH_NAMES``: TRUE_MASS [kg], TETHER_N [N], TETHER_ON (0/1),
TETH_TAUT (0/1), ON_GROUND (0/1), THRUST_N [N].

Battery: ``BATTERY_STATUS`` (battery 0, from component 25) at ``BATTERY_REPORT_HZ`` of simulated
time while SIM_BAT_ENABLE is on (the autopilot reports it as its own).

Parameters (:mod:`simulator.mavlink.params_protocol`): PARAM_REQUEST_LIST / READ / SET on the
SIM_* table, every answer a ``PARAM_VALUE`` (REAL32).

Commands (:mod:`simulator.mavlink.commands`; ``COMMAND_LONG`` and ``COMMAND_INT``, COMMAND_ACK to
the sender): ``MAV_CMD_DO_PAUSE_CONTINUE`` (193; the pause belongs to its sender, released by
:meth:`SimLink.release_stale_pause` once its heartbeats stopped for 3 s; our HEARTBEAT says
MAV_STATE_STANDBY while paused), ``MAV_CMD_USER_1`` (31010, schedule a SIM_* change at simulated
time T: param1 = index of the SIM_* parameter in table order (``simulator.sim_params``: 0
SIM_MASS, 1 SIM_DRAG_MU1, 2 SIM_DRAG_MU2, 3 SIM_TETHER, 4 SIM_TETHER_LEN, 5-7 SIM_WIND_N/E/D, 8
SIM_SPEED, 9 SIM_GROUND, 10-13 SIM_BAT_ENABLE/CAP_AH/CELLS/START, 14-32 the sensors' SIM_GYR_* ..
SIM_SENS_SEED, 33-37 SIM_WIND_TURB/TURB_L/SEED, SIM_ENGINE_FAIL/MUL), param2 = value, param3 = T
[s], NaN = now; it lands at the first physics step boundary with t >= T), ``MAV_CMD_INJECT_FAILURE``
(420, component 25 only); anything else addressed to 25 is UNSUPPORTED.

Peers and clients: :mod:`simulator.mavlink.peers`; the socket, encoder and signing:
:mod:`simulator.mavlink.transport`. :class:`SimLink` holds the session (``simulator.session``)
once: the services are built on it, no method takes it as an argument.

Robustness: each datagram is parsed on its own (the parser is reset after it, so a truncated
frame never swallows the next datagram); bad CRC, bad prefix, truncated frames and exceptions
from malformed bytes are counted in ``stats['dropped']`` and never propagate; a handler's
exception is counted (``stats['handler_errors']``), logged to stderr and answered with a fixed
text, never with the exception's. Work per poll is bounded by messages, not datagrams: at most
``MAX_MESSAGES_PER_POLL`` frames (a datagram counts at least one; the frames of a datagram
beyond the budget are dropped unparsed, counted in ``stats['over_budget']``) and
``MAX_DATAGRAMS_PER_POLL`` datagrams, so that a flood (e.g. 64 KB datagrams of thousands of tiny
frames) cannot stall lockstep or the heartbeat. Beyond that, work for anyone but the pinned HIL
peer is bounded in wall time: at most ``CLIENT_FRAMES_PER_S`` of their frames are parsed per
second (the rest are read and dropped unparsed, ``stats['shed']``: under a flood a tool may have
to ask again), and at most ``PARAM_LISTS_PER_S`` parameter lists are sent per second
(``stats['lists_refused']``), so that the exchange rate does not fall with the attacker's rate.
"""

from __future__ import annotations

import socket
import sys
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

import simulator.hil_values as hv
from simulator.mavlink.commands import SimCommands
from simulator.mavlink.params_protocol import PARAM_LISTS_BURST, PARAM_LISTS_PER_S, SimParamProtocol
from simulator.mavlink.peers import (
    CLIENT_TIMEOUT_S,
    MAX_CLIENTS,
    PEER_SILENCE_S,
    REFUSED_SAY_EVERY_S,
    ClientTable,
    HilPeer,
)
from simulator.mavlink.ports import Address, SessionPort
from simulator.mavlink.transport import Transport
from simulator.pause_lease import PauseLease
from sitl_common.error_log import ErrorLog
from sitl_common.hil import (
    AUTOPILOT_COMPONENT_ID,
    DEFAULT_SYSTEM_ID,
    MSGID_HIL_ACTUATOR_CONTROLS,
    SIM_COMPONENT_ID,
    ActuatorReply,
    HilCodec,
    actuator_reply,
    codecs,
)
from sitl_common.hil_auth import HilAuth
from sitl_common.statustext import StatusTextChunker
from sitl_common.token_bucket import TokenBucket

__all__ = [
    "CLIENT_FRAMES_BURST",
    "CLIENT_FRAMES_PER_S",
    "CLIENT_TIMEOUT_S",
    "MAX_CLIENTS",
    "MAX_DATAGRAMS_PER_POLL",
    "MAX_MESSAGES_PER_POLL",
    "PARAM_LISTS_BURST",
    "PARAM_LISTS_PER_S",
    "PEER_SILENCE_S",
    "REFUSED_SAY_EVERY_S",
    "SimLink",
]

MAX_DATAGRAMS_PER_POLL = 256
MAX_MESSAGES_PER_POLL = 64  # frames handled per receive(): an exchange needs one
# Work done for anyone but the pinned HIL peer is bounded in wall time, whatever arrives: frames
# parsed per second (a tool needs tens; a parsed frame costs ~50 us, a shed datagram one recvfrom);
# the parameter lists sent per second: simulator.mavlink.params_protocol.
CLIENT_FRAMES_PER_S, CLIENT_FRAMES_BURST = 2000.0, 500.0
_SEVERITY_WARNING = mavlink2.MAV_SEVERITY_WARNING
_MSG_PARAM_REQUEST_LIST = mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST
_MSG_PARAM_REQUEST_READ = mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_READ
_MSG_PARAM_SET = mavlink2.MAVLINK_MSG_ID_PARAM_SET
_MSG_COMMAND_LONG = mavlink2.MAVLINK_MSG_ID_COMMAND_LONG
_MSG_COMMAND_INT = mavlink2.MAVLINK_MSG_ID_COMMAND_INT
_MSG_HEARTBEAT = mavlink2.MAVLINK_MSG_ID_HEARTBEAT


class SimLink:
    """The simulator's MAVLink endpoint on ``session`` (a :class:`~simulator.mavlink.ports.SessionPort`:
    ``params``, ``set_param``, ``schedule``, ``set_paused``, ``paused``, ``messages``). Knows
    nothing of physics or time: ``now_s`` arguments are the caller's monotonic wall-clock reading
    (peer silence, client expiry, allowances)."""

    def __init__(
        self,
        sock: socket.socket,
        session: SessionPort,
        *,
        system_id: int = DEFAULT_SYSTEM_ID,
        component_id: int = SIM_COMPONENT_ID,
        auth: HilAuth | None = None,
    ):
        self.session = session
        self.auth = auth
        self.system_id = system_id
        self.component_id = component_id
        self.stats = {
            "datagrams": 0, "messages": 0, "dropped": 0, "replies": 0, "sent": 0, "send_errors": 0,
            "strangers": 0, "over_budget": 0, "peer_switches": 0, "handler_errors": 0, "shed": 0,
            "lists_refused": 0, "peer_refused": 0, "changes_refused": 0,
        }  # fmt: skip
        self.transport = Transport(sock, system_id, component_id, auth, self.stats)
        self._parser = self.transport.parser
        self.mav: Any = self.transport.mav  # our encoder too: one sequence counter per link
        self.peer = HilPeer(auth, self.stats)
        self.clients = ClientTable()
        self._client_frames = TokenBucket(CLIENT_FRAMES_PER_S, CLIENT_FRAMES_BURST)
        self.errors = ErrorLog("sitl-sim")
        self._texts = StatusTextChunker()
        self.param_protocol = SimParamProtocol(session, self, self.stats)
        self.commands = SimCommands(session, self, self._handler_error)
        self._prebuild()

    @classmethod
    def bind(cls, host: str, port: int, session: SessionPort, **kwargs: Any) -> SimLink:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((host, port))
        return cls(sock, session, **kwargs)

    def close(self) -> None:
        self.transport.close()

    @property
    def sock(self) -> socket.socket:
        return self.transport.sock

    @property
    def address(self) -> Address:
        return self.transport.address

    @property
    def hil_peer(self) -> Address | None:
        """The pinned HIL peer's address (:class:`~simulator.mavlink.peers.HilPeer`)."""
        return self.peer.addr

    @hil_peer.setter
    def hil_peer(self, addr: Address | None) -> None:
        self.peer.addr = addr

    @property
    def pause(self) -> PauseLease:
        """Who owns the current pause (:mod:`simulator.pause_lease`)."""
        return self.commands.pause

    # --- pre-built messages: the HIL hot path packs with sitl_common.hil_codec -------------------
    def _prebuild(self) -> None:
        m = self.mav
        codec = codecs(self.system_id, self.component_id)
        self._c_odom = codec["ODOMETRY"]
        self._c_hsq = codec["HIL_STATE_QUATERNION"]
        self._c_sensor = codec["HIL_SENSOR"]
        self._c_gps = codec["HIL_GPS"]
        self._c_actuators = codec["HIL_ACTUATOR_CONTROLS"]  # decode only (the sender is checked by address and id)
        # ODOMETRY: time, pose, twist per exchange; the rest never changes, so it is packed once.
        self._odom_head, rest = self._c_odom.split("pose_covariance")
        self._odom_rest = rest.pack(*hv.ODOMETRY_REST)
        self._c_named = HilCodec(mavlink2.MAVLink_named_value_float_message, self.system_id, self.component_id)
        self._heartbeat, self._heartbeat_paused = (
            m.heartbeat_encode(mavlink2.MAV_TYPE_ONBOARD_CONTROLLER, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, state)
            for state in (mavlink2.MAV_STATE_ACTIVE, mavlink2.MAV_STATE_STANDBY)
        )

    # --- what the services answer through (simulator.mavlink.ports.LinkPort) -------------------
    def targets_us(self, target_system: int, target_component: int) -> bool:
        return target_system in (0, self.system_id) and target_component in (0, self.component_id)

    def reply_msg(self, msg: Any, addr: Address) -> None:
        """One pymavlink message to ``addr`` (signed with the pair secret when there is one)."""
        self.transport.reply(self.transport.pack(msg), addr)

    def refuse_change(self, what: str, addr: Address) -> bool:
        """With a pair secret, state changes come only from the HIL peer (the autopilot, which
        checks the ground links' signatures): True (and the sender told why) when ``addr`` is
        someone else."""
        if self.auth is None or addr == self.peer.addr:
            return False
        self.stats["changes_refused"] += 1
        self.send_statustext(f"sim: {what} refused: send it through the autopilot", to=addr)
        return True

    def _broadcast(self, buf: bytes, include_clients: bool = True) -> None:
        t = self.transport
        buf = t.signed(buf)
        peer = self.peer.addr
        if peer is not None:
            t.sendto(buf, peer)
        if include_clients:
            for addr in self.clients:
                if addr != peer:
                    t.sendto(buf, addr)

    # --- sending ---------------------------------------------------------------------------
    def send_state(self, meas: Any, to_clients: bool = False) -> None:
        """One Measurement: ODOMETRY (+ HIL_GPS when a fix is due) + HIL_SENSOR (same time_usec,
        in contract order, one datagram) to the HIL peer; with ``to_clients`` ODOMETRY +
        HIL_STATE_QUATERNION to every client (tools), which the autopilot never gets."""
        peer = self.peer.addr
        if peer is None and not (to_clients and self.clients):
            return
        mav = self.mav
        seq = mav.seq
        gps = meas.gps
        mav.seq = (seq + (3 if gps is None else 4)) & 0xFF
        b_odom = self._c_odom.frame_payload(seq, self._odom_head.pack(*hv.odometry_head(meas)) + self._odom_rest)
        b_hil = b_odom
        if gps is not None:  # in sequence order: ODOMETRY, HIL_GPS, HIL_SENSOR (which closes the exchange)
            b_hil += self._c_gps.pack(seq + 1, *hv.gps_values(meas.time_usec, gps))
            seq += 1
        t = self.transport
        if peer is not None:
            t.reply(b_hil + self._c_sensor.pack(seq + 1, *hv.sensor_values(meas)), peer)
        if to_clients:
            pose = None
            for addr in self.clients:
                if addr != peer:
                    if pose is None:
                        pose = t.signed(b_odom + self._c_hsq.pack(seq + 2, *hv.state_quaternion_values(meas)))
                    t.sendto(pose, addr)

    def send_truth(self, time_boot_ms: int, pairs: Any) -> None:
        """NAMED_VALUE_FLOAT per (name, value) to the HIL peer and every client."""
        if self.peer.addr is None and not self.clients:
            return
        t = time_boot_ms & 0xFFFFFFFF
        mav, codec = self.mav, self._c_named
        bufs = []
        for name, value in pairs:
            seq = mav.seq
            mav.seq = (seq + 1) & 0xFF
            bufs.append(codec.pack(seq, t, value, name.encode()[:10]))
        if bufs:
            self._broadcast(b"".join(bufs))  # all names in one datagram (well below any MTU)

    def send_battery(self, reading: Any) -> None:
        """BATTERY_STATUS (:func:`simulator.hil_values.battery_status_values`) to the HIL peer and
        every client; at BATTERY_REPORT_HZ of simulated time, never per exchange."""
        if self.peer.addr is None and not self.clients:
            return
        self._broadcast(self.transport.pack(self.mav.battery_status_encode(*hv.battery_status_values(reading))))

    def send_heartbeat(self, now_s: float, paused: bool = False) -> None:
        """HEARTBEAT to everyone known (MAV_STATE_STANDBY when ``paused``); forgets clients
        silent for CLIENT_TIMEOUT_S."""
        self.clients.expire(now_s)
        self._broadcast(self.transport.pack(self._heartbeat_paused if paused else self._heartbeat))

    def release_stale_pause(self, now_s: float) -> None:
        """Resume a pause whose owner stopped heartbeating (:mod:`simulator.pause_lease`); the
        loop calls it at its heartbeat, once per wall second, never per exchange."""
        self.commands.release_stale_pause(now_s)

    def send_statustext(self, text: str, severity: int = _SEVERITY_WARNING, to: Address | None = None) -> None:
        """STATUSTEXT to ``to`` (an address) or to everyone; long texts go out in 50-char chunks."""
        for chunk, msg_id, seq in self._texts.chunks(text):
            buf = self.transport.pack(self.mav.statustext_encode(severity, chunk, msg_id, seq))
            if to is None:
                self._broadcast(buf)
            else:
                self.transport.reply(buf, to)

    # --- receiving -------------------------------------------------------------------------
    def receive(self, timeout_s: float, now_s: float) -> list[ActuatorReply]:
        """Wait up to timeout_s for datagrams, handle those queued up to and including the first
        accepted HIL_ACTUATOR_CONTROLS (at most MAX_MESSAGES_PER_POLL frames in at most
        MAX_DATAGRAMS_PER_POLL datagrams), and return the replies among them."""
        replies: list[ActuatorReply] = []
        t = self.transport
        if timeout_s > 0.0 and not t.wait(timeout_s):
            return replies
        budget = MAX_MESSAGES_PER_POLL
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            got = t.recv()
            if got is None:
                break
            data, addr = got
            self.stats["datagrams"] += 1
            if addr == self.peer.addr:
                budget -= self._datagram(data, addr, now_s, replies, budget)
            elif self._client_frames.allows(now_s):
                used = self._datagram(data, addr, now_s, replies, budget)
                self._client_frames.spend(used)
                budget -= used
            else:  # over the clients' allowance: read and dropped unparsed, the exchange goes on
                self.stats["shed"] += 1
            if replies or budget <= 0:
                # the exchange's answer: stop here rather than probe an empty socket (a
                # syscall per exchange); anything queued behind it is read at the next call
                break
        return replies

    def _datagram(
        self, data: bytes, addr: Address, now_s: float, replies: list[ActuatorReply], budget: int = 1 << 30
    ) -> int:
        """Handle one datagram, looking at no more than ``budget`` frames; returns the frames
        looked at (at least 1)."""
        peer = self.peer
        if HilCodec.frame_msgid(data) == MSGID_HIL_ACTUATOR_CONTROLS:
            # the hot path: one whole unsigned frame per datagram, decoded without pymavlink;
            # only the pinned peer's (one address comparison), and only as (system, component 1)
            if addr != peer.addr or data[5] != self.system_id or data[6] != AUTOPILOT_COMPONENT_ID:
                if not (data[5] == self.system_id and data[6] == self.component_id):  # not our own, looped back
                    self.stats["strangers"] += 1
                return 1
            values = self._c_actuators.unpack(data)
            if values is None:  # bad CRC
                self.stats["dropped"] += 1
                return 1
            self.stats["messages"] += 1
            self.stats["replies"] += 1
            peer.seen_s = now_s
            replies.append(actuator_reply(values))
            return 1
        parser = self._parser
        before = parser.dropped
        msgs, used, cut = parser.parse_bounded(data, max(1, budget))
        self.stats["dropped"] += parser.dropped - before
        self.stats["over_budget"] += cut
        for msg in msgs:
            mid = msg.get_msgId()
            src_sys, src_comp = msg.get_srcSystem(), msg.get_srcComponent()
            if src_sys == self.system_id and src_comp == self.component_id:
                continue  # our own packet looped back
            if addr == peer.addr:
                peer.seen_s = now_s
            elif src_comp == AUTOPILOT_COMPONENT_ID or mid == MSGID_HIL_ACTUATOR_CONTROLS:
                if not self._adopt(mid, src_sys, src_comp, addr, now_s, msg):
                    self.stats["strangers"] += 1  # an autopilot that is not ours: drop, say nothing
                    continue
            self.stats["messages"] += 1
            try:
                self._message(mid, msg, src_sys, src_comp, addr, now_s, replies)
            except Exception as exc:  # a handler bug must not kill the simulator: count, log, a fixed text
                self.stats["dropped"] += 1
                self._handler_error(msg.get_type(), exc, now_s)
                self.send_statustext(f"internal error on {msg.get_type()}", to=addr)
        return used

    def _adopt(self, mid: int, src_sys: int, src_comp: int, addr: Address, now_s: float, msg: Any = None) -> bool:
        """A component-1 message from another address: the new HIL peer if it is a HEARTBEAT of
        our system that :meth:`HilPeer.heartbeat` takes (the rules: :mod:`simulator.mavlink.peers`)."""
        if mid != _MSG_HEARTBEAT or src_sys != self.system_id or src_comp != AUTOPILOT_COMPONENT_ID:
            return False
        verdict = self.peer.heartbeat(addr, now_s, None if msg is None else msg.get_msgbuf())
        if verdict.refusal is not None:
            print(
                f"sitl-sim: HIL peer refused: {verdict.refusal} "
                "(not signed with this simulator's HIL key: give the autopilot the same --hil-key)",
                file=sys.stderr,
                flush=True,
            )
        if not verdict.adopted:
            return False
        self.clients.pop(addr, None)
        if verdict.switch is not None:
            print(f"sitl-sim: {verdict.switch}", file=sys.stderr, flush=True)
            self.send_statustext(verdict.switch, mavlink2.MAV_SEVERITY_WARNING)
        return True

    def _message(
        self, mid: int, msg: Any, src_sys: int, src_comp: int, addr: Address, now_s: float, replies: list[ActuatorReply]
    ) -> None:
        if addr == self.peer.addr:
            if mid == MSGID_HIL_ACTUATOR_CONTROLS:
                if src_sys == self.system_id and src_comp == AUTOPILOT_COMPONENT_ID:
                    self.stats["replies"] += 1
                    replies.append(ActuatorReply(msg.time_usec, list(msg.controls), msg.mode, msg.flags))
                else:
                    self.stats["strangers"] += 1
                return
        else:
            self.clients.seen(addr, now_s)
        if mid == _MSG_HEARTBEAT:
            if src_comp != AUTOPILOT_COMPONENT_ID:  # a ground station, directly or through the autopilot
                self.commands.pause.heartbeat((src_sys, src_comp), now_s)
        elif mid == _MSG_PARAM_REQUEST_LIST:
            self.param_protocol.on_list(msg, addr, now_s)
        elif mid == _MSG_PARAM_REQUEST_READ:
            self.param_protocol.on_read(msg, addr)
        elif mid == _MSG_PARAM_SET:
            self.param_protocol.on_set(msg, addr)
        elif mid == _MSG_COMMAND_LONG or mid == _MSG_COMMAND_INT:
            self.commands.on_command(msg, mid == _MSG_COMMAND_INT, (src_sys, src_comp), addr, now_s)

    def _handler_error(self, what: str, exc: BaseException, now_s: float) -> None:
        self.stats["handler_errors"] += 1
        self.errors.report(what, exc, now_s)
