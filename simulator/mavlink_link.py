"""The simulator's MAVLink 2 endpoint over UDP: the one module of ``simulator`` that speaks MAVLink.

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

Parameters: ``PARAM_REQUEST_LIST``, ``PARAM_REQUEST_READ`` (by name, or by index when
param_index >= 0), ``PARAM_SET``; every answer is a ``PARAM_VALUE`` (REAL32, param_count and
param_index from the SIM_* table). A rejected set echoes the unchanged value and sends a
STATUSTEXT with the reason. Accepted: target (1, 25), or broadcast (0 = any system, component 0);
a broadcast read or set of a name that is not ours is ignored silently (it is for another
component).

Commands (``COMMAND_LONG`` and ``COMMAND_INT``; ``COMMAND_ACK`` to the sender, target fields set
to it). Every command addressed to component 25 is acknowledged; broadcast (component 0)
commands only when known here, so the vehicle's own commands never get a second, UNSUPPORTED ack.
- ``MAV_CMD_DO_PAUSE_CONTINUE`` (193): param1 0 = pause simulated time, 1 = continue; else DENIED.
  The pause belongs to its sender (:mod:`simulator.pause_lease`): once that client's heartbeats
  have stopped for 3 s the loop resumes (:meth:`SimLink.release_stale_pause`, a STATUSTEXT says
  so). Our HEARTBEAT says MAV_STATE_STANDBY while paused, MAV_STATE_ACTIVE otherwise.
- ``MAV_CMD_USER_1`` (31010, ``sitl_common.sim_commands.MAV_CMD_SCHEDULE_SIM_CHANGE``): project
  command "schedule a SIM_* change at simulated time T": param1 = index of the SIM_* parameter
  in table order (``simulator.sim_params``: 0 SIM_MASS, 1 SIM_DRAG_MU1, 2 SIM_DRAG_MU2, 3
  SIM_TETHER, 4 SIM_TETHER_LEN, 5-7 SIM_WIND_N/E/D, 8 SIM_SPEED, 9 SIM_GROUND, 10-13
  SIM_BAT_ENABLE/CAP_AH/CELLS/START, 14-32 the sensors' SIM_GYR_* .. SIM_SENS_SEED, 33-37
  SIM_WIND_TURB/TURB_L/SEED, SIM_ENGINE_FAIL/MUL), param2 = value,
  param3 = T [s] of simulated time (NaN = now). The change lands at the first physics step
  boundary with t >= T. ACCEPTED, or DENIED with a STATUSTEXT (bad index, value rejected by the
  parameter's range, T non-finite or in the past, ``simulator.session.MAX_PENDING_CHANGES``
  changes already pending).
- ``MAV_CMD_INJECT_FAILURE`` (420), addressed to component 25 only: :mod:`simulator.failure_command`
  (the ACK's result_param2 says why; a refusal's reason as a STATUSTEXT).
- anything else: ``MAV_RESULT_UNSUPPORTED``.
Parameters are checked before either handler: +-inf or beyond +-2^31 is DENIED with the reason
(:mod:`sitl_common.command_params`); NaN is "unset". A handler that raises is answered
``MAV_RESULT_FAILED`` with a fixed STATUSTEXT; the exception goes to stderr (at most once per
10 s per kind) and ``stats['handler_errors']``, never to the network.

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

import math
import select
import socket
import sys

from pymavlink.dialects.v20 import common as mavlink2

import simulator.hil_values as hv
from simulator.failure_command import inject_failure
from simulator.pause_lease import PauseLease
from simulator.sim_params import ParamError
from sitl_common.command_params import command_params, param_problem
from sitl_common.datagram import DatagramParser
from sitl_common.error_log import ErrorLog
from sitl_common.failures import MAV_CMD_INJECT_FAILURE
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
from sitl_common.sim_commands import MAV_CMD_DO_PAUSE_CONTINUE, MAV_CMD_SCHEDULE_SIM_CHANGE
from sitl_common.token_bucket import TokenBucket

MAX_DATAGRAMS_PER_POLL = 256
MAX_MESSAGES_PER_POLL = 64  # frames handled per receive(): an exchange needs one
PEER_SILENCE_S = 1.0  # wall time without a message from the HIL peer before another may take over
REFUSED_SAY_EVERY_S = 10.0  # a refused would-be HIL peer is said on stderr at most this often
CLIENT_TIMEOUT_S = 5.0
MAX_CLIENTS = 16
# Work done for anyone but the pinned HIL peer is bounded in wall time, whatever arrives: frames
# parsed per second (a tool needs tens; a parsed frame costs ~50 us, a shed datagram one recvfrom)
# and parameter lists sent per second (one request answers len(params) datagrams).
CLIENT_FRAMES_PER_S, CLIENT_FRAMES_BURST = 2000.0, 500.0
PARAM_LISTS_PER_S, PARAM_LISTS_BURST = 2.0, 4.0
_SEVERITY_WARNING = mavlink2.MAV_SEVERITY_WARNING
_MSG_PARAM_REQUEST_LIST = mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST
_MSG_PARAM_REQUEST_READ = mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_READ
_MSG_PARAM_SET = mavlink2.MAVLINK_MSG_ID_PARAM_SET
_MSG_COMMAND_LONG = mavlink2.MAVLINK_MSG_ID_COMMAND_LONG
_MSG_COMMAND_INT = mavlink2.MAVLINK_MSG_ID_COMMAND_INT
_MSG_HEARTBEAT = mavlink2.MAVLINK_MSG_ID_HEARTBEAT


class SimLink:
    """UDP socket + MAVLink codec of the simulator. Knows nothing of physics or time.

    ``now_s`` arguments are the caller's monotonic wall-clock reading (for client expiry only).
    The ``session`` passed to :meth:`receive` provides ``params`` (ParamStore), ``set_param``,
    ``schedule``, ``set_paused`` and ``t_s`` (see ``simulator.session.Session``).
    """

    def __init__(
        self,
        sock: socket.socket,
        *,
        system_id: int = DEFAULT_SYSTEM_ID,
        component_id: int = SIM_COMPONENT_ID,
        auth: HilAuth | None = None,
    ):
        sock.setblocking(False)
        self.auth = auth
        self.sock = sock
        self.system_id = system_id
        self.component_id = component_id
        self._parser = DatagramParser(system_id, component_id)
        self.mav = self._parser.mav  # our encoder too: one sequence counter per link
        self.hil_peer: tuple | None = None
        self._peer_seen_s = -math.inf  # wall time of the HIL peer's latest valid message
        self._displaced: tuple | None = None  # the peer a silence-switch replaced: it may reclaim
        self._refused_said_s = -math.inf
        self.clients: dict[tuple, float] = {}
        self.stats = {
            "datagrams": 0, "messages": 0, "dropped": 0, "replies": 0, "sent": 0, "send_errors": 0,
            "strangers": 0, "over_budget": 0, "peer_switches": 0, "handler_errors": 0, "shed": 0,
            "lists_refused": 0, "peer_refused": 0, "changes_refused": 0,
        }  # fmt: skip
        self._client_frames = TokenBucket(CLIENT_FRAMES_PER_S, CLIENT_FRAMES_BURST)
        self._param_lists = TokenBucket(PARAM_LISTS_PER_S, PARAM_LISTS_BURST)
        self.errors = ErrorLog("sitl-sim")
        self._statustext_id = 0
        self.pause = PauseLease()
        self._prebuild()

    @classmethod
    def bind(cls, host: str = "127.0.0.1", port: int = 4560, **kwargs) -> SimLink:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((host, port))
        return cls(sock, **kwargs)

    def close(self) -> None:
        self.sock.close()

    @property
    def address(self) -> tuple:
        return self.sock.getsockname()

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

    def _pack(self, msg) -> bytes:
        mav = self.mav
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        return buf

    def _sendto(self, buf: bytes, addr) -> None:
        try:
            self.sock.sendto(buf, addr)
            self.stats["sent"] += 1
        except OSError:  # a vanished peer, a full buffer: drop, never stall or crash
            self.stats["send_errors"] += 1

    def _signed(self, buf: bytes) -> bytes:
        return buf if self.auth is None else self.auth.sign(buf)

    def _reply(self, buf: bytes, addr) -> None:
        """``buf`` to one address, signed with the pair secret when there is one."""
        self._sendto(self._signed(buf), addr)

    def _broadcast(self, buf: bytes, include_clients: bool = True) -> None:
        buf = self._signed(buf)
        if self.hil_peer is not None:
            self._sendto(buf, self.hil_peer)
        if include_clients:
            for addr in self.clients:
                if addr != self.hil_peer:
                    self._sendto(buf, addr)

    # --- sending ---------------------------------------------------------------------------
    def send_state(self, meas, to_clients: bool = False) -> None:
        """One Measurement: ODOMETRY (+ HIL_GPS when a fix is due) + HIL_SENSOR (same time_usec,
        in contract order, one datagram) to the HIL peer; with ``to_clients`` ODOMETRY +
        HIL_STATE_QUATERNION to every client (tools), which the autopilot never gets."""
        if self.hil_peer is None and not (to_clients and self.clients):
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
        if self.hil_peer is not None:
            self._reply(b_hil + self._c_sensor.pack(seq + 1, *hv.sensor_values(meas)), self.hil_peer)
        if to_clients:
            pose = None
            for addr in self.clients:
                if addr != self.hil_peer:
                    if pose is None:
                        pose = self._signed(b_odom + self._c_hsq.pack(seq + 2, *hv.state_quaternion_values(meas)))
                    self._sendto(pose, addr)

    def send_truth(self, time_boot_ms: int, pairs) -> None:
        """NAMED_VALUE_FLOAT per (name, value) to the HIL peer and every client."""
        if self.hil_peer is None and not self.clients:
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

    def send_battery(self, reading) -> None:
        """BATTERY_STATUS (:func:`simulator.hil_values.battery_status_values`) to the HIL peer and
        every client; at BATTERY_REPORT_HZ of simulated time, never per exchange."""
        if self.hil_peer is None and not self.clients:
            return
        self._broadcast(self._pack(self.mav.battery_status_encode(*hv.battery_status_values(reading))))

    def send_heartbeat(self, now_s: float, paused: bool = False) -> None:
        """HEARTBEAT to everyone known (MAV_STATE_STANDBY when ``paused``); forgets clients
        silent for CLIENT_TIMEOUT_S."""
        for addr in [a for a, seen in self.clients.items() if now_s - seen > CLIENT_TIMEOUT_S]:
            del self.clients[addr]
        self._broadcast(self._pack(self._heartbeat_paused if paused else self._heartbeat))

    def release_stale_pause(self, now_s: float, session) -> None:
        """Resume a pause whose owner stopped heartbeating (:mod:`simulator.pause_lease`); the
        loop calls it at its heartbeat, once per wall second, never per exchange."""
        lease = self.pause
        if lease.owner is None:
            return
        if not session.paused:
            lease.release()
        elif lease.expired(now_s):
            owner = lease.owner
            lease.release()
            session.set_paused(False)
            self.send_statustext(
                f"sim resumed: {owner[0]}/{owner[1]} paused it, silent {lease.lease_s:g} s",
                mavlink2.MAV_SEVERITY_NOTICE,
            )

    def send_statustext(self, text: str, severity: int = _SEVERITY_WARNING, to=None) -> None:
        """STATUSTEXT to ``to`` (an address) or to everyone; long texts go out in 50-char chunks."""
        data = text.encode("ascii", "replace")
        chunks = [data[i : i + 50] for i in range(0, len(data), 50)] or [b""]
        msg_id = 0
        if len(chunks) > 1:
            self._statustext_id = self._statustext_id % 65535 + 1
            msg_id = self._statustext_id
        for seq, chunk in enumerate(chunks):
            buf = self._pack(self.mav.statustext_encode(severity, chunk, msg_id, seq))
            if to is None:
                self._broadcast(buf)
            else:
                self._reply(buf, to)

    # --- receiving -------------------------------------------------------------------------
    def receive(self, timeout_s: float, now_s: float, session) -> list[ActuatorReply]:
        """Wait up to timeout_s for datagrams, handle those queued up to and including the first
        accepted HIL_ACTUATOR_CONTROLS (at most MAX_MESSAGES_PER_POLL frames in at most
        MAX_DATAGRAMS_PER_POLL datagrams), and return the replies among them."""
        replies: list[ActuatorReply] = []
        sock = self.sock
        if timeout_s > 0.0:
            try:
                ready, _, _ = select.select((sock,), (), (), timeout_s)
            except InterruptedError:  # a signal: let the loop look at its stop flag
                return replies
            if not ready:
                return replies
        budget = MAX_MESSAGES_PER_POLL
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = sock.recvfrom(65536)
            except BlockingIOError:
                break
            except OSError:  # e.g. ICMP port unreachable reported by the kernel: not ours to fix
                continue
            self.stats["datagrams"] += 1
            if addr == self.hil_peer:
                budget -= self._datagram(data, addr, now_s, session, replies, budget)
            elif self._client_frames.allows(now_s):
                used = self._datagram(data, addr, now_s, session, replies, budget)
                self._client_frames.spend(used)
                budget -= used
            else:  # over the clients' allowance: read and dropped unparsed, the exchange goes on
                self.stats["shed"] += 1
            if replies or budget <= 0:
                # the exchange's answer: stop here rather than probe an empty socket (a
                # syscall per exchange); anything queued behind it is read at the next call
                break
        return replies

    def _datagram(self, data: bytes, addr, now_s: float, session, replies: list, budget: int = 1 << 30) -> int:
        """Handle one datagram, looking at no more than ``budget`` frames; returns the frames
        looked at (at least 1)."""
        if HilCodec.frame_msgid(data) == MSGID_HIL_ACTUATOR_CONTROLS:
            # the hot path: one whole unsigned frame per datagram, decoded without pymavlink;
            # only the pinned peer's (one address comparison), and only as (system, component 1)
            if addr != self.hil_peer or data[5] != self.system_id or data[6] != AUTOPILOT_COMPONENT_ID:
                if not (data[5] == self.system_id and data[6] == self.component_id):  # not our own, looped back
                    self.stats["strangers"] += 1
                return 1
            values = self._c_actuators.unpack(data)
            if values is None:  # bad CRC
                self.stats["dropped"] += 1
                return 1
            self.stats["messages"] += 1
            self.stats["replies"] += 1
            self._peer_seen_s = now_s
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
            if addr == self.hil_peer:
                self._peer_seen_s = now_s
            elif src_comp == AUTOPILOT_COMPONENT_ID or mid == MSGID_HIL_ACTUATOR_CONTROLS:
                if not self._adopt(mid, src_sys, src_comp, addr, now_s, msg):
                    self.stats["strangers"] += 1  # an autopilot that is not ours: drop, say nothing
                    continue
            self.stats["messages"] += 1
            try:
                self._message(mid, msg, src_sys, src_comp, addr, now_s, session, replies)
            except Exception as exc:  # a handler bug must not kill the simulator: count, log, a fixed text
                self.stats["dropped"] += 1
                self._handler_error(msg.get_type(), exc, now_s)
                self.send_statustext(f"internal error on {msg.get_type()}", to=addr)
        return used

    def _adopt(self, mid: int, src_sys: int, src_comp: int, addr, now_s: float, msg=None) -> bool:
        """A component-1 message from another address: the new HIL peer if it is a HEARTBEAT of
        our system (signed with the pair secret and fresh, when there is one) and the current
        peer is absent, silent for PEER_SILENCE_S, or was itself the one that displaced ``addr``."""
        if mid != _MSG_HEARTBEAT or src_sys != self.system_id or src_comp != AUTOPILOT_COMPONENT_ID:
            return False
        reclaim = addr == self._displaced
        if self.hil_peer is not None and now_s - self._peer_seen_s < PEER_SILENCE_S and not reclaim:
            return False
        if self.auth is not None:
            verdict = "unsigned" if msg is None else self.auth.check(msg.get_msgbuf())
            if verdict != "ok":
                self.stats["peer_refused"] += 1
                if now_s - self._refused_said_s >= REFUSED_SAY_EVERY_S:  # a stranger or a key mismatch
                    self._refused_said_s = now_s
                    print(
                        f"sitl-sim: HIL peer refused: heartbeat from {addr[0]}:{addr[1]} {verdict} "
                        "(not signed with this simulator's HIL key: give the autopilot the same --hil-key)",
                        file=sys.stderr,
                        flush=True,
                    )
                return False
        old = self.hil_peer
        self._displaced = None if reclaim or old is None else old
        self.hil_peer = addr
        self._peer_seen_s = now_s
        self.clients.pop(addr, None)
        if old is not None:
            self.stats["peer_switches"] += 1
            why = "back" if reclaim else f"{old[0]}:{old[1]} silent"
            text = f"sim: HIL peer now {addr[0]}:{addr[1]} ({why})"
            print(f"sitl-sim: {text}", file=sys.stderr, flush=True)
            self.send_statustext(text, mavlink2.MAV_SEVERITY_WARNING)
        return True

    def _refuse_change(self, what: str, addr) -> bool:
        """With a pair secret, state changes come only from the HIL peer (the autopilot, which
        checks the ground links' signatures): True (and the sender told why) when ``addr`` is
        someone else."""
        if self.auth is None or addr == self.hil_peer:
            return False
        self.stats["changes_refused"] += 1
        self.send_statustext(f"sim: {what} refused: send it through the autopilot", to=addr)
        return True

    def _message(self, mid, msg, src_sys, src_comp, addr, now_s, session, replies) -> None:
        if addr == self.hil_peer:
            if mid == MSGID_HIL_ACTUATOR_CONTROLS:
                if src_sys == self.system_id and src_comp == AUTOPILOT_COMPONENT_ID:
                    self.stats["replies"] += 1
                    replies.append(ActuatorReply(msg.time_usec, list(msg.controls), msg.mode, msg.flags))
                else:
                    self.stats["strangers"] += 1
                return
        elif addr in self.clients or len(self.clients) < MAX_CLIENTS:
            self.clients[addr] = now_s
        if mid == _MSG_HEARTBEAT:
            if src_comp != AUTOPILOT_COMPONENT_ID:  # a ground station, directly or through the autopilot
                self.pause.heartbeat((src_sys, src_comp), now_s)
        elif mid == _MSG_PARAM_REQUEST_LIST:
            self._param_list(msg, session, addr, now_s)
        elif mid == _MSG_PARAM_REQUEST_READ:
            self._param_read(msg, session, addr)
        elif mid == _MSG_PARAM_SET:
            self._param_set(msg, session, addr)
        elif mid == _MSG_COMMAND_LONG or mid == _MSG_COMMAND_INT:
            self._command(msg, mid == _MSG_COMMAND_INT, src_sys, src_comp, session, addr, now_s)

    def _targets_us(self, target_system: int, target_component: int) -> bool:
        return target_system in (0, self.system_id) and target_component in (0, self.component_id)

    # --- parameter protocol ------------------------------------------------------------------
    def _send_param(self, session, index: int, addr) -> None:
        params = session.params
        name = params.name_at(index)
        msg = self.mav.param_value_encode(
            name.encode(), float(params[name]), mavlink2.MAV_PARAM_TYPE_REAL32, len(params), index
        )
        self._reply(self._pack(msg), addr)

    def _param_list(self, msg, session, addr, now_s: float) -> None:
        if not self._targets_us(msg.target_system, msg.target_component):
            return
        if not self._param_lists.allows(now_s):
            self.stats["lists_refused"] += 1  # the requester asks again (QGC, MAVProxy do)
            return
        self._param_lists.spend()
        for i in range(len(session.params)):
            self._send_param(session, i, addr)

    @staticmethod
    def _param_name(raw) -> str:
        if isinstance(raw, bytes):
            raw = raw.decode("ascii", "replace")
        return raw.rstrip("\x00")

    def _param_read(self, msg, session, addr) -> None:
        if not self._targets_us(msg.target_system, msg.target_component):
            return
        direct = msg.target_component == self.component_id
        params = session.params
        try:
            if msg.param_index >= 0:
                index = params.index(params.name_at(msg.param_index))
            else:
                index = params.index(self._param_name(msg.param_id))
        except ParamError as exc:
            if direct:
                self.send_statustext(f"{exc}", to=addr)
            return
        self._send_param(session, index, addr)

    def _param_set(self, msg, session, addr) -> None:
        if not self._targets_us(msg.target_system, msg.target_component):
            return
        name = self._param_name(msg.param_id)
        params = session.params
        if name not in params:
            if msg.target_component == self.component_id:
                self.send_statustext(f"unknown parameter {name!r}", to=addr)
            return
        if self._refuse_change(f"PARAM_SET {name}", addr):
            self._send_param(session, params.index(name), addr)  # the value still in force
            return
        try:
            session.set_param(name, msg.param_value)
        except ParamError as exc:
            self.send_statustext(f"rejected {exc}", to=addr)
        self._send_param(session, params.index(name), addr)  # the value now in force

    # --- commands ----------------------------------------------------------------------------
    def _handler_error(self, what: str, exc: BaseException, now_s: float) -> None:
        self.stats["handler_errors"] += 1
        self.errors.report(what, exc, now_s)

    def _command(self, msg, is_int, src_sys, src_comp, session, addr, now_s: float = 0.0) -> None:
        if not self._targets_us(msg.target_system, msg.target_component):
            return
        direct = msg.target_component == self.component_id
        cmd = msg.command
        detail = 0  # COMMAND_ACK result_param2
        known = cmd in (MAV_CMD_DO_PAUSE_CONTINUE, MAV_CMD_SCHEDULE_SIM_CHANGE) or (
            cmd == MAV_CMD_INJECT_FAILURE and direct
        )
        if known and self._refuse_change(f"command {cmd}", addr):
            result = mavlink2.MAV_RESULT_DENIED
        elif known:
            try:
                if cmd == MAV_CMD_INJECT_FAILURE:
                    result, detail, reason = inject_failure(command_params(msg, is_int), session)
                    if reason:
                        self.send_statustext(reason, to=addr)
                    while session.messages:  # "failure injected: ..." to everyone now, also while paused
                        self.send_statustext(session.messages.pop(0))
                else:
                    result = self._known_command(
                        cmd, command_params(msg, is_int), session, addr, (src_sys, src_comp), now_s
                    )
            except Exception as exc:  # one ACK all the same; the exception to stderr only
                self._handler_error(f"command {cmd}", exc, now_s)
                self.send_statustext(f"command {cmd} failed: internal error", to=addr)
                result = mavlink2.MAV_RESULT_FAILED
        elif direct:
            result = mavlink2.MAV_RESULT_UNSUPPORTED
        else:
            return  # a broadcast command for someone else
        ack = self.mav.command_ack_encode(cmd, result, 0, detail, src_sys, src_comp)
        self._reply(self._pack(ack), addr)

    def _known_command(self, cmd: int, params: list, session, addr, src=None, now_s: float = 0.0) -> int:
        """DO_PAUSE_CONTINUE or the schedule command, ``params`` = param1..7 (None = NaN = unset);
        ``src``: the sender's (system, component), who owns a pause."""
        problem = param_problem(params)
        if problem is not None:
            self.send_statustext(f"command {cmd} denied: {problem}", to=addr)
            return mavlink2.MAV_RESULT_DENIED
        if cmd == MAV_CMD_SCHEDULE_SIM_CHANGE:
            return self._schedule(params, session, addr)
        p1 = params[0]
        if p1 == 0.0 or p1 == 1.0:
            session.set_paused(p1 == 0.0)
            if p1 == 0.0 and src is not None:
                self.pause.paused_by(src, now_s)
            else:
                self.pause.release()
            return mavlink2.MAV_RESULT_ACCEPTED
        self.send_statustext(f"DO_PAUSE_CONTINUE param1 must be 0 or 1, got {math.nan if p1 is None else p1}", to=addr)
        return mavlink2.MAV_RESULT_DENIED

    def _schedule(self, params: list, session, addr) -> int:
        index, value, t_s = (math.nan if p is None else p for p in params[:3])  # param3 NaN = now
        try:
            if not (math.isfinite(index) and index == int(index)):
                raise ParamError(f"MAV_CMD_USER_1 param1 must be a parameter index, got {index}")
            name = session.params.name_at(int(index))
            session.schedule(name, value, t_s)
        except ParamError as exc:
            self.send_statustext(f"schedule denied: {exc}", to=addr)
            return mavlink2.MAV_RESULT_DENIED
        return mavlink2.MAV_RESULT_ACCEPTED
