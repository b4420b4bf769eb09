"""The simulator's MAVLink 2 endpoint over UDP: the one module of ``simulator`` that speaks MAVLink.

Identity: system 1, component 25 (``MAV_COMP_ID_USER1``; MAVLink has no simulator id).
HEARTBEAT type ``MAV_TYPE_ONBOARD_CONTROLLER``, autopilot ``MAV_AUTOPILOT_INVALID`` so that no
client mistakes it for the vehicle.

Peers (UDP, one bound socket, no configured destination):
- the HIL peer (the autopilot) is the source address of the latest valid packet from
  component 1 (any message) or of any ``HIL_ACTUATOR_CONTROLS``: a restarted autopilot on a new
  port is followed at its first packet. It receives every exchange's state, truth and heartbeats.
  The autopilot must therefore write first (e.g. its 1 Hz HEARTBEAT to the sim port).
- every other sender is a client (ground tools): it gets answers to its requests, heartbeats,
  truth and ``ODOMETRY``/``HIL_STATE_QUATERNION`` at the truth rate, until 5 s of silence.

HIL link (docs/architecture.md, "The HIL link"): per exchange ``ODOMETRY``,
``HIL_STATE_QUATERNION``, ``HIL_SENSOR`` in that order with one ``time_usec``, the three frames
back to back in one datagram (clients get the first two likewise); the reply is one
``HIL_ACTUATOR_CONTROLS`` echoing it (``flags`` bit 1 = ideal-wrench layout). These four are
packed / unpacked by :mod:`simulator.hil_codec` (struct, byte-identical to pymavlink's frames);
a reply that is not one whole unsigned frame per datagram goes through pymavlink as everything
else does.

Truth for plots: ``NAMED_VALUE_FLOAT`` from component 25 (all names of one instant in one
datagram), ``time_boot_ms`` = simulated ms, names
in ``simulator.session.TRUTH_NAMES``: TRUE_MASS [kg], TETHER_N [N], TETHER_ON (0/1),
TETH_TAUT (0/1), ON_GROUND (0/1), THRUST_N [N].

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
- ``MAV_CMD_USER_1`` (31010), project command "schedule a SIM_* change at simulated time T":
  param1 = index of the SIM_* parameter in table order (``simulator.sim_params``: 0 SIM_MASS,
  1 SIM_DRAG_MU1, 2 SIM_DRAG_MU2, 3 SIM_TETHER, 4 SIM_TETHER_LEN, 5-7 SIM_WIND_N/E/D,
  8 SIM_SPEED, 9 SIM_GROUND), param2 = value, param3 = T [s] of simulated time (NaN = now).
  The change lands at the first physics step boundary with t >= T. ACCEPTED, or DENIED with a
  STATUSTEXT (bad index, value rejected by the parameter's range, T non-finite or in the past).
- anything else: ``MAV_RESULT_UNSUPPORTED``.

Robustness: each datagram is parsed on its own (the parser is reset after it, so a truncated
frame never swallows the next datagram); bad CRC, bad prefix, truncated frames and exceptions
from malformed bytes are counted in ``stats['dropped']`` and never propagate. At most
``MAX_DATAGRAMS_PER_POLL`` datagrams are read per poll so that a flood cannot stall the loop.
"""

from __future__ import annotations

import math
import select
import socket
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink2

from simulator.hil_codec import HilCodec
from simulator.hil_codec import codecs as hil_codecs
from simulator.sim_params import ParamError

SYSTEM_ID = 1
COMPONENT_ID = 25  # MAV_COMP_ID_USER1
AUTOPILOT_COMPONENT = 1
MAV_CMD_USER_1 = 31010
IDEAL_WRENCH_FLAG = 2  # HIL_ACTUATOR_CONTROLS.flags bit 1 (project's)
MAX_DATAGRAMS_PER_POLL = 256
CLIENT_TIMEOUT_S = 5.0
MAX_CLIENTS = 16
_G0 = 9.80665
_MILLI_G = 1000.0 / _G0
_SENSOR_FIELDS = 0x1FFF  # HIL_SENSOR.fields_updated: accel, gyro, mag, baro, temperature
_SEVERITY_WARNING = mavlink2.MAV_SEVERITY_WARNING
_NAN = float("nan")
_MSG_HIL_ACTUATOR_CONTROLS = mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
_MSG_PARAM_REQUEST_LIST = mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST
_MSG_PARAM_REQUEST_READ = mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_READ
_MSG_PARAM_SET = mavlink2.MAVLINK_MSG_ID_PARAM_SET
_MSG_COMMAND_LONG = mavlink2.MAVLINK_MSG_ID_COMMAND_LONG
_MSG_COMMAND_INT = mavlink2.MAVLINK_MSG_ID_COMMAND_INT


