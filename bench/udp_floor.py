"""The floor under the lockstep loop: what two Python processes pay per exchange on loopback.

    .venv/bin/python bench/udp_floor.py [--duration S]

- :func:`measure_udp_roundtrip_us`: raw 64-byte datagram ping-pong (no MAVLink).
- :func:`measure_mavlink_exchange_us`: one bare HIL exchange through pymavlink, as the processes
  frame it: ODOMETRY + HIL_STATE_QUATERNION + HIL_SENSOR (one whole frame per datagram, fields
  updated and packed every exchange) one way, the peer ``parse_buffer``s each datagram and on
  HIL_SENSOR packs and sends one HIL_ACTUATOR_CONTROLS, which is parsed on return. No physics,
  no control: the exchange cost a stack with zero compute would pay.

- :func:`measure_struct_exchange`: the same exchange with a struct-based codec
  (:class:`FastFrame`) instead of pymavlink objects: the floor a hand-rolled codec would reach.

Each returns the median over batches of the mean time per exchange in a batch [us] (and the
median of single exchanges), wall-bounded by ``duration_s``. The peer is this file run as a
child process (``--peer raw|mavlink PORT``).
"""

from __future__ import annotations

import argparse
import math
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

PEER_TIMEOUT_S = 5.0  # a peer that hears nothing this long exits by itself


class FastFrame:
    """struct-based MAVLink 2 framing of one message type (no pymavlink objects on the path).

    Wire-compatible with pymavlink (same payload order, trailing-zero trimming, CRC-16/MCRF4XX
    with the message's CRC_EXTRA, via fastcrc when installed); unsigned frames only. Measures
    what the processes would pay per message with a hand-rolled codec for the hot messages.
    """

    def __init__(self, msg_class, system_id: int, component_id: int):
        from pymavlink.dialects.v20.common import x25crc

        self.fmt = msg_class.unpacker
        self.length = self.fmt.size
        self.msgid = msg_class.id
        self.crc_extra = bytes([msg_class.crc_extra])
        self.sys, self.comp = system_id, component_id
        self.seq = 0
        self._crc = x25crc

    def pack(self, *values) -> bytes:
        """One frame of the payload ``values`` in wire order (pymavlink's ordered_fieldnames)."""
        payload = self.fmt.pack(*values).rstrip(b"\0") or b"\0"
        head = bytes(
            (
                0xFD,
                len(payload),
                0,
                0,
                self.seq,
                self.sys,
                self.comp,
                self.msgid & 0xFF,
                (self.msgid >> 8) & 0xFF,
                self.msgid >> 16,
            )
        )
        self.seq = (self.seq + 1) & 0xFF
        crc = self._crc(head[1:] + payload + self.crc_extra).crc
        return head + payload + bytes((crc & 0xFF, crc >> 8))

    def unpack(self, frame: bytes):
        """The payload values of one whole frame of this type, or None (wrong type, length or CRC)."""
        n = len(frame)
        if n < 12 or frame[0] != 0xFD or frame[1] + 12 != n or frame[2] & 1:
            return None
        if (frame[7] | frame[8] << 8 | frame[9] << 16) != self.msgid:
            return None
        crc = self._crc(frame[1 : n - 2] + self.crc_extra).crc
        if frame[n - 2] != crc & 0xFF or frame[n - 1] != crc >> 8:
            return None
        payload = frame[10 : n - 2]
        if len(payload) < self.length:  # zero-trimmed
            payload = payload + bytes(self.length - len(payload))
        return self.fmt.unpack_from(payload)


def _peer_raw(sock: socket.socket) -> None:
    while True:
        data, addr = sock.recvfrom(2048)
        if data == b"stop":
            return
        sock.sendto(data, addr)


def _peer_mavlink(sock: socket.socket) -> None:
    from pymavlink.dialects.v20 import common as mavlink2

    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    act = mav.hil_actuator_controls_encode(0, [0.0] * 16, 128, 1)
    hil_sensor = mavlink2.MAVLINK_MSG_ID_HIL_SENSOR
    while True:
        data, addr = sock.recvfrom(2048)
        if data == b"stop":
            return
        for msg in mav.parse_buffer(data) or ():
            if msg.get_msgId() == hil_sensor:
                act.time_usec = msg.time_usec
                act.controls = [0.5, 0.5, 0.5, 0.5] + [0.0] * 12
                sock.sendto(act.pack(mav), addr)


