"""The autopilot's MAVLink 2 endpoint: the ONE module of ``autopilot`` that speaks MAVLink.

Identity: system 1, component 1, HEARTBEAT type QUADROTOR, autopilot PX4 (so clients decode
PX4's custom_mode: see :mod:`autopilot.commander`).

Links (UDP, each a socket; each answers whoever last wrote a valid MAVLink message to it, else
sends to its default: a datagram of garbage does not make its sender the peer):
- ``sim``: to 127.0.0.1:sim_port from an ephemeral local port. The simulator learns our address
  from our packets, so the 1 Hz HEARTBEAT goes here too (also while the simulator is absent).
- ``gcs``: local 127.0.0.1:gcs_local_port, default peer 127.0.0.1:gcs_port (QGC, MAVProxy).
- ``api``: local 127.0.0.1:api_local_port, default peer 127.0.0.1:api_port (MAVSDK).

Routing (MAVLink routing rules; system 1 stands for ``system_id``): a message with no target or
target_system 0 is handled here and forwarded to every other link; target (1, 0) is handled here
and forwarded to the links where a system-1 component was seen; a target seen on some link goes
there only; (1, 1) is ours only.
The simulator (1, 25) is pre-seeded on the sim link, so ground stations reach its SIM_*
parameters and commands through us, and its HEARTBEAT, STATUSTEXT, PARAM_VALUE, COMMAND_ACK and
NAMED_VALUE_FLOAT truth reach them. The HIL messages themselves (HIL_SENSOR, HIL_STATE_QUATERNION,
HIL_GPS, ODOMETRY from the simulator, our HIL_ACTUATOR_CONTROLS) are never forwarded: at 250 Hz
times the speed-up they would swamp ground stations; LOCAL_POSITION_NED and ATTITUDE carry the
same state at telemetry rates.

Telemetry (autopilot clock = simulated time in lockstep; SET_MESSAGE_INTERVAL changes any):
:data:`DEFAULT_RATES_HZ`. The control step's outputs, for the run log's columns (all the
command of the latest control step, i.e. what the in-process runner logs on that row):
POSITION_TARGET_LOCAL_NED x_d(t1), v_1, yaw; NAMED_VALUE_FLOAT ``ATT_ERR`` [rad], ``T1`` [s],
``THRUST`` [N] (the realised collective thrust f); DEBUG_VECT ``V1`` [m/s NED], ``TAU`` [N m
FRD] (the realised torque); ACTUATOR_OUTPUT_STATUS: ``actuator[i]`` = commanded speed of motor
i+1 [rad/s] (paper numbering), ``active`` = bitmask of the motors (0 with the ideal-wrench
actuator, values NaN). None of these while no control step flies (disarmed, armed on idle); a
stream with nothing to send stays due, so the first command after arming goes out at once.

HIL hot path: ODOMETRY / HIL_SENSOR are decoded and HIL_ACTUATOR_CONTROLS packed by
:mod:`simulator.hil_codec` (struct; frames byte-identical to pymavlink's), one simulator datagram
may hold several whole frames (the simulator sends one exchange's state, or one instant's truth,
per datagram); broadcast frames from the simulator are forwarded undecoded, together, with one
tlog record each. A datagram that is not only whole unsigned MAVLink 2 frames goes to pymavlink.
Everything on the ground links is pymavlink. Each call of :meth:`AutopilotNode.send_telemetry`
sends its messages several frames per datagram; :meth:`AutopilotNode.send_loop_timing` publishes
the loop's timing (NAMED_VALUE_FLOAT ``LOOP_*``, once per second, see there); SYS_STATUS.load is
the loop's busy share of the wall time [d%].

Commands, parameters, mission/FTP/PING/TIMESYNC answers: see the handlers below. Every datagram
is parsed on its own; malformed input is counted in ``stats['dropped']`` and never raises; at
most ``max_n`` datagrams per link per poll.

Logs: :class:`TlogWriter` writes every message of the GCS-side links in both directions as
``.tlog`` (8-byte big-endian unix microseconds + raw packet), the format mavlogdump.py reads.
"""

from __future__ import annotations

import math
import socket
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.commander import FORCE_MAGIC, Decision, Result
from autopilot.offboard import SetpointFields, yaw_of
from autopilot.types import VehicleState
from simulator.hil_codec import codecs as hil_codecs
from simulator.hil_codec import split_frames
from simulator.jit import njit

SYSTEM_ID = 1  # default; --sysid sets another (one per vehicle when several share a ground station)
COMPONENT_ID = 1
SIM_COMPONENT_ID = 25
# AUTOPILOT_VERSION.flight_sw_version in PX4's layout (major << 24 | minor << 16 | patch << 8 |
# type): the PX4 release whose MAVLink interface this autopilot follows (custom modes, bytewise
# int parameters, offboard), because QGroundControl warns on every connection of a "PX4" below
# 1.4.1. This project's own version goes in flight_custom_version.
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # PX4 interface 1.15.0, release
FLIGHT_CUSTOM_VERSION = list(b"dtsitl01")  # 8 bytes: this project, interface revision 01
MAX_DATAGRAMS = 32
PARAM_BURST = 20  # PARAM_VALUEs per poll while a list is being sent
STATUSTEXT_REPEAT_S = 1.0  # the same text at most once per this wall time
TELEMETRY_DATAGRAM_BYTES = 1400  # telemetry frames per datagram up to this (below a 1500-byte MTU)

DEFAULT_RATES_HZ = {
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
    mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 50.0,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    mavlink2.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 50.0,  # ATT_ERR [rad], T1 [s], THRUST [N]
    mavlink2.MAVLINK_MSG_ID_DEBUG_VECT: 50.0,  # V1 [m/s, NED], TAU [N m, FRD]
    mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 50.0,  # rotor speed commands [rad/s]
    mavlink2.MAVLINK_MSG_ID_VFR_HUD: 4.0,  # as PX4 on a GCS link: speeds, heading, climb
    mavlink2.MAVLINK_MSG_ID_ALTITUDE: 1.0,
    mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    mavlink2.MAVLINK_MSG_ID_ODOMETRY: None,  # None: off unless asked for (MAVSDK set_rate_odometry)
}

