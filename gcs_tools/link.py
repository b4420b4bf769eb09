"""The ground station's MAVLink 2 link: the ONE module of ``gcs_tools`` that speaks MAVLink.

A :class:`GcsLink` wraps a pymavlink ``mavutil`` connection (any URL it knows: ``udpin:``,
``udpout:``, ``tcp:``, serial), identifies itself as system 255, component 190 (a GCS), sends a
HEARTBEAT every second while it is used, and gives the operations the ``sitl-gcs`` commands need:

- :meth:`GcsLink.wait_heartbeat`: the autopilot's (system 1, component 1) HEARTBEAT, with a timeout;
- :meth:`GcsLink.command_long`: COMMAND_LONG with COMMAND_ACK handling and retries (``confirmation``
  counts the retries, MAVLink's rule); ``MAV_RESULT_IN_PROGRESS`` keeps waiting;
- :meth:`GcsLink.param_get` / :meth:`GcsLink.param_set`: the parameter protocol on the autopilot
  (component 1) or on the simulator (component 25), which the autopilot routes; integer
  parameters of the autopilot are sent bytewise (PX4's convention, ``MAV_PARAM_TYPE_INT32``);
- :meth:`GcsLink.set_message_interval` (MAV_CMD_SET_MESSAGE_INTERVAL);
- :meth:`GcsLink.send_setpoints`: SET_POSITION_TARGET_LOCAL_NED, several per datagram on UDP, with
  a PING round trip every ``chunk`` messages as flow control (the PING answer proves that the
  autopilot has read everything sent before it, so an upload cannot overflow its socket);
- :meth:`GcsLink.recv` / :meth:`GcsLink.pump`: the receive loop; the latest message of each type
  per (system, component) is kept in :attr:`GcsLink.latest`, STATUSTEXTs in
  :attr:`GcsLink.statustexts`; every received and sent message can go to a ``.tlog``.

Errors are :class:`LinkError` with a message for the operator (never a bare socket error).
Wall-clock waits use the injected ``clock`` (``time.monotonic`` by default).
"""

from __future__ import annotations

import collections
import math
import os
import select
import socket
import struct
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink's import: MAVLink 2 framing

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from sitl_common.hil import AUTOPILOT_COMPONENT_ID, DEFAULT_SYSTEM_ID, SIM_COMPONENT_ID  # noqa: E402
from sitl_common.px4 import (  # noqa: E402
    FORCE_ARM_MAGIC,
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    PX4_SUB_AUTO_LAND,
    PX4_SUB_AUTO_LOITER,
    decode_param_value,
    encode_param_value,
    is_int_param_type,
    main_sub,
    mode_name,
)
from sitl_common.sim_commands import MAV_CMD_SCHEDULE_SIM_CHANGE  # noqa: E402

DEFAULT_URL = "udpin:127.0.0.1:14550"
GCS_SYSTEM, GCS_COMPONENT = 255, 190  # MAV_COMP_ID_MISSIONPLANNER
AUTOPILOT = (DEFAULT_SYSTEM_ID, AUTOPILOT_COMPONENT_ID)
SIMULATOR = (DEFAULT_SYSTEM_ID, SIM_COMPONENT_ID)
MAV_CMD_USER_1 = MAV_CMD_SCHEDULE_SIM_CHANGE  # the simulator's "schedule a SIM_* change at simulated time T"
FORCE_ARM = FORCE_ARM_MAGIC
HEARTBEAT_PERIOD_S = 1.0
ACK_TIMEOUT_S = 0.5
RETRIES = 4
RESULT_NAMES = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
}


_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux
_TIMESPEC = struct.Struct("qq")


def _kernel_time(ancillary) -> float:
    """The SO_TIMESTAMPNS receive time [s since the epoch] in a recvmsg ancillary list, else now."""
    for level, kind, payload in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(payload) >= 16:
            sec, nsec = _TIMESPEC.unpack(payload[:16])
            return sec + nsec * 1e-9
    return time.time()


class LinkError(RuntimeError):
    """A MAVLink operation failed; the message says what and why (for the operator)."""


class CommandFailed(LinkError):
    """A command was answered with a result other than ACCEPTED."""

    def __init__(self, message: str, result: int):
        super().__init__(message)
        self.result = result


