"""The ground station's MAVLink connection: opening a pymavlink URL, the receive loop (UDP fast
path, latest message per (type, system, component), STATUSTEXTs, the .tlog), the 1 Hz HEARTBEAT,
waits with timeouts, MAVLink 2 signing (:meth:`Transport.enable_signing`). :class:`gcs_tools.link.GcsLink`
adds the vehicle operations."""

from __future__ import annotations

import collections
import math
import os
import select
import socket
import struct
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink's import: MAVLink 2 framing

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

import sitl_common.mavlink_messages  # noqa: E402, F401  (PROTOCOL_VERSION, AVAILABLE_MODES, CURRENT_MODE decoded)
from gcs_tools.link.tables import LatestTable, StatusTexts, VehicleTable  # noqa: E402
from sitl_common import signing as sg  # noqa: E402
from sitl_common.hil import AUTOPILOT_COMPONENT_ID, DEFAULT_SYSTEM_ID, SIM_COMPONENT_ID  # noqa: E402
from sitl_common.px4 import (  # noqa: E402
    FORCE_ARM_MAGIC,
    decode_param_value,
    encode_param_value,
    main_sub,
)
from sitl_common.sim_commands import MAV_CMD_SCHEDULE_SIM_CHANGE  # noqa: E402

GCS_LOCAL_PORT = 18570  # the autopilot's GCS link listens here (+ its -i N)


def autopilot_url(instance: int = 0) -> str:
    """The default link: to the GCS link of the autopilot of instance ``instance``. Our HEARTBEAT
    there makes us one of its peers (up to 8: QGroundControl and MAVProxy on 14550 and several
    ``sitl-gcs`` tools at once each get all its telemetry), and replies come back to the asker."""
    return f"udpout:127.0.0.1:{GCS_LOCAL_PORT + int(instance)}"


DEFAULT_URL = autopilot_url(0)
GCS_SYSTEM, GCS_COMPONENT = 255, 190  # MAV_COMP_ID_MISSIONPLANNER
# A tool that pauses the simulator identifies as its own component (MAV_COMP_ID_USER2, private
# use): the simulator keeps a pause while its owner (system, component) heartbeats, and other
# tools, QGroundControl among them, heartbeat as 255/190 (simulator.pause_lease).
PAUSER_COMPONENT = 26
# system 1's; a link talks to the system it found or was given: ``link.autopilot``, ``link.simulator``
AUTOPILOT = (DEFAULT_SYSTEM_ID, AUTOPILOT_COMPONENT_ID)
SIMULATOR = (DEFAULT_SYSTEM_ID, SIM_COMPONENT_ID)
MAV_CMD_USER_1 = MAV_CMD_SCHEDULE_SIM_CHANGE  # the simulator's "schedule a SIM_* change at simulated time T"
FORCE_ARM = FORCE_ARM_MAGIC
HEARTBEAT_PERIOD_S = 1.0
MAX_CLIENTS = 8  # udpin: addresses we send to (those that sent us valid frames)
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


def is_vehicle_heartbeat(msg) -> bool:
    """A vehicle's HEARTBEAT: from component 1, not a ground station's, with a real autopilot
    (pymavlink's rule for locking onto a vehicle)."""
    return (
        msg.get_type() == "HEARTBEAT"
        and msg.get_srcComponent() == AUTOPILOT_COMPONENT_ID
        and msg.type != mavlink2.MAV_TYPE_GCS
        and msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID
    )


def process_link_id() -> int:
    """The signing link id of this process's links: 1..255 from the process id (0 is left to
    clients that do not choose one, e.g. MAVProxy's default), so tools started one after the
    other sign as distinct streams (two processes whose ids differ by a multiple of 255 share one)."""
    return os.getpid() % 255 + 1