_HIL_IDS = frozenset(
    (
        mavlink2.MAVLINK_MSG_ID_HIL_SENSOR,
        mavlink2.MAVLINK_MSG_ID_HIL_STATE_QUATERNION,
        mavlink2.MAVLINK_MSG_ID_HIL_GPS,
        mavlink2.MAVLINK_MSG_ID_ODOMETRY,
        mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS,
        mavlink2.MAVLINK_MSG_ID_HIL_STATE,
        mavlink2.MAVLINK_MSG_ID_HIL_CONTROLS,
        mavlink2.MAVLINK_MSG_ID_HIL_RC_INPUTS_RAW,
        mavlink2.MAVLINK_MSG_ID_HIL_OPTICAL_FLOW,
    )
)
_TARGETED_IDS = frozenset(mid for mid, cls in mavlink2.mavlink_map.items() if "target_system" in cls.fieldnames)
# Commands the simulator component (25) answers; a broadcast of one is left to it.
_SIM_COMMANDS = frozenset((mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, mavlink2.MAV_CMD_USER_1))
_ID_ODOMETRY = mavlink2.MAVLINK_MSG_ID_ODOMETRY
_ID_HIL_SENSOR = mavlink2.MAVLINK_MSG_ID_HIL_SENSOR
_FRAME_BODY_FRD = mavlink2.MAV_FRAME_BODY_FRD
_HIL_SIM = hil_codecs(SYSTEM_ID, SIM_COMPONENT_ID)  # for the field positions only
_SENSOR_FIELDS_UPDATED = _HIL_SIM["HIL_SENSOR"].index("fields_updated")
_ODOM_CHILD_FRAME = _HIL_SIM["ODOMETRY"].index("child_frame_id")
if (_HIL_SIM["ODOMETRY"].span("x").start, _HIL_SIM["ODOMETRY"].span("yawspeed").stop) != (1, 14) or _HIL_SIM[
    "HIL_SENSOR"
].span("zacc") != slice(3, 4):
    raise ImportError("ODOMETRY / HIL_SENSOR field positions differ from what read_sim unpacks")
_STATE_SIZE = 22  # x (3), v (3), q (4), omega (3), R row major (9)
_INT_TYPES = {
    mavlink2.MAV_PARAM_TYPE_INT8: "<b",
    mavlink2.MAV_PARAM_TYPE_UINT8: "<B",
    mavlink2.MAV_PARAM_TYPE_INT16: "<h",
    mavlink2.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink2.MAV_PARAM_TYPE_INT32: "<i",
    mavlink2.MAV_PARAM_TYPE_UINT32: "<I",
}
_SENSORS = (
    mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink2.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink2.MAV_SYS_STATUS_SENSOR_GPS
)
_CONTROL = (
    mavlink2.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink2.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mavlink2.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
_PREARM = mavlink2.MAV_SYS_STATUS_PREARM_CHECK
# No geofence (not present, not enabled), hence never breached: its health bit stays set, else
# ground stations (MAVProxy's fence module) announce a "fence breach" on connecting.
_NO_FENCE_BREACH = mavlink2.MAV_SYS_STATUS_GEOFENCE
_EARTH_RADIUS_M = 6378137.0
_NAN = float("nan")


def encode_param_value(value, is_int: bool) -> float:
    """PARAM_VALUE.param_value: the float itself, or an int32's bytes reinterpreted (PX4)."""
    if is_int:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_param_value(raw: float, param_type: int) -> list:
    """Candidate values of a PARAM_SET: bytewise for integer types (PX4), then the float itself."""
    fmt = _INT_TYPES.get(param_type)
    out = []
    if fmt is not None:
        b = struct.pack("<f", raw)
        n = struct.calcsize(fmt)
        try:
            out.append(struct.unpack(fmt, b[:n])[0])
        except struct.error:
            pass
    out.append(raw)
    return out


def ned_to_geodetic(home_lat_deg: float, home_lon_deg: float, home_alt_m: float, ned_m) -> tuple:
    """Flat-earth (local tangent plane) NED offset [m] -> (lat [deg], lon [deg], alt AMSL [m])."""
    n, e, d = (float(c) for c in ned_m)
    lat = home_lat_deg + math.degrees(n / _EARTH_RADIUS_M)
    lon = home_lon_deg + math.degrees(e / (_EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))))
    return lat, lon, home_alt_m - d


@njit
def odometry_to_state(x, y, z, qw, qx, qy, qz, vx, vy, vz, p, q, r, body_velocity, out):
    """ODOMETRY's fields -> the VehicleState block ``out`` (22,): position NED [m], velocity NED
    [m/s] (rotated from body FRD by R when ``body_velocity``, PX4's convention), q as received,
    omega FRD [rad/s], R body -> NED (row major) of the normalised q. The caller checks |q| > 0."""
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    w = qw / n
    a = qx / n
    b = qy / n
    c = qz / n
    r00 = 1.0 - 2.0 * (b * b + c * c)
    r01 = 2.0 * (a * b - w * c)
    r02 = 2.0 * (a * c + w * b)
    r10 = 2.0 * (a * b + w * c)
    r11 = 1.0 - 2.0 * (a * a + c * c)
    r12 = 2.0 * (b * c - w * a)
    r20 = 2.0 * (a * c - w * b)
    r21 = 2.0 * (b * c + w * a)
    r22 = 1.0 - 2.0 * (a * a + b * b)
    out[0] = x
    out[1] = y
    out[2] = z
    if body_velocity:
        out[3] = r00 * vx + r01 * vy + r02 * vz
        out[4] = r10 * vx + r11 * vy + r12 * vz
        out[5] = r20 * vx + r21 * vy + r22 * vz
    else:
        out[3] = vx
        out[4] = vy
        out[5] = vz
    out[6] = qw
    out[7] = qx
    out[8] = qy
    out[9] = qz
    out[10] = p
    out[11] = q
    out[12] = r
    out[13] = r00
    out[14] = r01
    out[15] = r02
    out[16] = r10
    out[17] = r11
    out[18] = r12
    out[19] = r20
    out[20] = r21
    out[21] = r22


def _clip_int(v: float, lo: int, hi: int) -> int:
    if v != v:
        return 0
    return lo if v <= lo else hi if v >= hi else int(round(v))


class Host(Protocol):
    """What the node needs from the autopilot (implemented by :class:`autopilot.loop.Autopilot`)."""

    commander: object  # autopilot.commander.Commander
    params: object  # autopilot.params.ParamStore
    state: VehicleState | None
    command: object  # autopilot.types.ActuatorCommand | None
    controls: list  # the HIL_ACTUATOR_CONTROLS controls[16] last sent (motors: speed / max speed)
    now_s: float  # autopilot clock [s]
    stats: dict

    def set_param(self, name: str, value) -> str | None: ...  # None = accepted, else the reason
    def storage(self, op: int) -> Decision: ...  # MAV_CMD_PREFLIGHT_STORAGE param1