px4_mode = main_sub  # (main, sub) of a PX4 custom_mode
decode_param = decode_param_value


def encode_int_param(value: int) -> float:
    """An int32 as the float whose bytes it is (PARAM_SET of a MAV_PARAM_TYPE_INT32)."""
    return encode_param_value(value, True)


class TlogSink:
    """``.tlog`` (8-byte big-endian unix microseconds + raw packet per message), as mavlogdump reads."""

    def __init__(self, path: str | Path, unix_us: Callable[[], int] = lambda: time.time_ns() // 1000):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb", buffering=1 << 16)
        self._unix_us = unix_us
        self.messages = 0

    def write(self, buf: bytes) -> None:
        if self._f is not None:
            self._f.write(struct.pack(">Q", self._unix_us()) + bytes(buf))
            self.messages += 1

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None


class GcsLink:
    """See the module docstring. Use :meth:`open` (or the constructor with a mavutil connection).

    Args:
        conn: a pymavlink ``mavutil`` connection.
        clock: monotonic wall clock [s] for timeouts and heartbeats.
        sleep: the matching sleep (tests may inject both).
    """

    def __init__(
        self,
        conn,
        url: str = "",
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        self.conn = conn
        self.url = url
        self.clock = clock
        self.sleep = sleep
        self.mav = conn.mav
        self.latest: dict[tuple[str, int, int], object] = {}
        self.statustexts: collections.deque = collections.deque(maxlen=200)
        self.handlers: list[Callable[[object], None]] = []
        self.tlog: TlogSink | None = None
        self.received = 0
        self.skip_ids: set[int] = set()  # message ids not decoded (still logged)
        self.throttle_s: dict[int, float] = {}  # message id -> decode at most once per this [s]
        self._next_decode: dict[int, float] = {}
        self._pending: collections.deque = collections.deque()
        self._udp = isinstance(conn, mavutil.mavudp)
        self.send_heartbeats = True  # our 1 Hz HEARTBEAT while the link is used
        self.kernel_timestamps = False
        self.rx_wall_s = math.nan  # wall time [s since the epoch] the latest datagram arrived
        self._next_heartbeat = -math.inf
        self._ping_seq = 0

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(
        cls,
        url: str = DEFAULT_URL,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        source_system: int = GCS_SYSTEM,
        source_component: int = GCS_COMPONENT,
        kernel_timestamps: bool = False,
    ) -> GcsLink:
        """Open ``url`` (LinkError naming it when that fails). Does not wait for anyone.

        ``kernel_timestamps`` (UDP): :attr:`rx_wall_s` is the kernel's receive time of each
        datagram (SO_TIMESTAMPNS) rather than the time it was read, for timing measurements."""
        if not isinstance(url, str) or ":" not in url:
            raise LinkError(f"--connect {url!r}: expected a pymavlink URL such as {DEFAULT_URL}")
        kind = url.split(":", 1)[0]
        if kind not in ("udpin", "udpout", "udp", "udpbcast", "tcp", "tcpin") and not url.startswith("/dev/"):
            raise LinkError(f"--connect {url!r}: unknown link type {kind!r} (udpin:, udpout:, tcp:, tcpin:)")
        try:
            conn = mavutil.mavlink_connection(
                url, source_system=source_system, source_component=source_component, dialect="common",
                autoreconnect=False,
            )  # fmt: skip
        except Exception as exc:  # socket errors, bad host names, busy ports
            raise LinkError(f"cannot open {url}: {exc}") from None
        conn.mav.robust_parsing = True
        link = cls(conn, url, clock=clock, sleep=sleep)
        if kernel_timestamps and link._udp:
            conn.port.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
            conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
            link.kernel_timestamps = True
        return link

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
            self.tlog = None
        try:
            self.conn.close()
        except Exception:
            pass

    def __enter__(self) -> GcsLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ sending
    def _send(self, msg) -> None:
        self.conn.mav.send(msg)
        if self.tlog is not None:
            self.tlog.write(msg.get_msgbuf())

    def send_raw(self, buf: bytes) -> None:
        try:
            self.conn.write(buf)
        except OSError as exc:
            raise LinkError(f"{self.url}: send failed: {exc}") from None

    def heartbeat(self, force: bool = False) -> None:
        """A GCS HEARTBEAT at most once per second (keeps the autopilot's datalink alive)."""
        now = self.clock()
        if force or (self.send_heartbeats and now >= self._next_heartbeat):
            self._next_heartbeat = now + HEARTBEAT_PERIOD_S
            try:
                self._send(
                    self.mav.heartbeat_encode(
                        mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, mavlink2.MAV_STATE_ACTIVE
                    )
                )
            except OSError:
                pass  # udpin before the peer is known: nobody to send to yet

    # ------------------------------------------------------------------ receiving
    def _read_udp(self) -> bool:
        """One datagram into the pending queue (UDP fast path: frames whose message id is in
        :attr:`skip_ids`, or throttled by :attr:`throttle_s`, are logged but not decoded)."""
        conn = self.conn
        try:
            if self.kernel_timestamps:
                data, anc, _flags, addr = conn.port.recvmsg(65536, 64)
                self.rx_wall_s = _kernel_time(anc)
            else:
                data, addr = conn.port.recvfrom(65536)
                self.rx_wall_s = time.time()
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:  # ICMP port unreachable from an earlier send: not ours to fix
            return False
        if conn.udp_server:
            conn.clients.add(addr)
            conn.clients_last_alive[addr] = time.time()
        n, i = len(data), 0
        while i + 8 <= n:
            magic = data[i]
            if magic == 0xFD and i + 10 <= n:
                length = 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
                mid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
            elif magic == 0xFE:
                length = 8 + data[i + 1]
                mid = data[i + 5]
            else:
                break  # not MAVLink: drop the rest of the datagram
            frame = data[i : i + length]
            i += length
            if len(frame) < length:
                break
            if self.tlog is not None:
                self.tlog.write(frame)
            self.received += 1
            if mid in self.skip_ids:
                continue
            every = self.throttle_s.get(mid)
            if every is not None:
                now = self.clock()
                if now < self._next_decode.get(mid, -math.inf):
                    continue
                self._next_decode[mid] = now + every
            try:
                msg = self.mav.decode(bytearray(frame))
            except Exception:
                continue
            self._pending.append(msg)
        return True

    def recv(self, timeout_s: float = 0.0):
        """One message (or None after ``timeout_s``); keeps :attr:`latest` and the tlog."""
        deadline = self.clock() + timeout_s
        while True:
            self.heartbeat()
            if not self._pending and self._udp:
                for _ in range(256):  # bounded: a flood of skipped messages must not starve the caller
                    if not self._read_udp() or self._pending:
                        break
            if self._pending:
                msg = self._pending.popleft()
                self._note(msg)
                return msg
            if not self._udp:
                try:
                    msg = self.conn.recv_msg()
                except OSError:
                    msg = None
                if msg is not None and msg.get_type() != "BAD_DATA":
                    self.received += 1
                    if self.tlog is not None:
                        self.tlog.write(msg.get_msgbuf())
                    self._note(msg)
                    return msg
            remaining = deadline - self.clock()
            if remaining <= 0:
                return None
            self._wait_readable(min(remaining, 0.01))

    def _wait_readable(self, timeout_s: float) -> None:
        if self._udp:
            try:
                select.select([self.conn.port], [], [], timeout_s)
            except (InterruptedError, OSError, ValueError):
                pass
        else:
            self.sleep(min(timeout_s, 0.002))

    def _note(self, msg) -> None:
        t = msg.get_type()
        self.latest[(t, msg.get_srcSystem(), msg.get_srcComponent())] = msg
        if t == "STATUSTEXT":
            text = str(msg.text).rstrip("\x00")
            sid = int(getattr(msg, "id", 0) or 0)
            last = self.statustexts[-1] if self.statustexts else None
            if sid and last is not None and last[3] == sid and last[0] == msg.get_srcComponent():
                self.statustexts[-1] = (last[0], last[1], last[2] + text, sid)  # chunks of one long text
            else:
                self.statustexts.append((msg.get_srcComponent(), int(msg.severity), text, sid))
        for handler in self.handlers:
            handler(msg)

    def pump(self, duration_s: float = 0.0, max_messages: int = 100000) -> int:
        """Handle what arrives for ``duration_s`` (0: only what is queued); returns the count."""
        n = 0
        deadline = self.clock() + duration_s
        while n < max_messages:
            msg = self.recv(0.0)
            if msg is None:
                remaining = deadline - self.clock()
                if remaining <= 0:
                    break
                self._wait_readable(min(remaining, 0.01))
                continue
            n += 1
        return n

    def wait_for(self, predicate: Callable[[object], bool], timeout_s: float, what: str = "a message"):
        """The first message with ``predicate(msg)``; LinkError after ``timeout_s``."""
        deadline = self.clock() + timeout_s
        while True:
            remaining = deadline - self.clock()
            if remaining <= 0:
                raise LinkError(f"no {what} within {timeout_s:g} s on {self.url}")
            msg = self.recv(min(remaining, 0.05))
            if msg is not None and predicate(msg):
                return msg

    def get(self, msg_type: str, component: tuple[int, int] = AUTOPILOT):
        return self.latest.get((msg_type, component[0], component[1]))

    def wait_heartbeat(self, timeout_s: float = 10.0, component: tuple[int, int] = AUTOPILOT):
        """The HEARTBEAT of ``component`` (default the autopilot, 1/1)."""
        try:
            return self.wait_for(
                lambda m: m.get_type() == "HEARTBEAT" and (m.get_srcSystem(), m.get_srcComponent()) == component,
                timeout_s,
                f"HEARTBEAT from system {component[0]} component "
                f"{component[1]} (is the autopilot running and sending to this address?)",
            )
        except LinkError as exc:
            raise LinkError(str(exc)) from None

    def recent_statustext(self, since: int = 0) -> str:
        items = list(self.statustexts)[since:]
        return "; ".join(item[2] for item in items)

    # ------------------------------------------------------------------ commands
    def command_long(
        self,
        command: int,
        params: Sequence[float] = (),
        *,
        target: tuple[int, int] = AUTOPILOT,
        timeout_s: float = ACK_TIMEOUT_S,
        retries: int = RETRIES,
        check: bool = True,
    ) -> int:
        """COMMAND_LONG, resent up to ``retries`` times; returns the MAV_RESULT.

        Raises LinkError when no COMMAND_ACK comes, CommandFailed (with the autopilot's
        STATUSTEXT reason) when ``check`` and the result is not ACCEPTED.
        """
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        name = mavlink2.enums["MAV_CMD"][command].name if command in mavlink2.enums["MAV_CMD"] else str(command)
        texts0 = len(self.statustexts)
        for attempt in range(retries + 1):
            self._send(self.mav.command_long_encode(target[0], target[1], command, attempt, *p[:7]))
            deadline = self.clock() + timeout_s
            while True:
                remaining = deadline - self.clock()
                if remaining <= 0:
                    break
                msg = self.recv(min(remaining, 0.05))
                if (
                    msg is None
                    or msg.get_type() != "COMMAND_ACK"
                    or msg.command != command
                    or (msg.get_srcSystem(), msg.get_srcComponent()) != target
                ):
                    continue
                if msg.result == mavlink2.MAV_RESULT_IN_PROGRESS:
                    deadline = self.clock() + timeout_s
                    continue
                result = int(msg.result)
                if check and result != mavlink2.MAV_RESULT_ACCEPTED:
                    self.pump(0.05)  # the reason follows the ACK as a STATUSTEXT
                    why = self.recent_statustext(texts0)
                    raise CommandFailed(
                        f"{name} {RESULT_NAMES.get(result, result)}" + (f": {why}" if why else ""), result
                    )
                return result
        raise LinkError(
            f"{name}: no COMMAND_ACK from {target[0]}/{target[1]} after {retries + 1} tries ({timeout_s:g} s each)"
        )

    def arm(self, force: bool = False) -> None:
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, FORCE_ARM if force else 0))

    def disarm(self, force: bool = False) -> None:
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (0, FORCE_ARM if force else 0))

    def set_mode(self, main: int, sub: int = 0) -> None:
        """MAV_CMD_DO_SET_MODE with PX4's main/sub mode (base mode: custom mode enabled)."""
        self.command_long(mavlink2.MAV_CMD_DO_SET_MODE, (mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub))

    def takeoff(self, altitude_m: float) -> None:
        self.command_long(mavlink2.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, math.nan, math.nan, altitude_m))

    def set_message_interval(self, msg_id: int, rate_hz: float) -> None:
        """Stream ``msg_id`` at ``rate_hz`` (<= 0: off) on the autopilot's clock."""
        interval = -1.0 if rate_hz <= 0 else 1e6 / rate_hz
        self.command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, interval))

    def pause_simulator(self, paused: bool, **kw) -> int:
        """MAV_CMD_DO_PAUSE_CONTINUE to the simulator (component 25), routed by the autopilot."""
        return self.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, (0 if paused else 1,), target=SIMULATOR, **kw)

    def schedule_sim_change(self, index: int, value: float, t_s: float) -> None:
        """The simulator's MAV_CMD_USER_1: SIM_* parameter ``index`` = value at simulated time t_s."""
        self.command_long(MAV_CMD_USER_1, (index, value, t_s), target=SIMULATOR)

    # ------------------------------------------------------------------ parameters
    def _wait_param(self, name: str, target: tuple[int, int], timeout_s: float):
        def match(m):
            return (
                m.get_type() == "PARAM_VALUE"
                and (m.get_srcSystem(), m.get_srcComponent()) == target
                and str(m.param_id).rstrip("\x00") == name
            )

        try:
            return self.wait_for(match, timeout_s, f"PARAM_VALUE {name}")
        except LinkError:
            return None

    def param_get(
        self,
        name: str,
        *,
        target: tuple[int, int] = AUTOPILOT,
        timeout_s: float = ACK_TIMEOUT_S,
        retries: int = RETRIES,
    ) -> float:
        """The value of parameter ``name`` on ``target``; LinkError when it never answers."""
        name = name.upper()
        texts0 = len(self.statustexts)
        for _ in range(retries + 1):
            self._send(self.mav.param_request_read_encode(target[0], target[1], name.encode(), -1))
            msg = self._wait_param(name, target, timeout_s)
            if msg is not None:
                return decode_param(msg.param_value, msg.param_type)
        why = self.recent_statustext(texts0)
        raise LinkError(f"parameter {name} on {target[0]}/{target[1]}: no answer" + (f" ({why})" if why else ""))

    def param_set(
        self,
        name: str,
        value: float,
        *,
        target: tuple[int, int] = AUTOPILOT,
        is_int: bool | None = None,
        timeout_s: float = ACK_TIMEOUT_S,
        retries: int = RETRIES,
    ) -> float:
        """Set ``name`` = ``value`` on ``target`` and return the value now in force.

        ``is_int`` None: asks the component for the parameter's type first. Raises LinkError when
        the component never answers, or rejected the value (the reason from its STATUSTEXT).
        """
        name = name.upper()
        if is_int is None:
            is_int = False
            if target == AUTOPILOT:
                self._send(self.mav.param_request_read_encode(target[0], target[1], name.encode(), -1))
                msg = self._wait_param(name, target, timeout_s * 2)
                if msg is None:
                    raise LinkError(
                        f"parameter {name} on {target[0]}/{target[1]}: unknown or no answer"
                        + (f" ({self.recent_statustext()})" if self.statustexts else "")
                    )
                is_int = is_int_param_type(msg.param_type)
        if is_int:
            if float(value) != int(value):
                raise LinkError(f"parameter {name} is an integer, got {value}")
            raw, ptype = encode_int_param(int(value)), mavlink2.MAV_PARAM_TYPE_INT32
        else:
            raw, ptype = float(value), mavlink2.MAV_PARAM_TYPE_REAL32
        texts0 = len(self.statustexts)
        for _ in range(retries + 1):
            self._send(self.mav.param_set_encode(target[0], target[1], name.encode(), raw, ptype))
            msg = self._wait_param(name, target, timeout_s)
            if msg is None:
                continue
            got = decode_param(msg.param_value, msg.param_type)
            want = float(int(value)) if is_int else float(value)
            if got == want or abs(got - want) <= 1e-6 * max(1.0, abs(want)):
                return got
            self.pump(0.05)
            why = self.recent_statustext(texts0)
            raise LinkError(f"parameter {name} = {value:g} rejected (still {got:g})" + (f": {why}" if why else ""))
        raise LinkError(f"parameter {name} on {target[0]}/{target[1]}: no answer to PARAM_SET")

    # ------------------------------------------------------------------ offboard
    def setpoint_msg(
        self,
        time_boot_ms: int,
        position_ned_m,
        velocity_ned_m_s=None,
        acceleration_ned_m_s2=None,
        yaw_rad: float = 0.0,
        target: tuple[int, int] = AUTOPILOT,
    ):
        """One SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED); missing vectors are ignored in type_mask."""
        mask = mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
        v = velocity_ned_m_s if velocity_ned_m_s is not None else (0.0, 0.0, 0.0)
        a = acceleration_ned_m_s2 if acceleration_ned_m_s2 is not None else (0.0, 0.0, 0.0)
        if velocity_ned_m_s is None:
            mask |= (
                mavlink2.POSITION_TARGET_TYPEMASK_VX_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_VY_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_VZ_IGNORE
            )
        if acceleration_ned_m_s2 is None:
            mask |= (
                mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_AZ_IGNORE
            )
        p = position_ned_m
        return self.mav.set_position_target_local_ned_encode(
            int(time_boot_ms) & 0xFFFFFFFF,
            target[0],
            target[1],
            mavlink2.MAV_FRAME_LOCAL_NED,
            mask,
            float(p[0]),
            float(p[1]),
            float(p[2]),
            float(v[0]),
            float(v[1]),
            float(v[2]),
            float(a[0]),
            float(a[1]),
            float(a[2]),
            float(yaw_rad),
            0.0,
        )

    def send_setpoint(self, *args, **kwargs) -> None:
        self._send(self.setpoint_msg(*args, **kwargs))

    def ping(self, timeout_s: float = 1.0) -> bool:
        """PING the autopilot and wait for its answer: True when everything sent before was read."""
        self._ping_seq = (self._ping_seq + 1) & 0xFFFFFFFF
        seq = self._ping_seq
        self._send(self.mav.ping_encode(int(self.clock() * 1e6), seq, 0, 0))
        try:
            self.wait_for(
                lambda m: m.get_type() == "PING" and m.seq == seq and m.target_system == GCS_SYSTEM,
                timeout_s,
                "PING answer",
            )
            return True
        except LinkError:
            return False

    def send_setpoints(
        self, msgs: Iterable, *, per_datagram: int = 16, chunk: int = 512, progress: Callable[[int], None] | None = None
    ) -> int:
        """Send many setpoints quickly and losslessly (see the module docstring); returns the count.

        On a UDP link ``per_datagram`` messages share a datagram; after every ``chunk`` messages a
        PING round trip waits until the autopilot has read them. LinkError if it stops answering.
        """
        packed = hasattr(self.conn, "port") and self.url.startswith("udp")
        batch: list[bytes] = []
        sent = 0
        lost_pings = 0

        def flush():
            if batch:
                if packed:
                    self.send_raw(b"".join(batch))
                else:
                    for b in batch:
                        self.send_raw(b)
                batch.clear()

        for msg in msgs:
            buf = msg.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) & 0xFF
            if self.tlog is not None:
                self.tlog.write(buf)
            batch.append(buf)
            sent += 1
            if len(batch) >= per_datagram:
                flush()
            if sent % chunk == 0:
                flush()
                if not self.ping():
                    lost_pings += 1
                    if lost_pings >= 3:
                        raise LinkError(f"upload: the autopilot stopped answering PING after {sent} setpoints")
                if progress is not None:
                    progress(sent)
        flush()
        if not self.ping(2.0):
            raise LinkError(f"upload: no PING answer after the last of {sent} setpoints")
        if progress is not None:
            progress(sent)
        return sent


def open_autopilot(url: str = DEFAULT_URL, timeout_s: float = 10.0) -> GcsLink:
    """Open ``url`` and wait for the autopilot's heartbeat; LinkError (link closed) otherwise."""
    link = GcsLink.open(url)
    try:
        link.wait_heartbeat(timeout_s)
    except LinkError:
        link.close()
        raise
    link.heartbeat(force=True)
    return link


__all__ = [
    "GcsLink",
    "LinkError",
    "CommandFailed",
    "TlogSink",
    "open_autopilot",
    "DEFAULT_URL",
    "AUTOPILOT",
    "SIMULATOR",
    "MAV_CMD_USER_1",
    "mode_name",
    "px4_mode",
    "decode_param",
    "encode_int_param",
    "mavlink2",
    "PX4_MAIN_OFFBOARD",
    "PX4_MAIN_AUTO",
    "PX4_SUB_AUTO_LOITER",
    "PX4_SUB_AUTO_LAND",
]