def _peer_struct(sock: socket.socket) -> None:
    from pymavlink.dialects.v20 import common as mavlink2

    sensor = FastFrame(mavlink2.MAVLink_hil_sensor_message, 1, 25)
    odom = FastFrame(mavlink2.MAVLink_odometry_message, 1, 25)
    act = FastFrame(mavlink2.MAVLink_hil_actuator_controls_message, 1, 1)
    controls = [0.5, 0.5, 0.5, 0.5] + [0.0] * 12
    id_sensor, id_odom = sensor.msgid, odom.msgid
    while True:
        data, addr = sock.recvfrom(2048)
        if data == b"stop":
            return
        mid = data[7] | data[8] << 8 | data[9] << 16 if len(data) >= 12 else -1
        if mid == id_odom:
            odom.unpack(data)
        elif mid == id_sensor:
            v = sensor.unpack(data)
            if v is not None:
                sock.sendto(act.pack(v[0], 1, *controls, 128), addr)


class _Peer:
    """The child process on an ephemeral port (it prints the port on stdout)."""

    def __init__(self, kind: str):
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--peer", kind],
            cwd=REPO,
            stdout=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            text=True,
        )
        line = self.proc.stdout.readline()
        if not line.strip().isdigit():
            self.proc.kill()
            raise RuntimeError(f"udp_floor peer ({kind}) did not start: {line!r}")
        self.addr = ("127.0.0.1", int(line))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(1.0)

    def close(self) -> None:
        try:
            self.sock.sendto(b"stop", self.addr)
        except OSError:
            pass
        try:
            self.proc.wait(timeout=PEER_TIMEOUT_S + 1)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.sock.close()


def _batched(exchange, duration_s: float, batch: int, warmup: int) -> dict:
    for _ in range(warmup):
        exchange()
    per_batch, singles = [], []
    clock = time.perf_counter
    end = clock() + duration_s
    while clock() < end or len(per_batch) < 3:
        t_batch = clock()
        for _ in range(batch):
            t0 = clock()
            exchange()
            singles.append(clock() - t0)
        per_batch.append((clock() - t_batch) / batch)
    return {
        "us": 1e6 * statistics.median(per_batch),
        "median_single_us": 1e6 * statistics.median(singles),
        "p99_single_us": 1e6 * statistics.quantiles(singles, n=100)[98] if len(singles) >= 100 else math.nan,
        "n": len(singles),
    }


def measure_udp_roundtrip(duration_s: float = 3.0, batch: int = 500) -> dict:
    """Raw 64-byte datagram ping-pong between two processes: {'us', 'median_single_us', ...}."""
    peer = _Peer("raw")
    try:
        sock, addr, payload = peer.sock, peer.addr, bytes(64)

        def exchange():
            sock.sendto(payload, addr)
            sock.recv(2048)

        return _batched(exchange, duration_s, batch, warmup=200)
    finally:
        peer.close()


def measure_udp_roundtrip_us(duration_s: float = 3.0) -> float:
    return measure_udp_roundtrip(duration_s)["us"]