class TlogWriter:
    """``.tlog`` file: per message 8-byte big-endian unix time [us] + raw bytes. Buffered; call
    :meth:`flush` regularly and :meth:`close` at exit."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb", buffering=1 << 16)
        self._pack = struct.Struct(">Q").pack
        self.messages = 0

    def write(self, t_us: int, buf: bytes) -> None:
        if self._f is None:
            return
        self._f.write(self._pack(t_us & 0xFFFFFFFFFFFFFFFF))
        self._f.write(buf)
        self.messages += 1

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            self._f.flush()
            self._f.close()
            self._f = None


class Link:
    """One UDP socket: ``peer`` is whoever last sent a valid message (the caller confirms it
    with :meth:`adopt`), else ``default_peer``."""

    def __init__(self, name: str, bind_addr: tuple, default_peer: tuple, gcs_side: bool):
        self.name = name
        self.gcs_side = gcs_side
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind_addr)
        self.sock.setblocking(False)
        self.default_peer = default_peer
        self.peer = default_peer
        self.parser = mavlink2.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self.parser.robust_parsing = True
        self.stats = {"rx": 0, "tx": 0, "dropped": 0, "send_errors": 0}

    @property
    def address(self) -> tuple:
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def send(self, buf: bytes) -> None:
        try:
            self.sock.sendto(buf, self.peer)
            self.stats["tx"] += 1
        except OSError:  # nobody listening, buffer full: drop, never stall
            self.stats["send_errors"] += 1

    def recv(self, max_n: int) -> list:
        """At most ``max_n`` pending datagrams as [(data, sender address)]."""
        out = []
        for _ in range(max_n):
            try:
                data, addr = self.sock.recvfrom(65536)
            except BlockingIOError:
                break
            except OSError:  # ICMP port unreachable from an earlier send
                continue
            self.stats["rx"] += 1
            out.append((data, addr))
        return out

    def adopt(self, addr) -> None:
        """``addr`` sent a valid message: answer it from now on."""
        self.peer = addr

    def reset_parser(self) -> None:
        p = self.parser
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = mavlink2.HEADER_LEN_V1 + 2
        p.have_prefix_error = False

    def parse(self, data: bytes) -> list:
        """All messages of one datagram; malformed bytes are counted and dropped."""
        p = self.parser
        try:
            msgs = p.parse_buffer(data) or []
        except Exception:
            msgs = []
            self.stats["dropped"] += 1
            self.reset_parser()
        if p.buf_len() > 0:  # truncated frame: it dies with its datagram
            self.stats["dropped"] += 1
            self.reset_parser()
        good = []
        for m in msgs:
            if m.get_msgId() < 0:  # BAD_DATA / UNKNOWN
                self.stats["dropped"] += 1
            else:
                good.append(m)
        return good

    def close(self) -> None:
        self.sock.close()


def _interval_s(rate_hz: float | None) -> float | None:
    return None if rate_hz is None else 1.0 / rate_hz


@dataclass
class _Stream:
    interval_s: float | None  # None = off
    next_s: float = 0.0


class AutopilotNode:
    """Everything MAVLink: HIL decode/encode, GCS-side protocol, telemetry, routing, tlog.

    Args:
        host: the autopilot (see :class:`Host`).
        sim: the simulator link; gcs_links: the ground-side links (gcs, api).
        unix_us: wall clock for tlog stamps [us since the epoch]; wall_s: monotonic wall clock [s]
            (both injected by the loop, the only clock reader).
        home: (lat [deg], lon [deg], alt AMSL [m]) of the local NED origin.
        tlog: a :class:`TlogWriter` or None.
        system_id: our MAVLink system (1 unless several vehicles share a ground station; the
            simulator must be started with the same ``--sysid``).
    """

    def __init__(
        self,
        host: Host,
        sim: Link,
        gcs_links: list,
        unix_us: Callable[[], int],
        wall_s: Callable[[], float],
        home=(47.397742, 8.545594, 488.0),
        tlog: TlogWriter | None = None,
        instance: int = 0,
        system_id: int = SYSTEM_ID,
    ):
        if not 1 <= int(system_id) <= 255:
            raise ValueError(f"system id must be in 1..255, got {system_id}")
        self.system_id = int(system_id)
        self.host = host
        self.sim = sim
        self.gcs_links = list(gcs_links)
        self.links = [sim] + self.gcs_links
        self.unix_us = unix_us
        self.wall_s = wall_s
        self.home = tuple(float(h) for h in home)
        self.tlog = tlog
        self.instance = int(instance)
        self.mav = mavlink2.MAVLink(None, srcSystem=self.system_id, srcComponent=COMPONENT_ID)
        self.seen: dict[tuple, Link] = {(self.system_id, SIM_COMPONENT_ID): sim}
        self.streams = {mid: _Stream(_interval_s(hz)) for mid, hz in DEFAULT_RATES_HZ.items()}
        self._next_due_s = -math.inf  # the earliest next_s of the enabled streams
        self.stats = {"dropped": 0, "handler_errors": 0, "forwarded": 0, "hil_sensor": 0, "statustext": 0}
        self._param_queue: list = []  # (link, index)
        self._text_sent: dict[str, float] = {}
        self._text_id = 0
        self._heartbeat_version = -1
        self._last_hb_wall = -math.inf
        # pending HIL state (ODOMETRY of the exchange in progress)
        self._odom = None
        self._prebuild()
        self._handlers = {
            mavlink2.MAVLINK_MSG_ID_HEARTBEAT: self._on_heartbeat,
            mavlink2.MAVLINK_MSG_ID_COMMAND_LONG: self._on_command,
            mavlink2.MAVLINK_MSG_ID_COMMAND_INT: self._on_command,
            mavlink2.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self._on_setpoint,
            mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self._on_param_list,
            mavlink2.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self._on_param_read,
            mavlink2.MAVLINK_MSG_ID_PARAM_SET: self._on_param_set,
            mavlink2.MAVLINK_MSG_ID_SET_MODE: self._on_set_mode,
            mavlink2.MAVLINK_MSG_ID_PING: self._on_ping,
            mavlink2.MAVLINK_MSG_ID_TIMESYNC: self._on_timesync,
            mavlink2.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self._on_mission_request_list,
            mavlink2.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: self._on_mission_clear,
            mavlink2.MAVLINK_MSG_ID_MISSION_COUNT: self._on_mission_count,
            mavlink2.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self._on_ftp,
            mavlink2.MAVLINK_MSG_ID_REQUEST_DATA_STREAM: lambda msg, link: None,  # accepted, ignored (as PX4)
        }
        self._builders = {
            mavlink2.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat_msgs,
            mavlink2.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status_msgs,
            mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._ext_state_msgs,
            mavlink2.MAVLINK_MSG_ID_ATTITUDE: self._attitude_msgs,
            mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self._attitude_q_msgs,
            mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position_msgs,
            mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self._target_msgs,
            mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position_msgs,
            mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_msgs,
            mavlink2.MAVLINK_MSG_ID_HOME_POSITION: self._home_msgs,
            mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: self._named_msgs,
            mavlink2.MAVLINK_MSG_ID_DEBUG_VECT: self._debug_vect_msgs,
            mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: self._actuator_output_msgs,
            mavlink2.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud_msgs,
            mavlink2.MAVLINK_MSG_ID_ALTITUDE: self._altitude_msgs,
            mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME: self._system_time_msgs,
            mavlink2.MAVLINK_MSG_ID_ODOMETRY: self._odometry_msgs,
            mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version_msgs,
        }
        self._commands = self._command_table()

    # ------------------------------------------------------------------ packing / sending
    def _prebuild(self) -> None:
        m = self.mav
        hil = hil_codecs(self.system_id, COMPONENT_ID)
        self._c_actuators = hil["HIL_ACTUATOR_CONTROLS"]
        self._c_odom, self._c_sensor = hil["ODOMETRY"], hil["HIL_SENSOR"]  # decode only
        self._att = m.attitude_encode(0, 0, 0, 0, 0, 0, 0)
        self._attq = m.attitude_quaternion_encode(0, 1, 0, 0, 0, 0, 0, 0)
        self._lpos = m.local_position_ned_encode(0, 0, 0, 0, 0, 0, 0)
        # position + velocity + yaw used; acceleration and yaw rate ignored
        self._target = m.position_target_local_ned_encode(
            0, mavlink2.MAV_FRAME_LOCAL_NED, 64 | 128 | 256 | 2048, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        )
        self._att_err = m.named_value_float_encode(0, b"ATT_ERR", 0.0)
        self._t1 = m.named_value_float_encode(0, b"T1", 0.0)
        self._v1 = m.debug_vect_encode(b"V1", 0, 0.0, 0.0, 0.0)
        self._thrust = m.named_value_float_encode(0, b"THRUST", 0.0)
        self._tau = m.debug_vect_encode(b"TAU", 0, 0.0, 0.0, 0.0)
        self._aos = m.actuator_output_status_encode(0, 0, [0.0] * 32)

    def _pack(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return buf

    def _log(self, buf: bytes) -> None:
        if self.tlog is not None:
            self.tlog.write(self.unix_us(), buf)

    def _send_gcs(self, buf: bytes, only: Link | None = None) -> None:
        """To every ground-side link (or only one), logged once."""
        if only is not None:
            only.send(buf)
        else:
            for link in self.gcs_links:
                link.send(buf)
        self._log(buf)

    def _send_batch(self, bufs: list) -> None:
        """Whole frames to every ground link, as few datagrams as fit TELEMETRY_DATAGRAM_BYTES."""
        chunk, size = [], 0
        for buf in bufs:
            if chunk and size + len(buf) > TELEMETRY_DATAGRAM_BYTES:
                self._send_joined(chunk)
                chunk, size = [], 0
            chunk.append(buf)
            size += len(buf)
        self._send_joined(chunk)

    def _send_joined(self, chunk: list) -> None:
        data = chunk[0] if len(chunk) == 1 else b"".join(chunk)
        for link in self.gcs_links:
            link.send(data)

    def _send_msg(self, msg, link: Link | None = None) -> None:
        buf = self._pack(msg)
        if link is None or link.gcs_side:
            self._send_gcs(buf, link)
        else:
            link.send(buf)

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
        data = text.encode("ascii", "replace")
        chunks = [data[i : i + 50] for i in range(0, len(data), 50)] or [b""]
        tid = 0
        if len(chunks) > 1:
            self._text_id = self._text_id % 65535 + 1
            tid = self._text_id
        for seq, chunk in enumerate(chunks):
            self._send_msg(self.mav.statustext_encode(severity, chunk, tid, seq), link)

    # ------------------------------------------------------------------ HIL (hot path)
    def read_sim(self, max_n: int = MAX_DATAGRAMS) -> list:
        """Handle pending simulator datagrams; returns [(time_usec, VehicleState | None,
        specific force (3,) [m/s^2, FRD] | None)], one per HIL_SENSOR, the state being the latest
        ODOMETRY's, the specific force the HIL_SENSOR's xacc/yacc/zacc (None when its
        fields_updated bits 0-2 are not all set)."""
        out = []
        sim = self.sim
        for data, addr in sim.recv(max_n):
            # Whole unsigned MAVLink 2 frames (the simulator's way: one exchange's state, or one
            # instant's truth, per datagram): the HIL state is decoded by simulator.hil_codec,
            # other ids are peeked at so that what we do not need is never decoded.
            frames = split_frames(data)
            if frames is None:
                self._read_sim_slow(data, addr, out)
                continue
            valid = False
            forward = None
            single = len(frames) == 1
            for mid, start, end in frames:
                if mid == _ID_HIL_SENSOR or mid == _ID_ODOMETRY:
                    frame = data if single else data[start:end]
                    values = (self._c_sensor if mid == _ID_HIL_SENSOR else self._c_odom).unpack(frame)
                    if values is None:  # bad CRC
                        self.stats["dropped"] += 1
                        continue
                    valid = True
                    self._hil_values(mid, values, out)
                elif mid in _HIL_IDS:
                    continue
                elif mid not in _TARGETED_IDS:  # broadcast to the ground links, undecoded
                    if forward is None:
                        forward = []
                    forward.append(data if single else data[start:end])
                else:
                    msgs = sim.parse(data if single else data[start:end])
                    if msgs:
                        valid = True
                    for msg in msgs:
                        self._dispatch(msg, sim)
            if valid:
                sim.adopt(addr)
            if forward:
                self.stats["forwarded"] += len(forward)
                for frame in forward:
                    self._log(frame)  # one tlog record per message
                joined = forward[0] if len(forward) == 1 else b"".join(forward)
                for link in self.gcs_links:
                    link.send(joined)
        return out

    def _read_sim_slow(self, data: bytes, addr, out: list) -> None:
        """A datagram that is not only whole unsigned MAVLink 2 frames: pymavlink's parser."""
        sim = self.sim
        msgs = sim.parse(data)
        if msgs:
            sim.adopt(addr)
        for msg in msgs:
            mid = msg.get_msgId()
            if mid == _ID_HIL_SENSOR or mid == _ID_ODOMETRY:
                codec = self._c_sensor if mid == _ID_HIL_SENSOR else self._c_odom
                self._hil_values(mid, codec.values_of(msg), out)
            elif mid not in _HIL_IDS:
                self._dispatch(msg, sim)

    def _hil_values(self, mid: int, v: tuple, out: list) -> None:
        """One decoded ODOMETRY (kept until its HIL_SENSOR) or HIL_SENSOR (closes the exchange)."""
        if mid == _ID_ODOMETRY:
            self._odom = v
            return
        self.stats["hil_sensor"] += 1
        acc = (v[1], v[2], v[3]) if v[_SENSOR_FIELDS_UPDATED] & 7 == 7 else None
        out.append((v[0], self._state_from_odometry(v[0]), acc))

    def _state_from_odometry(self, time_usec: int) -> VehicleState | None:
        o = self._odom
        if o is None:
            return None
        x, y, z, qw, qx, qy, qz, vx, vy, vz, p, q, r = o[1:14]
        n2 = qw * qw + qx * qx + qy * qy + qz * qz
        if not (n2 >= 1e-12 and n2 < math.inf):  # NaN fails both
            self.stats["dropped"] += 1
            return None
        b = np.empty(_STATE_SIZE)
        odometry_to_state(x, y, z, qw, qx, qy, qz, vx, vy, vz, p, q, r, o[_ODOM_CHILD_FRAME] == _FRAME_BODY_FRD, b)
        return VehicleState(time_usec * 1e-6, b[0:3], b[3:6], b[6:10], b[10:13], b[13:22].reshape(3, 3))

    def send_actuators(self, time_usec: int, controls, mode: int, flags: int) -> None:
        """The one HIL_ACTUATOR_CONTROLS answering the HIL_SENSOR of ``time_usec``."""
        mav = self.mav
        seq = mav.seq
        mav.seq = (seq + 1) & 0xFF
        self.sim.send(self._c_actuators.pack(seq, time_usec, flags, *controls, mode))

    # ------------------------------------------------------------------ ground side
    def poll_gcs(self, max_n: int = 8, links=None) -> int:
        """Read and handle at most ``max_n`` datagrams per ground link; returns how many."""
        count = 0
        for link in self.gcs_links if links is None else links:
            for data, addr in link.recv(max_n):
                count += 1
                msgs = link.parse(data)
                if msgs:
                    link.adopt(addr)
                for msg in msgs:
                    self._log(msg.get_msgbuf())
                    self._dispatch(msg, link)
        return count

    def _dispatch(self, msg, link: Link) -> None:
        """Route one message by the MAVLink rules and handle it when it is for us."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        sysid = self.system_id
        if src == (sysid, COMPONENT_ID):
            return  # our own, looped back
        self.seen[src] = link
        mid = msg.get_msgId()
        tsys = getattr(msg, "target_system", 0) if mid in _TARGETED_IDS else 0
        tcomp = getattr(msg, "target_component", 0) if mid in _TARGETED_IDS else 0
        ours = tsys == 0 or (tsys == sysid and tcomp in (0, COMPONENT_ID))
        if not (tsys == sysid and tcomp == COMPONENT_ID) and mid not in _HIL_IDS:
            self._forward(msg, link, tsys, tcomp)
        if ours:
            handler = self._handlers.get(mid)
            if handler is not None:
                try:
                    handler(msg, link)
                except Exception as exc:  # a handler bug must not stop the loop: count and say so
                    self.stats["handler_errors"] += 1
                    self.statustext(f"autopilot: error handling {msg.get_type()}: {exc}"[:150], link=link)
        self.flush_events()

    def _forward(self, msg, src_link: Link, tsys: int, tcomp: int) -> None:
        if tsys == 0:
            targets = [lk for lk in self.links if lk is not src_link]
        elif tcomp == 0:
            targets = list(
                {id(lk): lk for (s, _c), lk in self.seen.items() if s == tsys and lk is not src_link}.values()
            )
        else:
            link = self.seen.get((tsys, tcomp))
            targets = [] if link is None or link is src_link else [link]
        if not targets:
            return
        buf = msg.get_msgbuf()
        logged = False
        for link in targets:
            link.send(buf)
            if link.gcs_side and not logged:
                self._log(buf)
                logged = True
        self.stats["forwarded"] += 1

    # ------------------------------------------------------------------ periodic
    def flush_events(self) -> None:
        """Commander events -> STATUSTEXT; HEARTBEAT and EXTENDED_SYS_STATE right after every
        visible change (clients wait for the mode and the landed state)."""
        cmd = self.host.commander
        for severity, text in cmd.pop_events():
            self.statustext(text, severity, throttle=False)
        if cmd.version != self._heartbeat_version:
            self.send_heartbeat()
            for msg in self._ext_state_msgs():
                self._send_msg(msg)

    def send_heartbeat(self) -> None:
        cmd = self.host.commander
        self._heartbeat_version = cmd.version
        self._last_hb_wall = self.wall_s()
        buf = self._pack(
            self.mav.heartbeat_encode(
                mavlink2.MAV_TYPE_QUADROTOR,
                mavlink2.MAV_AUTOPILOT_PX4,
                cmd.base_mode,
                cmd.custom_mode,
                int(cmd.system_status),
            )
        )
        self.sim.send(buf)
        self._send_gcs(buf)

    def send_telemetry(self, now_s: float) -> None:
        """Every stream due at the autopilot time ``now_s`` [s].

        Called once per exchange: until the earliest stream is due it costs one comparison. The
        messages of one call go out together, several frames per datagram (up to
        :data:`TELEMETRY_DATAGRAM_BYTES`, as PX4 batches its streams): one send per ground link
        instead of one per message. The tlog still gets one record per message."""
        if now_s < self._next_due_s:
            return
        batch: list[bytes] = []
        for mid, st in self.streams.items():
            if st.interval_s is None or now_s < st.next_s:
                continue
            msgs = () if mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT else self._builders[mid]()
            if not msgs and mid != mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
                # nothing yet (no state, no command): the stream stays due, so the first message
                # goes out at once (e.g. the command of a step run again at the same time on arming)
                continue
            if now_s > st.next_s + 2 * st.interval_s or now_s < st.next_s - 2 * st.interval_s:
                st.next_s = now_s + st.interval_s  # late or clock reset: no burst
            else:
                st.next_s += st.interval_s
            if mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
                self.send_heartbeat()
                continue
            for msg in msgs:
                buf = self._pack(msg)
                self._log(buf)
                batch.append(buf)
        if batch:
            self._send_batch(batch)
        self._next_due_s = min(
            (st.next_s for st in self.streams.values() if st.interval_s is not None), default=math.inf
        )

    def send_loop_timing(self, report: dict, jitter: bool = True) -> None:
        """The control loop's timing of the last second as NAMED_VALUE_FLOAT to the ground links
        (``time_boot_ms`` = autopilot clock): LOOP_P50, LOOP_P99, LOOP_MAX = step period [us]
        (wall time between control step starts), LOOP_JIT99 = p99 of |period - 1/rate| [us]
        (wall-clock mode only: in lockstep the period follows the simulator), LOOP_OVR =
        deadlines missed in that second, LOOP_LOAD = busy share of the wall time [%]."""
        t = self._time_boot_ms()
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

    def reset_streams(self, now_s: float) -> None:
        for st in self.streams.values():
            st.next_s = now_s
        self._next_due_s = -math.inf

    def housekeeping(self) -> None:
        """Wall-clock duties: pending PARAM_VALUEs, events, and HEARTBEAT + SYS_STATUS at least
        once per wall second: the streams run on the autopilot clock, which stands still without
        a simulator and while it is paused, and is slow below real time; ground stations drop a
        vehicle after a few seconds without a heartbeat (MAVSDK ~3 s)."""
        self._send_param_burst()
        if self.wall_s() - self._last_hb_wall >= 1.0:
            self.send_heartbeat()
            for msg in self._sys_status_msgs():
                self._send_msg(msg)
        self.flush_events()

    # ------------------------------------------------------------------ telemetry builders
    def _time_boot_ms(self) -> int:
        # truncated like PX4's, but robust to binary rounding: 0.544 s * 1000 = 543.9999... -> 544
        return int(math.floor(self.host.now_s * 1000.0 + 1e-6)) & 0xFFFFFFFF

    def _heartbeat_msgs(self):
        return ()

    def _sys_status_msgs(self):
        cmd = self.host.commander
        health = ((_SENSORS | _CONTROL | _PREARM) if cmd.sim_ok else _CONTROL) | _NO_FENCE_BREACH
        enabled = _SENSORS | _PREARM | (_CONTROL if cmd.armed else 0)
        s = self.host.stats
        load = min(max(int(s.get("load_permille", 0)), 0), 1000)  # d%: busy share of the wall time
        return (
            self.mav.sys_status_encode(
                _SENSORS | _CONTROL | _PREARM,
                enabled,
                health,
                load,
                0xFFFF,
                -1,
                -1,
                0,
                min(self.stats["dropped"] + sum(lk.stats["dropped"] for lk in self.links), 0xFFFF),
                min(int(s.get("overruns", 0)), 0xFFFF),
                min(int(s.get("control_errors", 0)), 0xFFFF),
                0,
                0,
            ),
        )

    def _ext_state_msgs(self):
        return (
            self.mav.extended_sys_state_encode(
                mavlink2.MAV_VTOL_STATE_UNDEFINED, int(self.host.commander.landed_state)
            ),
        )

    def _attitude_msgs(self):
        st = self.host.state
        if st is None:
            return ()
        w, x, y, z = (float(c) for c in st.q_wxyz)
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        a = self._att
        a.time_boot_ms = self._time_boot_ms()
        a.roll, a.pitch, a.yaw = roll, pitch, yaw
        a.rollspeed, a.pitchspeed, a.yawspeed = (float(c) for c in st.omega_frd_rad_s)
        return (a,)

    def _attitude_q_msgs(self):
        st = self.host.state
        if st is None:
            return ()
        a = self._attq
        a.time_boot_ms = self._time_boot_ms()
        a.q1, a.q2, a.q3, a.q4 = (float(c) for c in st.q_wxyz)
        a.rollspeed, a.pitchspeed, a.yawspeed = (float(c) for c in st.omega_frd_rad_s)
        return (a,)

    def _local_position_msgs(self):
        st = self.host.state
        if st is None:
            return ()
        m = self._lpos
        m.time_boot_ms = self._time_boot_ms()
        m.x, m.y, m.z = (float(c) for c in st.position_ned_m)
        m.vx, m.vy, m.vz = (float(c) for c in st.velocity_ned_m_s)
        return (m,)

    def _target_msgs(self):
        cmd = self.host.command
        traj = self.host.commander.trajectory
        if cmd is None or traj is None:
            return ()
        c = cmd.control
        m = self._target
        m.time_boot_ms = self._time_boot_ms()
        m.x, m.y, m.z = (float(v) for v in c.x_ref_ned_m)
        m.vx, m.vy, m.vz = (float(v) for v in c.v_desired_ned_m_s)
        try:
            m.yaw = float(traj.sample(c.t1_s).yaw_rad)
        except ValueError:
            m.yaw = 0.0
        return (m,)

    def _named_msgs(self):
        cmd = self.host.command
        if cmd is None:
            return ()
        t = self._time_boot_ms()
        self._att_err.time_boot_ms = self._t1.time_boot_ms = self._thrust.time_boot_ms = t
        self._att_err.value = float(cmd.control.att_err_rad)
        self._t1.value = float(cmd.control.t1_s)
        self._thrust.value = float(cmd.thrust_n)
        return (self._att_err, self._t1, self._thrust)

    def _debug_vect_msgs(self):
        cmd = self.host.command
        if cmd is None:
            return ()
        t_us = int(self.host.now_s * 1e6)
        m = self._v1
        m.time_usec = t_us
        m.x, m.y, m.z = (float(v) for v in cmd.control.v_desired_ned_m_s)
        tau = self._tau
        tau.time_usec = t_us
        tau.x, tau.y, tau.z = (float(v) for v in cmd.torque_frd_nm)
        return (m, tau)

    def _actuator_output_msgs(self):
        cmd = self.host.command
        if cmd is None:  # no control step output (disarmed, idle): nothing, as for V1, T1, ...
            return ()
        m = self._aos
        m.time_usec = int(self.host.now_s * 1e6)
        if cmd.motor_speeds_rad_s is None:  # ideal wrench: no rotors
            m.active = 0
            m.actuator = [_NAN] * 32
        else:
            w = cmd.motor_speeds_rad_s[:32]
            out = [0.0] * 32
            out[: len(w)] = (float(v) for v in w)
            m.active = (1 << len(w)) - 1
            m.actuator = out
        return (m,)

    def _global_position_msgs(self):
        st = self.host.state
        if st is None:
            return ()
        lat, lon, alt = ned_to_geodetic(*self.home, st.position_ned_m)
        home_z = float(self.host.commander.home_ned_m[2])
        v = st.velocity_ned_m_s
        hdg = math.degrees(yaw_of(st.q_wxyz)) % 360.0
        return (
            self.mav.global_position_int_encode(
                self._time_boot_ms(),
                _clip_int(lat * 1e7, -900000000, 900000000),
                _clip_int(lon * 1e7, -1800000000, 1800000000),
                _clip_int(alt * 1000.0, -(2**31), 2**31 - 1),
                _clip_int((home_z - st.position_ned_m[2]) * 1000.0, -(2**31), 2**31 - 1),
                _clip_int(v[0] * 100, -32768, 32767),
                _clip_int(v[1] * 100, -32768, 32767),
                _clip_int(v[2] * 100, -32768, 32767),
                _clip_int(hdg * 100, 0, 35999),
            ),
        )

    def _gps_msgs(self):
        st = self.host.state
        if st is None:
            return ()
        lat, lon, alt = ned_to_geodetic(*self.home, st.position_ned_m)
        v = st.velocity_ned_m_s
        ground = math.hypot(v[0], v[1])
        cog = math.degrees(math.atan2(v[1], v[0])) % 360.0 if ground > 0.1 else 0.0
        return (
            self.mav.gps_raw_int_encode(
                int(self.host.now_s * 1e6),
                mavlink2.GPS_FIX_TYPE_3D_FIX,
                _clip_int(lat * 1e7, -900000000, 900000000),
                _clip_int(lon * 1e7, -1800000000, 1800000000),
                _clip_int(alt * 1000.0, -(2**31), 2**31 - 1),
                50,
                80,
                _clip_int(ground * 100, 0, 65534),
                _clip_int(cog * 100, 0, 35999),
                16,
            ),
        )

    def _vfr_hud_msgs(self):
        """Ground speed [m/s] as 'airspeed' too (no airspeed sensor, no wind estimate), heading
        [deg], throttle = mean normalised rotor speed command [%] (0 for the ideal wrench), AMSL
        altitude [m], climb rate [m/s, up]."""
        st = self.host.state
        if st is None:
            return ()
        v = st.velocity_ned_m_s
        speed = math.sqrt(float(v @ v))
        cmd = self.host.command
        throttle = 0
        if cmd is not None and cmd.motor_speeds_rad_s is not None:
            throttle = _clip_int(100.0 * float(np.mean(self.host.controls[: len(cmd.motor_speeds_rad_s)])), 0, 100)
        alt = self.home[2] - float(st.position_ned_m[2])
        return (
            self.mav.vfr_hud_encode(
                speed,
                math.hypot(v[0], v[1]),
                _clip_int(math.degrees(yaw_of(st.q_wxyz)) % 360.0, 0, 359),
                throttle,
                alt,
                -float(v[2]),
            ),
        )

    def _altitude_msgs(self):
        """Heights [m] of the vehicle: AMSL (home altitude - z), local (-z), above home, and above
        the ground plane z = 0 (terrain and bottom clearance: the simulated ground is flat)."""
        st = self.host.state
        if st is None:
            return ()
        up = -float(st.position_ned_m[2])
        amsl = self.home[2] + up
        home_up = -float(self.host.commander.home_ned_m[2])
        return (self.mav.altitude_encode(int(self.host.now_s * 1e6), amsl, amsl, up, up - home_up, up, up),)

    def _system_time_msgs(self):
        return (self.mav.system_time_encode(self.unix_us(), self._time_boot_ms()),)

    def _odometry_msgs(self):
        """The full-precision state the autopilot flies on (the simulator's truth over HIL):
        position NED [m], q, velocity in body FRD [m/s] (child frame, as PX4 sends it), body
        rates [rad/s]; covariances unknown (NaN)."""
        st = self.host.state
        if st is None:
            return ()
        v_frd = st.R.T @ st.velocity_ned_m_s
        unknown = [_NAN] + [0.0] * 20
        return (
            self.mav.odometry_encode(
                int(self.host.now_s * 1e6),
                mavlink2.MAV_FRAME_LOCAL_NED,
                mavlink2.MAV_FRAME_BODY_FRD,
                *(float(c) for c in st.position_ned_m),
                [float(c) for c in st.q_wxyz],
                *(float(c) for c in v_frd),
                *(float(c) for c in st.omega_frd_rad_s),
                unknown,
                unknown,
                0,
                mavlink2.MAV_ESTIMATOR_TYPE_NAIVE,
                100,
            ),
        )

    def _home_msgs(self):
        h = self.host.commander.home_ned_m
        lat, lon, alt = ned_to_geodetic(*self.home, h)
        return (
            self.mav.home_position_encode(
                _clip_int(lat * 1e7, -900000000, 900000000),
                _clip_int(lon * 1e7, -1800000000, 1800000000),
                _clip_int(alt * 1000.0, -(2**31), 2**31 - 1),
                float(h[0]),
                float(h[1]),
                float(h[2]),
                [1.0, 0.0, 0.0, 0.0],
                0.0,
                0.0,
                0.0,
                int(self.host.now_s * 1e6),
            ),
        )

    def _autopilot_version_msgs(self):
        caps = (
            mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE  # int params as PX4 sends them
            | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        )
        return (
            self.mav.autopilot_version_encode(
                caps,
                FLIGHT_SW_VERSION,
                0,
                0,
                0,
                FLIGHT_CUSTOM_VERSION,
                [0] * 8,
                [0] * 8,
                0,
                0,
                0xD1FF_0000 + self.instance + 1,
            ),
        )

    # ------------------------------------------------------------------ handlers
    def _on_heartbeat(self, msg, link: Link) -> None:
        # any heartbeat arriving on a ground link (GCS, MAVSDK, companion) keeps the datalink alive
        if link.gcs_side:
            self.host.commander.on_gcs_heartbeat(self.wall_s())

    def _ack(self, msg, link: Link, command: int, decision: Decision) -> None:
        self._send_msg(
            self.mav.command_ack_encode(
                command, int(decision.result), 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            ),
            link,
        )
        if decision.reason:
            self.statustext(decision.reason, mavlink2.MAV_SEVERITY_WARNING, link)

    def _on_command(self, msg, link: Link) -> None:
        if msg.target_component == 0 and msg.command not in self._commands:
            if msg.command in _SIM_COMMANDS:
                return  # a broadcast the simulator component answers (it was forwarded)
            # nobody in this system knows it: say so now rather than let the sender time out
        if msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_COMMAND_INT:
            params = [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z]
        else:
            params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
        params = [None if (p is None or p != p) else float(p) for p in params]  # NaN = unset
        handler = self._commands.get(msg.command)
        if handler is None:
            decision, after = Decision(Result.UNSUPPORTED), None
        else:
            decision, after = handler(params)
        self._ack(msg, link, msg.command, decision)
        if after is not None and decision.accepted:
            for m in after:
                self._send_msg(m, link)

    def _command_table(self) -> dict:
        return {
            mavlink2.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm,
            mavlink2.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            mavlink2.MAV_CMD_NAV_LAND: self._cmd_land,
            mavlink2.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_message_interval,
            mavlink2.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_capabilities,
            mavlink2.MAV_CMD_PREFLIGHT_STORAGE: self._cmd_storage,
        }

    def _now_wall_state(self):
        h = self.host
        return h.now_s, self.wall_s(), h.state

    def _cmd_arm(self, p):
        now, wall, st = self._now_wall_state()
        force = p[1] is not None and int(p[1]) == FORCE_MAGIC
        if p[0] is not None and p[0] >= 0.5:
            return self.host.commander.arm(now, wall, st, force), None
        return self.host.commander.disarm(now, st, force), None

    def _cmd_takeoff(self, p):
        now, wall, st = self._now_wall_state()
        return self.host.commander.takeoff(now, st, p[6]), None

    def _cmd_land(self, p):
        now, wall, st = self._now_wall_state()
        return self.host.commander.land(now, st), None

    def _cmd_set_mode(self, p):
        now, wall, st = self._now_wall_state()
        base = int(p[0] or 0)
        if not base & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Decision(Result.DENIED, "set mode denied: only custom (PX4) modes, set base mode bit 1"), None
        return self.host.commander.set_mode(now, wall, st, int(p[1] or 0), int(p[2] or 0)), None

    def _cmd_message_interval(self, p):
        if p[0] is None:
            return Decision(Result.DENIED, "SET_MESSAGE_INTERVAL: param1 (message id) missing"), None
        mid = int(p[0])
        st = self.streams.get(mid)
        if st is None:
            return Decision(Result.DENIED, f"SET_MESSAGE_INTERVAL: message {mid} is not streamed here"), None
        interval = p[1]
        if interval is None or interval == 0:
            st.interval_s = _interval_s(DEFAULT_RATES_HZ[mid])
        elif interval < 0:
            st.interval_s = None
        else:
            st.interval_s = max(interval * 1e-6, 1e-3)
        st.next_s = self.host.now_s
        self._next_due_s = -math.inf  # re-evaluated at the next send_telemetry
        return Decision(Result.ACCEPTED), None

    def _cmd_request_message(self, p):
        mid = -1 if p[0] is None else int(p[0])
        builder = self._builders.get(mid)
        if mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
            self._heartbeat_version = -1
            return Decision(Result.ACCEPTED), ()
        if builder is None:
            return Decision(Result.UNSUPPORTED), None
        msgs = builder()
        if not msgs:
            return Decision(Result.TEMPORARILY_REJECTED, f"message {mid} not available yet"), None
        return Decision(Result.ACCEPTED), msgs

    def _cmd_capabilities(self, p):
        return Decision(Result.ACCEPTED), self._autopilot_version_msgs()

    def _cmd_storage(self, p):
        return self.host.storage(int(p[0] or 0)), None

    # parameters
    def _param_msg(self, index: int):
        params = self.host.params
        name = params.name_at(index)
        spec = params.spec(name)
        is_int = spec.type == "int"
        return self.mav.param_value_encode(
            name.encode("ascii"),
            encode_param_value(params[name], is_int),
            mavlink2.MAV_PARAM_TYPE_INT32 if is_int else mavlink2.MAV_PARAM_TYPE_REAL32,
            len(params),
            index,
        )

    def _on_param_list(self, msg, link: Link) -> None:
        if msg.target_system not in (0, self.system_id):
            return
        self._param_queue = [q for q in self._param_queue if q[0] is not link]
        self._param_queue.extend((link, i) for i in range(len(self.host.params)))
        self._send_param_burst()

    def _send_param_burst(self) -> None:
        for _ in range(min(PARAM_BURST, len(self._param_queue))):
            link, i = self._param_queue.pop(0)
            self._send_msg(self._param_msg(i), link)

    def _lookup(self, msg) -> int | None:
        params = self.host.params
        try:
            if getattr(msg, "param_index", -1) >= 0:
                params.name_at(msg.param_index)
                return int(msg.param_index)
            return params.index(msg.param_id)
        except Exception:
            return None

    def _on_param_read(self, msg, link: Link) -> None:
        i = self._lookup(msg)
        if i is None:
            if msg.target_component == COMPONENT_ID:
                self.statustext(f"unknown parameter {msg.param_id!r} / index {msg.param_index}", link=link)
            return
        self._send_msg(self._param_msg(i), link)

    def _on_param_set(self, msg, link: Link) -> None:
        params = self.host.params
        name = msg.param_id
        try:
            index = params.index(name)
        except Exception:
            if msg.target_component == COMPONENT_ID:
                self.statustext(f"unknown parameter {name!r}", link=link)
            return
        reason = None
        for candidate in decode_param_value(msg.param_value, msg.param_type):
            reason = self.host.set_param(name, candidate)
            if reason is None:
                break
        if reason is not None:
            self.statustext(f"param {name} rejected: {reason}"[:150], link=link)
            self._send_msg(self._param_msg(index), link)
        else:
            self._send_msg(self._param_msg(index))  # every ground link sees the change

    # modes, offboard, misc
    def _on_set_mode(self, msg, link: Link) -> None:
        if msg.target_system != self.system_id:
            return
        now, wall, st = self._now_wall_state()
        cm = int(msg.custom_mode)
        d = self.host.commander.set_mode(now, wall, st, (cm >> 16) & 0xFF, (cm >> 24) & 0xFF)
        if d.reason:
            self.statustext(d.reason, link=link)

    def _on_setpoint(self, msg, link: Link) -> None:
        now, wall, st = self._now_wall_state()
        f = SetpointFields(
            msg.time_boot_ms,
            msg.coordinate_frame,
            msg.type_mask,
            msg.x,
            msg.y,
            msg.z,
            msg.vx,
            msg.vy,
            msg.vz,
            msg.afx,
            msg.afy,
            msg.afz,
            msg.yaw,
            msg.yaw_rate,
        )
        d = self.host.commander.on_setpoint(f, now, wall, st, sender=(msg.get_srcSystem(), msg.get_srcComponent()))
        if d.reason:
            self.statustext(d.reason, link=link)

    def _on_ping(self, msg, link: Link) -> None:
        if msg.target_system == 0 and msg.target_component == 0:  # a request, not an answer
            self._send_msg(
                self.mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()), link
            )

    def _on_timesync(self, msg, link: Link) -> None:
        if msg.tc1 == 0:
            reply = self.mav.timesync_encode(int(self.host.now_s * 1e9), msg.ts1)
            self._send_msg(reply, link)

    def _on_mission_request_list(self, msg, link: Link) -> None:
        self._send_msg(
            self.mav.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type), link
        )

    def _on_mission_clear(self, msg, link: Link) -> None:
        self._send_msg(
            self.mav.mission_ack_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), mavlink2.MAV_MISSION_ACCEPTED, msg.mission_type
            ),
            link,
        )

    def _on_mission_count(self, msg, link: Link) -> None:
        result = mavlink2.MAV_MISSION_ACCEPTED if msg.count == 0 else mavlink2.MAV_MISSION_UNSUPPORTED
        self._send_msg(
            self.mav.mission_ack_encode(msg.get_srcSystem(), msg.get_srcComponent(), result, msg.mission_type), link
        )
        if msg.count:
            self.statustext("missions unsupported: use offboard setpoints", link=link)

    def _on_ftp(self, msg, link: Link) -> None:
        """Always NAK (error 'unknown command'), so MAVProxy/QGC fall back to the param protocol."""
        req = bytes(msg.payload)
        seq = struct.unpack_from("<H", req, 0)[0] if len(req) >= 2 else 0
        session = req[2] if len(req) > 2 else 0
        opcode = req[3] if len(req) > 3 else 0
        payload = bytearray(251)
        struct.pack_into("<HBBBBBxI", payload, 0, (seq + 1) & 0xFFFF, session, 129, 1, opcode, 0, 0)
        payload[12] = 9  # kErrUnknownCommand
        self._send_msg(
            self.mav.file_transfer_protocol_encode(0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload)), link
        )

    def close(self) -> None:
        for link in self.links:
            link.close()