class Transport:
    """See the module docstring. Use :meth:`open` (or the constructor with a mavutil connection).

    The link talks to one vehicle, system :attr:`system_id` (1 until :meth:`select_system`):
    :attr:`autopilot` and :attr:`simulator` are its (system, component) pairs, the default
    target of every operation. :attr:`vehicles` holds every vehicle heard (by heartbeat).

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
        self.system_id = DEFAULT_SYSTEM_ID
        self.latest: dict[tuple[str, int, int], object] = LatestTable(pinned=(AUTOPILOT, SIMULATOR))  # bounded
        self.vehicles = VehicleTable()  # system id -> address of its heartbeats (bounded)
        self.statustexts = StatusTexts()  # bounded; len() = texts ever received (gcs_tools.link.tables)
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
        self.signing_key: bytes | None = None
        self._verifier: sg.StreamVerifier | None = None
        self._decoder = None
        self.signing_rejected = collections.Counter()  # verdict -> frames dropped (signing on)

    # ------------------------------------------------------------------ the vehicle
    @property
    def autopilot(self) -> tuple[int, int]:
        return (self.system_id, AUTOPILOT_COMPONENT_ID)

    @property
    def simulator(self) -> tuple[int, int]:
        return (self.system_id, SIM_COMPONENT_ID)

    def select_system(self, system_id: int) -> None:
        """Talk to system ``system_id`` (1..255) from now on; its messages are never evicted."""
        if not (isinstance(system_id, int) and 1 <= system_id <= 255):
            raise LinkError(f"system id must be in 1..255, got {system_id!r}")
        self.system_id = system_id
        self.latest.pinned = frozenset((self.autopilot, self.simulator))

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
        signing_key: bytes | None = None,
    ) -> Transport:
        """Open ``url`` (LinkError naming it when that fails). Does not wait for anyone.
        ``signing_key``: MAVLink 2 signing (:meth:`enable_signing`).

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
        if signing_key is not None:
            link.enable_signing(signing_key)
        return link

    def enable_signing(self, key: bytes, link_id: int | None = None) -> None:
        """Sign everything sent with ``key`` (pymavlink's signer, its timestamps kept at least at
        the wall clock) and accept only frames correctly signed with it: on the UDP path the
        signature is checked before the stream's timestamp is committed
        (:class:`sitl_common.signing.StreamVerifier`), so a forged frame cannot block the
        vehicle's stream; the rest are dropped and counted in :attr:`signing_rejected`.

        ``link_id`` (None: :func:`process_link_id`) makes this process its own signing stream
        (255, 190, link_id): two tools at once with the same stream would drop each other's
        frames as replays whenever their timestamps interleave."""
        if link_id is None:
            link_id = process_link_id()
        self.conn.setup_signing(bytes(key), sign_outgoing=True, allow_unsigned_callback=None, link_id=link_id)
        self.signing_key = bytes(key)
        self._verifier = sg.StreamVerifier(self.signing_key)
        self._decoder = mavlink2.MAVLink(None)  # keyless: the verifier has checked the frame
        self._sign_clock()

    def _sign_clock(self) -> None:
        """pymavlink's outgoing timestamp counts up from the wall clock at setup by one per
        message; a long-lived quiet link would fall behind, and a restarted vehicle rejects a new
        stream more than 60 s in the past: keep it at least at the wall clock."""
        if self.signing_key is not None:
            signing = self.conn.mav.signing
            signing.timestamp = max(signing.timestamp, sg.timestamp_of_unix_us(time.time_ns() // 1000))

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
            self.tlog = None
        try:
            self.conn.close()
        except Exception:
            pass

    def __enter__(self) -> Transport:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ sending
    def _send(self, msg) -> None:
        self._sign_clock()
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
        n, i = len(data), 0
        valid = False  # a valid frame (with a key: correctly signed) makes the sender a destination
        now_ts = None if self._verifier is None else sg.timestamp_of_unix_us(time.time_ns() // 1000)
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
            if now_ts is not None:  # with a key: nothing unverified is logged, decoded or answered
                verdict = self._verifier.verify(frame, now_ts)
                if verdict != sg.OK:
                    self.signing_rejected[verdict] += 1
                    continue
                valid = True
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
                msg = (self.mav if self._decoder is None else self._decoder).decode(bytearray(frame))
            except Exception:
                continue
            valid = True
            if mid == 0:  # HEARTBEAT: the vehicle table keeps where it came from
                msg.rx_address = f"{addr[0]}:{addr[1]}"
            self._pending.append(msg)
        if valid and conn.udp_server:
            self._adopt(addr)
        return True

    def _adopt(self, addr) -> None:
        """``udpin``: pymavlink sends to every address that ever wrote to the port; here only
        to senders of a valid frame (with a key: a signed one), at most :data:`MAX_CLIENTS`,
        the one silent longest replaced first."""
        conn = self.conn
        now = time.time()
        if addr not in conn.clients and len(conn.clients) >= MAX_CLIENTS:
            oldest = min(conn.clients, key=lambda a: conn.clients_last_alive.get(a, 0.0))
            conn.clients.discard(oldest)
            conn.clients_last_alive.pop(oldest, None)
        conn.clients.add(addr)
        conn.clients_last_alive[addr] = now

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
        key = (t, msg.get_srcSystem(), msg.get_srcComponent())
        self.latest[key] = msg  # bounded by sender (LatestTable)
        if t == "HEARTBEAT" and is_vehicle_heartbeat(msg):
            self.vehicles.heard(key[1], getattr(msg, "rx_address", None) or self.url)
        elif t == "STATUSTEXT":
            text = str(msg.text).rstrip("\x00")
            sid = int(getattr(msg, "id", 0) or 0)
            self.statustexts.add(msg.get_srcComponent(), int(msg.severity), text, sid)  # joins chunks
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

    def get(self, msg_type: str, component: tuple[int, int] | None = None):
        """The newest ``msg_type`` of ``component`` (default :attr:`autopilot`), or None."""
        component = component or self.autopilot
        return self.latest.get((msg_type, component[0], component[1]))

    def wait_heartbeat(
        self, timeout_s: float = 10.0, component: tuple[int, int] | None = None, *, any_vehicle: bool = False
    ):
        """The HEARTBEAT of ``component`` (default :attr:`autopilot`), or with ``any_vehicle``
        the first of any vehicle (:func:`is_vehicle_heartbeat`)."""
        component = component or self.autopilot
        if any_vehicle:
            predicate, what = is_vehicle_heartbeat, "HEARTBEAT from a vehicle (component 1)"
        else:

            def predicate(m):
                return m.get_type() == "HEARTBEAT" and (m.get_srcSystem(), m.get_srcComponent()) == component

            what = f"HEARTBEAT from system {component[0]} component {component[1]}"
        try:
            return self.wait_for(
                predicate, timeout_s, f"{what} (is the autopilot running and sending to this address?)"
            )
        except LinkError as exc:
            others = {s: a for s, a in self.vehicles.items() if s != component[0]}
            if others and not any_vehicle:
                heard = ", ".join(f"system {s} at {a}" for s, a in sorted(others.items()))
                raise LinkError(f"{exc}; heard {heard} instead (--sysid N picks one)") from None
            rejected = sum(self.signing_rejected.values())
            if rejected:
                why = ", ".join(f"{n} {verdict}" for verdict, n in self.signing_rejected.items())
                hint = (
                    "is the autopilot started with --signing-key and the same key?"
                    if self.signing_rejected.get(sg.UNSIGNED, 0) < rejected
                    else "the autopilot does not sign: is it started with --signing-key?"
                )
                raise LinkError(f"{exc}; {rejected} frames rejected by signing ({why}): {hint}") from None
            raise LinkError(str(exc)) from None

    def recent_statustext(self, since: int = 0) -> str:
        return "; ".join(item[2] for item in self.statustexts.since(since))

    # ------------------------------------------------------------------ commands