def measure_mavlink_exchange(duration_s: float = 3.0, batch: int = 200, one_datagram: bool = False) -> dict:
    """One bare state -> actuator exchange through pymavlink (module docstring).

    ``one_datagram``: the three state frames concatenated into one datagram (one sendto, one
    wake-up of the peer) instead of one datagram each, as the processes send them now.
    """
    from pymavlink.dialects.v20 import common as mavlink2

    peer = _Peer("mavlink")
    try:
        sock, addr = peer.sock, peer.addr
        mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
        nan_first = [math.nan] + [0.0] * 20
        odom = mav.odometry_encode(
            0,
            mavlink2.MAV_FRAME_LOCAL_NED,
            mavlink2.MAV_FRAME_BODY_FRD,
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            nan_first,
            list(nan_first),
            0,
            mavlink2.MAV_ESTIMATOR_TYPE_UNKNOWN,
            100,
        )
        hsq = mav.hil_state_quaternion_encode(0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
        sensor = mav.hil_sensor_encode(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0x1FFF, 0)
        act_id = mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
        state = {"t": 0}

        def exchange():
            t = state["t"] = state["t"] + 2000
            k = t * 1e-6
            odom.time_usec = hsq.time_usec = sensor.time_usec = t
            odom.x, odom.y, odom.z = 2.0 * math.cos(k), 2.0 * math.sin(k), -2.5
            odom.q = [1.0, 0.0, 0.0, 0.0]
            odom.vx, odom.vy, odom.vz = 0.1, 10.5, 0.0
            hsq.lat, hsq.lon, hsq.alt = 473977420 + int(k), 85455940, 490500
            sensor.xacc, sensor.yacc, sensor.zacc = 0.01, -0.02, -9.81
            if one_datagram:
                sock.sendto(odom.pack(mav) + hsq.pack(mav) + sensor.pack(mav), addr)
            else:
                for m in (odom, hsq, sensor):
                    sock.sendto(m.pack(mav), addr)
            while True:
                msgs = mav.parse_buffer(sock.recv(2048)) or ()
                if any(m.get_msgId() == act_id and m.time_usec == t for m in msgs):
                    return

        return _batched(exchange, duration_s, batch, warmup=200)
    finally:
        peer.close()


def measure_struct_exchange(duration_s: float = 3.0, batch: int = 200) -> dict:
    """The same exchange with :class:`FastFrame` on both sides (ODOMETRY and HIL_SENSOR decoded,
    HIL_STATE_QUATERNION packed and sent but not decoded, as the autopilot does)."""
    from pymavlink.dialects.v20 import common as mavlink2

    peer = _Peer("struct")
    try:
        sock, addr = peer.sock, peer.addr
        odom = FastFrame(mavlink2.MAVLink_odometry_message, 1, 25)
        hsq = FastFrame(mavlink2.MAVLink_hil_state_quaternion_message, 1, 25)
        sensor = FastFrame(mavlink2.MAVLink_hil_sensor_message, 1, 25)
        act = FastFrame(mavlink2.MAVLink_hil_actuator_controls_message, 1, 1)
        cov = [math.nan] + [0.0] * 20
        state = {"t": 0}

        def exchange():
            t = state["t"] = state["t"] + 2000
            k = t * 1e-6
            sock.sendto(
                odom.pack(
                    t,
                    2.0 * math.cos(k),
                    2.0 * math.sin(k),
                    -2.5,
                    1.0,
                    0.0,
                    0.0,
                    0.0,
                    0.1,
                    10.5,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    *cov,
                    *cov,
                    1,
                    12,
                    0,
                    0,
                    100,
                ),
                addr,
            )
            sock.sendto(
                hsq.pack(
                    t,
                    1.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    473977420 + int(k),
                    85455940,
                    490500,
                    0,
                    1050,
                    0,
                    1050,
                    1050,
                    0,
                    0,
                    -1000,
                ),
                addr,
            )
            sock.sendto(
                sensor.pack(t, 0.01, -0.02, -9.81, 0.0, 0.0, 0.0, 0.21, 0.0, 0.42, 955.0, 0.0, 2.5, 15.0, 0x1FFF, 0),
                addr,
            )
            while True:
                v = act.unpack(sock.recv(2048))
                if v is not None and v[0] == t:
                    return

        return _batched(exchange, duration_s, batch, warmup=200)
    finally:
        peer.close()


def measure_mavlink_exchange_us(duration_s: float = 3.0) -> float:
    return measure_mavlink_exchange(duration_s)["us"]


def _run_peer(kind: str) -> int:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(PEER_TIMEOUT_S)
    print(sock.getsockname()[1], flush=True)
    try:
        {"raw": _peer_raw, "mavlink": _peer_mavlink, "struct": _peer_struct}[kind](sock)
    except TimeoutError:
        pass
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--peer", choices=("raw", "mavlink", "struct"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.peer:
        return _run_peer(args.peer)
    raw = measure_udp_roundtrip(args.duration)
    mav = measure_mavlink_exchange(args.duration)
    one = measure_mavlink_exchange(args.duration, one_datagram=True)
    fast = measure_struct_exchange(args.duration)
    print(
        f"UDP raw 64 B round trip: {raw['us']:.1f} us (median single {raw['median_single_us']:.1f}, "
        f"p99 {raw['p99_single_us']:.1f}, n {raw['n']})"
    )
    print(
        f"MAVLink HIL exchange:    {mav['us']:.1f} us (median single {mav['median_single_us']:.1f}, "
        f"p99 {mav['p99_single_us']:.1f}, n {mav['n']})"
    )
    print(
        f"  same, 3 frames in 1 datagram: {one['us']:.1f} us (median single {one['median_single_us']:.1f}, "
        f"p99 {one['p99_single_us']:.1f}, n {one['n']})"
    )
    print(
        f"  same, struct codec (FastFrame): {fast['us']:.1f} us (median single {fast['median_single_us']:.1f}, "
        f"p99 {fast['p99_single_us']:.1f}, n {fast['n']})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