class ActuatorReply(NamedTuple):
    """One decoded HIL_ACTUATOR_CONTROLS: time_usec echoes the state it answers."""

    time_usec: int
    controls: list
    mode: int
    flags: int

    @property
    def ideal_wrench(self) -> bool:
        return bool(self.flags & IDEAL_WRENCH_FLAG)

    @property
    def armed(self) -> bool:
        return bool(self.mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)


def _int(value: float, lo: int, hi: int) -> int:
    """Round and clip into an integer field; NaN (a diverged plant) becomes 0, never an exception."""
    if value != value:
        return 0
    if value >= hi:
        return hi
    if value <= lo:
        return lo
    return int(round(value))


class SimLink:
    """UDP socket + MAVLink codec of the simulator. Knows nothing of physics or time.

    ``now_s`` arguments are the caller's monotonic wall-clock reading (for client expiry only).
    The ``session`` passed to :meth:`receive` provides ``params`` (ParamStore), ``set_param``,
    ``schedule``, ``set_paused`` and ``t_s`` (see ``simulator.session.Session``).
    """

    def __init__(self, sock: socket.socket, *, system_id: int = SYSTEM_ID, component_id: int = COMPONENT_ID):
        sock.setblocking(False)
        self.sock = sock
        self.system_id = system_id
        self.component_id = component_id
        self.mav = mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True  # bad frames become BAD_DATA messages, not exceptions
        self.hil_peer: tuple | None = None
        self.clients: dict[tuple, float] = {}
        self.stats = {"datagrams": 0, "messages": 0, "dropped": 0, "replies": 0, "sent": 0, "send_errors": 0}
        self._statustext_id = 0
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

    # --- pre-built messages: the HIL hot path packs with simulator.hil_codec -------------------
    def _prebuild(self) -> None:
        m = self.mav
        codec = hil_codecs(self.system_id, self.component_id)
        self._c_odom = codec["ODOMETRY"]
        self._c_hsq = codec["HIL_STATE_QUATERNION"]
        self._c_sensor = codec["HIL_SENSOR"]
        self._c_actuators = codec["HIL_ACTUATOR_CONTROLS"]  # decode only (the sender id is not checked)
        # ODOMETRY: time, pose, twist per exchange; the rest never changes (covariance unknown:
        # NaN in the first element, MAVLink's convention), so it is packed once.
        self._odom_head, rest = self._c_odom.split("pose_covariance")
        nan_first = [_NAN] + [0.0] * 20
        self._odom_rest = rest.pack(
            *nan_first,
            *nan_first,
            mavlink2.MAV_FRAME_LOCAL_NED,
            mavlink2.MAV_FRAME_BODY_FRD,
            0,
            mavlink2.MAV_ESTIMATOR_TYPE_UNKNOWN,
            100,
        )
        self._named: dict[str, object] = {}
        self._heartbeat = m.heartbeat_encode(
            mavlink2.MAV_TYPE_ONBOARD_CONTROLLER, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, mavlink2.MAV_STATE_ACTIVE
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

    def _broadcast(self, buf: bytes, include_clients: bool = True) -> None:
        if self.hil_peer is not None:
            self._sendto(buf, self.hil_peer)
        if include_clients:
            for addr in self.clients:
                if addr != self.hil_peer:
                    self._sendto(buf, addr)

    # --- sending ---------------------------------------------------------------------------
    def send_state(self, meas, to_clients: bool = False) -> None:
        """ODOMETRY, HIL_STATE_QUATERNION, HIL_SENSOR of one Measurement, same time_usec, in order."""
        if self.hil_peer is None and not (to_clients and self.clients):
            return
        t = meas.time_usec
        p, v, q, w = meas.position_ned_m, meas.velocity_ned_m_s, meas.q_wxyz, meas.omega_frd_rad_s
        qw, qx, qy, qz = q
        wx, wy, wz = w
        vb = meas.vel_frd_m_s
        a = meas.accel_frd_m_s2
        ax, ay, az = a
        g = meas.gyro_frd_rad_s
        mg = meas.mag_frd_gauss
        mav = self.mav
        seq = mav.seq
        mav.seq = (seq + 3) & 0xFF
        b_odom = self._c_odom.frame_payload(
            seq,
            self._odom_head.pack(t, p[0], p[1], p[2], qw, qx, qy, qz, vb[0], vb[1], vb[2], wx, wy, wz)
            + self._odom_rest,
        )
        airspeed = _int(meas.airspeed_m_s * 100.0, 0, 65535)
        b_hsq = self._c_hsq.pack(
            seq + 1,
            t,
            qw,
            qx,
            qy,
            qz,
            wx,
            wy,
            wz,
            _int(meas.lat_deg * 1e7, -900000000, 900000000),
            _int(meas.lon_deg * 1e7, -1800000000, 1800000000),
            _int(meas.alt_m * 1000.0, -2147483648, 2147483647),
            _int(v[0] * 100.0, -32768, 32767),
            _int(v[1] * 100.0, -32768, 32767),
            _int(v[2] * 100.0, -32768, 32767),
            airspeed,
            airspeed,
            _int(ax * _MILLI_G, -32768, 32767),
            _int(ay * _MILLI_G, -32768, 32767),
            _int(az * _MILLI_G, -32768, 32767),
        )
        b_sensor = self._c_sensor.pack(
            seq + 2,
            t,
            ax,
            ay,
            az,
            g[0],
            g[1],
            g[2],
            mg[0],
            mg[1],
            mg[2],
            meas.abs_pressure_hpa,
            0.0,
            meas.pressure_alt_m,
            meas.temperature_c,
            _SENSOR_FIELDS,
            0,
        )
        # One datagram per destination, the frames in contract order: one send here and one
        # wake-up of the autopilot per exchange instead of three.
        if self.hil_peer is not None:
            self._sendto(b_odom + b_hsq + b_sensor, self.hil_peer)
        if to_clients:
            pose = None
            for addr in self.clients:
                if addr != self.hil_peer:
                    if pose is None:
                        pose = b_odom + b_hsq
                    self._sendto(pose, addr)

    def send_truth(self, time_boot_ms: int, pairs) -> None:
        """NAMED_VALUE_FLOAT per (name, value) to the HIL peer and every client."""
        if self.hil_peer is None and not self.clients:
            return
        t = time_boot_ms & 0xFFFFFFFF
        bufs = []
        for name, value in pairs:
            msg = self._named.get(name)
            if msg is None:
                msg = self._named[name] = self.mav.named_value_float_encode(0, name.encode()[:10], 0.0)
            msg.time_boot_ms = t
            msg.value = value
            bufs.append(self._pack(msg))
        if bufs:
            self._broadcast(b"".join(bufs))  # all names in one datagram (well below any MTU)

    def send_heartbeat(self, now_s: float) -> None:
        """HEARTBEAT to everyone known; forgets clients silent for CLIENT_TIMEOUT_S."""
        for addr in [a for a, seen in self.clients.items() if now_s - seen > CLIENT_TIMEOUT_S]:
            del self.clients[addr]
        self._broadcast(self._pack(self._heartbeat))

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
                self._sendto(buf, to)

    # --- receiving -------------------------------------------------------------------------
    def receive(self, timeout_s: float, now_s: float, session) -> list[ActuatorReply]:
        """Wait up to timeout_s for datagrams, handle all that are queued (at most
        MAX_DATAGRAMS_PER_POLL), and return the HIL_ACTUATOR_CONTROLS among them, in order."""
        replies: list[ActuatorReply] = []
        sock = self.sock
        if timeout_s > 0.0:
            try:
                ready, _, _ = select.select((sock,), (), (), timeout_s)
            except InterruptedError:  # a signal: let the loop look at its stop flag
                return replies
            if not ready:
                return replies
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = sock.recvfrom(65536)
            except BlockingIOError:
                break
            except OSError:  # e.g. ICMP port unreachable reported by the kernel: not ours to fix
                continue
            self.stats["datagrams"] += 1
            self._datagram(data, addr, now_s, session, replies)
        return replies

    def _reset_parser(self) -> None:
        mav = self.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
        mav.have_prefix_error = False

    def _datagram(self, data: bytes, addr, now_s: float, session, replies: list) -> None:
        if HilCodec.frame_msgid(data) == _MSG_HIL_ACTUATOR_CONTROLS:
            # the hot path: one whole unsigned frame per datagram, decoded without pymavlink
            values = self._c_actuators.unpack(data)
            if values is None:  # bad CRC
                self.stats["dropped"] += 1
                return
            if data[5] == self.system_id and data[6] == self.component_id:
                return  # our own packet looped back
            self.stats["messages"] += 1
            self._on_actuators(values[0], list(values[2:18]), values[18], values[1], addr, replies)
            return
        mav = self.mav
        try:
            msgs = mav.parse_buffer(data)
        except Exception:  # malformed bytes must never reach the loop
            msgs = None
            self.stats["dropped"] += 1
            self._reset_parser()
        if mav.buf_len() > 0:  # a truncated frame: drop it with its datagram
            self.stats["dropped"] += 1
            self._reset_parser()
        if not msgs:
            return
        for msg in msgs:
            mid = msg.get_msgId()
            if mid < 0:  # BAD_DATA (bad CRC, prefix, length) or UNKNOWN
                if mid == -1:
                    self.stats["dropped"] += 1
                continue
            src_sys, src_comp = msg.get_srcSystem(), msg.get_srcComponent()
            if src_sys == self.system_id and src_comp == self.component_id:
                continue  # our own packet looped back
            self.stats["messages"] += 1
            try:
                self._message(mid, msg, src_sys, src_comp, addr, now_s, session, replies)
            except Exception as exc:  # a handler bug must not kill the simulator; say so
                self.stats["dropped"] += 1
                self.send_statustext(f"error handling {msg.get_type()}: {exc}", to=addr)

    def _message(self, mid, msg, src_sys, src_comp, addr, now_s, session, replies) -> None:
        if mid == _MSG_HIL_ACTUATOR_CONTROLS:
            self._on_actuators(msg.time_usec, msg.controls, msg.mode, msg.flags, addr, replies)
            return
        if src_comp == AUTOPILOT_COMPONENT:
            if self.hil_peer != addr:
                self.clients.pop(addr, None)
            self.hil_peer = addr
        elif addr != self.hil_peer:
            if addr in self.clients or len(self.clients) < MAX_CLIENTS:
                self.clients[addr] = now_s
        if mid == _MSG_PARAM_REQUEST_LIST:
            if self._targets_us(msg.target_system, msg.target_component):
                for i in range(len(session.params)):
                    self._send_param(session, i, addr)
        elif mid == _MSG_PARAM_REQUEST_READ:
            self._param_read(msg, session, addr)
        elif mid == _MSG_PARAM_SET:
            self._param_set(msg, session, addr)
        elif mid == _MSG_COMMAND_LONG or mid == _MSG_COMMAND_INT:
            self._command(msg, mid == _MSG_COMMAND_INT, src_sys, src_comp, session, addr)

    def _on_actuators(self, time_usec, controls, mode, flags, addr, replies) -> None:
        self.hil_peer = addr
        self.clients.pop(addr, None)
        self.stats["replies"] += 1
        replies.append(ActuatorReply(time_usec, controls, mode, flags))

    def _targets_us(self, target_system: int, target_component: int) -> bool:
        return target_system in (0, self.system_id) and target_component in (0, self.component_id)

    # --- parameter protocol ------------------------------------------------------------------
    def _send_param(self, session, index: int, addr) -> None:
        params = session.params
        name = params.name_at(index)
        msg = self.mav.param_value_encode(
            name.encode(), float(params[name]), mavlink2.MAV_PARAM_TYPE_REAL32, len(params), index
        )
        self._sendto(self._pack(msg), addr)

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
        try:
            session.set_param(name, msg.param_value)
        except ParamError as exc:
            self.send_statustext(f"rejected {exc}", to=addr)
        self._send_param(session, params.index(name), addr)  # the value now in force

    # --- commands ----------------------------------------------------------------------------
    def _command(self, msg, is_int, src_sys, src_comp, session, addr) -> None:
        if not self._targets_us(msg.target_system, msg.target_component):
            return
        direct = msg.target_component == self.component_id
        cmd = msg.command
        if cmd == mavlink2.MAV_CMD_DO_PAUSE_CONTINUE:
            p1 = msg.param1
            if p1 == 0.0 or p1 == 1.0:
                session.set_paused(p1 == 0.0)
                result = mavlink2.MAV_RESULT_ACCEPTED
            else:
                self.send_statustext(f"DO_PAUSE_CONTINUE param1 must be 0 or 1, got {p1}", to=addr)
                result = mavlink2.MAV_RESULT_DENIED
        elif cmd == MAV_CMD_USER_1:
            result = self._schedule(msg, session, addr)
        elif direct:
            result = mavlink2.MAV_RESULT_UNSUPPORTED
        else:
            return  # a broadcast command for someone else
        ack = self.mav.command_ack_encode(cmd, result, 0, 0, src_sys, src_comp)
        self._sendto(self._pack(ack), addr)

    def _schedule(self, msg, session, addr) -> int:
        params = session.params
        index, value, t_s = msg.param1, msg.param2, msg.param3
        try:
            if not (math.isfinite(index) and index == int(index)):
                raise ParamError(f"MAV_CMD_USER_1 param1 must be a parameter index, got {index}")
            name = params.name_at(int(index))
            session.schedule(name, value, t_s)
        except ParamError as exc:
            self.send_statustext(f"schedule denied: {exc}", to=addr)
            return mavlink2.MAV_RESULT_DENIED
        return mavlink2.MAV_RESULT_ACCEPTED
