"""Telemetry: which streams run at which rate, and the messages each is built from.

Every builder is a function of a :class:`Snapshot` of the autopilot (taken once per send, only
when a stream is due) that returns packed frames, using the :class:`Encoder` (its sequence
counter is the node's): no I/O, no clock. The messages streamed at up to the control rate are
packed by the struct codec (``sitl_common.hil_codec``, byte-identical to pymavlink), the rest by
pymavlink. The node decides when (:class:`Streams`, on the autopilot clock = simulated time in
lockstep) and where.

Streams and default rates: :data:`DEFAULT_RATES_HZ` (as PX4 on a GCS link, plus the control
step's outputs at 50 Hz for plots). The control step's outputs, for the run log's columns (all
the command of the latest control step, i.e. what the in-process runner logs on that row):
POSITION_TARGET_LOCAL_NED x_d(t1), v_1, yaw; NAMED_VALUE_FLOAT ``ATT_ERR`` [rad], ``T1`` [s],
``THRUST`` [N] (the realised collective thrust f); DEBUG_VECT ``V1`` [m/s NED], ``TAU`` [N m
FRD] (the realised torque); ACTUATOR_OUTPUT_STATUS: ``actuator[i]`` = commanded speed of motor
i+1 [rad/s] (paper numbering), ``active`` = bitmask of the motors (0 with the ideal-wrench
actuator, values NaN). None of these while no control step flies (disarmed, armed on idle); a
stream with nothing to send stays due, so the first command after arming goes out at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.laws.types import ActuatorCommand, VehicleState
from autopilot.mavlink import battery, estimator_status, orbit_status, standard_modes
from sitl_common.geodesy import LocalTangentPlane
from sitl_common.hil_codec import HilCodec
from sitl_common.rotation import euler_zyx, yaw_of

# AUTOPILOT_VERSION.flight_sw_version in PX4's layout (major << 24 | minor << 16 | patch << 8 |
# type): the PX4 release whose MAVLink interface this autopilot follows (custom modes, bytewise
# int parameters, offboard), because QGroundControl warns on every connection of a "PX4" below
# 1.4.1. This project's own version goes in flight_custom_version.
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # PX4 interface 1.15.0, release
FLIGHT_CUSTOM_VERSION = list(b"dtsitl01")  # 8 bytes: this project, interface revision 01
CAPABILITIES = (
    mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE  # int params as PX4 sends them
    | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)

DEFAULT_RATES_HZ: dict[int, float | None] = {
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
    mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,  # the simulator's battery, once it reports one
    standard_modes.MSGID_CURRENT_MODE: 1.0,  # and at every change of mode
    estimator_status.MSGID_ESTIMATOR_STATUS: estimator_status.RATE_HZ,  # with EST_TYPE 1 only
    orbit_status.MSGID_ORBIT_EXECUTION_STATUS: orbit_status.RATE_HZ,  # while orbiting only
}
# streams whose builder may have nothing for good (no battery): not due again at every exchange
NOT_DUE_WHEN_EMPTY = frozenset(
    {
        mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS,
        estimator_status.MSGID_ESTIMATOR_STATUS,
        orbit_status.MSGID_ORBIT_EXECUTION_STATUS,
    }
)
MIN_INTERVAL_S = 1e-3
# SET_MESSAGE_INTERVAL floor, in control periods: a hair under one, so that a stream asked for
# at the control rate (sitl-gcs asks 0.975 periods) goes out at every step without skipping one
FLOOR_PERIODS = 0.9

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
_BATTERY = mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY  # present, enabled and healthy above critical
# Geofence: present and enabled once one is uploaded (or GF_MAX_*_DIST set), its health bit clear
# while breached. Without one its health bit stays set, else ground stations (MAVProxy's fence
# module) announce a "fence breach" on connecting.
_NO_FENCE_BREACH = mavlink2.MAV_SYS_STATUS_GEOFENCE
_NAN = float("nan")


class Snapshot(NamedTuple):
    """What the builders read, taken once per telemetry send. Units as in the names; ``stats``
    the autopilot's counters (steps, overruns, control_errors, load_permille)."""

    now_s: float
    unix_us: int
    state: VehicleState | None
    command: ActuatorCommand | None
    trajectory: Any  # autopilot.laws.trajectory.Trajectory | None
    home_ned_m: Any  # (3,)
    ltp: LocalTangentPlane
    armed: bool
    sim_ok: bool
    landed_state: int  # MAV_LANDED_STATE
    stats: dict
    dropped: int
    instance: int
    max_speed_rad_s: float
    custom_mode: int = 0  # PX4's, as the HEARTBEAT reports it
    battery: Any = None  # autopilot.vehicle.failsafes.BatteryReport | None (no battery yet)
    battery_level: int = 0  # the battery failsafe's: 0 ok, 1 low, 2 critical, 3 emergency
    estimator: Any = None  # Estimator.status() with EST_TYPE 1, else None
    orbit: Any = None  # autopilot.vehicle.orbit.OrbitSpec while orbiting, else None
    fence: Any = None  # (a geofence is set, it is breached now): autopilot.vehicle.geofence

    @property
    def time_boot_ms(self) -> int:
        # truncated like PX4's, but robust to binary rounding: 0.544 s * 1000 = 543.9999... -> 544
        return int(math.floor(self.now_s * 1000.0 + 1e-6)) & 0xFFFFFFFF

    @property
    def time_usec(self) -> int:
        # uint64 fields: int(2**64 - 1 us * 1e-6 * 1e6) rounds up to 2**64, which struct refuses
        return min(int(self.now_s * 1e6), 0xFFFFFFFFFFFFFFFF)


# the streams at up to the control rate: packed by the struct codec
FAST_MESSAGES = (
    "ATTITUDE",
    "ATTITUDE_QUATERNION",
    "LOCAL_POSITION_NED",
    "POSITION_TARGET_LOCAL_NED",
    "NAMED_VALUE_FLOAT",
    "DEBUG_VECT",
    "ACTUATOR_OUTPUT_STATUS",
)
_TARGET_MASK = 64 | 128 | 256 | 2048  # POSITION_TARGET_LOCAL_NED: position, velocity, yaw used
_NO_OFFSET_Q = (0.0, 0.0, 0.0, 0.0)  # ATTITUDE_QUATERNION.repr_offset_q: none
_NAN32 = (_NAN,) * 32


class Encoder:
    """Packs frames with the node's pymavlink encoder ``mav`` (one sequence counter per link)."""

    def __init__(self, mav):
        self.mav = mav
        self._codecs = {
            name: HilCodec(getattr(mavlink2, f"MAVLink_{name.lower()}_message"), mav.srcSystem, mav.srcComponent)
            for name in FAST_MESSAGES
        }

    def frame(self, name: str, *values) -> bytes:
        """One frame of a :data:`FAST_MESSAGES` message from its flat values (wire order)."""
        mav = self.mav
        seq = mav.seq
        mav.seq = (seq + 1) & 0xFF
        return self._codecs[name].pack(seq, *values)

    def message(self, msg) -> bytes:
        """One frame of a pymavlink message object."""
        mav = self.mav
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        return buf


def clip_int(v: float, lo: int, hi: int) -> int:
    """Round and clip into an integer field; NaN becomes 0, never an exception."""
    if v != v:
        return 0
    return lo if v <= lo else hi if v >= hi else int(round(v))


def _lat_lon_alt(s: Snapshot, ned) -> tuple[int, int, int]:
    """degE7, degE7, mm AMSL of a NED point."""
    lat, lon, alt = s.ltp.to_geodetic(float(ned[0]), float(ned[1]), float(ned[2]))
    return (
        clip_int(lat * 1e7, -900000000, 900000000),
        clip_int(lon * 1e7, -1800000000, 1800000000),
        clip_int(alt * 1000.0, -(2**31), 2**31 - 1),
    )


def sys_status(e: Encoder, s: Snapshot) -> tuple:
    fence_on, fence_breached = s.fence or (False, False)
    health = ((_SENSORS | _CONTROL | _PREARM) if s.sim_ok else _CONTROL) | (0 if fence_breached else _NO_FENCE_BREACH)
    enabled = _SENSORS | _PREARM | (_CONTROL if s.armed else 0) | (_NO_FENCE_BREACH if fence_on else 0)
    present = _SENSORS | _CONTROL | _PREARM | (_NO_FENCE_BREACH if fence_on else 0)
    if s.battery is not None:
        present, enabled = present | _BATTERY, enabled | _BATTERY
        health |= _BATTERY if s.battery_level < 2 else 0
    load = min(max(int(s.stats.get("load_permille", 0)), 0), 1000)  # d%: busy share of the wall time
    return (
        e.message(e.mav.sys_status_encode(
            present, enabled, health, load, *battery.sys_status_fields(s.battery), 0,
            min(s.dropped, 0xFFFF),
            min(int(s.stats.get("overruns", 0)), 0xFFFF),
            min(int(s.stats.get("control_errors", 0)), 0xFFFF),
            0, 0,
        )),
    )  # fmt: skip


def extended_sys_state(e: Encoder, s: Snapshot) -> tuple:
    return (e.message(e.mav.extended_sys_state_encode(mavlink2.MAV_VTOL_STATE_UNDEFINED, s.landed_state)),)


def attitude(e: Encoder, s: Snapshot) -> tuple:
    st = s.state
    if st is None:
        return ()
    w = st.omega_frd_rad_s
    return (e.frame("ATTITUDE", s.time_boot_ms, *euler_zyx(st.q_wxyz), w[0], w[1], w[2]),)


def attitude_quaternion(e: Encoder, s: Snapshot) -> tuple:
    st = s.state
    if st is None:
        return ()
    q, w = st.q_wxyz, st.omega_frd_rad_s
    return (e.frame("ATTITUDE_QUATERNION", s.time_boot_ms, q[0], q[1], q[2], q[3], w[0], w[1], w[2], *_NO_OFFSET_Q),)


def local_position(e: Encoder, s: Snapshot) -> tuple:
    st = s.state
    if st is None:
        return ()
    p, v = st.position_ned_m, st.velocity_ned_m_s
    return (e.frame("LOCAL_POSITION_NED", s.time_boot_ms, p[0], p[1], p[2], v[0], v[1], v[2]),)


def position_target(e: Encoder, s: Snapshot) -> tuple:
    cmd, traj = s.command, s.trajectory
    if cmd is None or traj is None:
        return ()
    c = cmd.control
    try:
        yaw = float(traj.sample(c.t1_s).yaw_rad)
    except ValueError:
        yaw = 0.0
    x, v = c.x_ref_ned_m, c.v_desired_ned_m_s
    return (
        e.frame(
            "POSITION_TARGET_LOCAL_NED", s.time_boot_ms, x[0], x[1], x[2], v[0], v[1], v[2], 0.0, 0.0, 0.0, yaw, 0.0,
            _TARGET_MASK, mavlink2.MAV_FRAME_LOCAL_NED,
        ),
    )  # fmt: skip


def named_values(e: Encoder, s: Snapshot) -> tuple:
    cmd = s.command
    if cmd is None:
        return ()
    t = s.time_boot_ms
    return (
        e.frame("NAMED_VALUE_FLOAT", t, cmd.control.att_err_rad, b"ATT_ERR"),
        e.frame("NAMED_VALUE_FLOAT", t, cmd.control.t1_s, b"T1"),
        e.frame("NAMED_VALUE_FLOAT", t, cmd.thrust_n, b"THRUST"),
    )


def debug_vectors(e: Encoder, s: Snapshot) -> tuple:
    cmd = s.command
    if cmd is None:
        return ()
    t_us = s.time_usec
    v, tau = cmd.control.v_desired_ned_m_s, cmd.torque_frd_nm
    return (
        e.frame("DEBUG_VECT", t_us, v[0], v[1], v[2], b"V1"),
        e.frame("DEBUG_VECT", t_us, tau[0], tau[1], tau[2], b"TAU"),
    )


def actuator_outputs(e: Encoder, s: Snapshot) -> tuple:
    cmd = s.command
    if cmd is None:  # no control step output (disarmed, idle): nothing, as for V1, T1, ...
        return ()
    if cmd.motor_speeds_rad_s is None:  # ideal wrench: no rotors
        return (e.frame("ACTUATOR_OUTPUT_STATUS", s.time_usec, 0, *_NAN32),)
    w = cmd.motor_speeds_rad_s[:32].tolist()
    return (e.frame("ACTUATOR_OUTPUT_STATUS", s.time_usec, (1 << len(w)) - 1, *w, *(0.0,) * (32 - len(w))),)


def global_position(e: Encoder, s: Snapshot) -> tuple:
    st = s.state
    if st is None:
        return ()
    lat, lon, alt = _lat_lon_alt(s, st.position_ned_m)
    v = st.velocity_ned_m_s
    hdg = math.degrees(yaw_of(st.q_wxyz)) % 360.0
    return (
        e.message(e.mav.global_position_int_encode(
            s.time_boot_ms, lat, lon, alt,
            clip_int((float(s.home_ned_m[2]) - st.position_ned_m[2]) * 1000.0, -(2**31), 2**31 - 1),
            clip_int(v[0] * 100, -32768, 32767),
            clip_int(v[1] * 100, -32768, 32767),
            clip_int(v[2] * 100, -32768, 32767),
            clip_int(hdg * 100, 0, 35999),
        )),
    )  # fmt: skip


def gps_raw(e: Encoder, s: Snapshot) -> tuple:
    st = s.state
    if st is None:
        return ()
    lat, lon, alt = _lat_lon_alt(s, st.position_ned_m)
    v = st.velocity_ned_m_s
    ground = math.hypot(v[0], v[1])
    cog = math.degrees(math.atan2(v[1], v[0])) % 360.0 if ground > 0.1 else 0.0
    return (
        e.message(e.mav.gps_raw_int_encode(
            s.time_usec, mavlink2.GPS_FIX_TYPE_3D_FIX, lat, lon, alt, 50, 80,
            clip_int(ground * 100, 0, 65534), clip_int(cog * 100, 0, 35999), 16,
        )),
    )  # fmt: skip


def vfr_hud(e: Encoder, s: Snapshot) -> tuple:
    """Ground speed [m/s] as 'airspeed' too (no airspeed sensor, no wind estimate), heading
    [deg], throttle = mean rotor speed command / maximum [%] (0 for the ideal wrench), AMSL
    altitude [m], climb rate [m/s, up]."""
    st = s.state
    if st is None:
        return ()
    v = st.velocity_ned_m_s
    cmd = s.command
    throttle = 0
    if cmd is not None and cmd.motor_speeds_rad_s is not None and s.max_speed_rad_s > 0:
        throttle = clip_int(100.0 * float(cmd.motor_speeds_rad_s.mean()) / s.max_speed_rad_s, 0, 100)
    return (
        e.message(e.mav.vfr_hud_encode(
            math.sqrt(float(v @ v)), math.hypot(v[0], v[1]),
            clip_int(math.degrees(yaw_of(st.q_wxyz)) % 360.0, 0, 359), throttle,
            s.ltp.alt0_m - float(st.position_ned_m[2]), -float(v[2]),
        )),
    )  # fmt: skip


def altitude(e: Encoder, s: Snapshot) -> tuple:
    """Heights [m] of the vehicle: AMSL (home altitude - z), local (-z), above home, and above
    the ground plane z = 0 (terrain and bottom clearance: the simulated ground is flat)."""
    st = s.state
    if st is None:
        return ()
    up = -float(st.position_ned_m[2])
    amsl = s.ltp.alt0_m + up
    home_up = -float(s.home_ned_m[2])
    return (e.message(e.mav.altitude_encode(s.time_usec, amsl, amsl, up, up - home_up, up, up)),)


def system_time(e: Encoder, s: Snapshot) -> tuple:
    return (e.message(e.mav.system_time_encode(s.unix_us, s.time_boot_ms)),)


def odometry(e: Encoder, s: Snapshot) -> tuple:
    """The full-precision state the autopilot flies on (the simulator's truth over HIL):
    position NED [m], q, velocity in body FRD [m/s] (child frame, as PX4 sends it), body
    rates [rad/s]; covariances unknown (NaN)."""
    st = s.state
    if st is None:
        return ()
    v_frd = st.R.T @ st.velocity_ned_m_s
    unknown = [_NAN] + [0.0] * 20
    return (
        e.message(e.mav.odometry_encode(
            s.time_usec, mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_BODY_FRD,
            *(float(c) for c in st.position_ned_m), [float(c) for c in st.q_wxyz],
            *(float(c) for c in v_frd), *(float(c) for c in st.omega_frd_rad_s),
            unknown, unknown, 0, mavlink2.MAV_ESTIMATOR_TYPE_NAIVE, 100,
        )),
    )  # fmt: skip


def home_position(e: Encoder, s: Snapshot) -> tuple:
    h = s.home_ned_m
    lat, lon, alt = _lat_lon_alt(s, h)
    return (
        e.message(
            e.mav.home_position_encode(
                lat, lon, alt, float(h[0]), float(h[1]), float(h[2]), [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, s.time_usec
            )
        ),
    )


def autopilot_version(e: Encoder, s: Snapshot) -> tuple:
    return (
        e.message(e.mav.autopilot_version_encode(
            CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, FLIGHT_CUSTOM_VERSION, [0] * 8, [0] * 8, 0, 0,
            0xD1FF_0000 + s.instance + 1,
        )),
    )  # fmt: skip


# Builders by message id: the streamed ones, and those only sent on request.
BUILDERS = {
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: attitude,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position,
    mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: position_target,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position,
    mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw,
    mavlink2.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: named_values,
    mavlink2.MAVLINK_MSG_ID_DEBUG_VECT: debug_vectors,
    mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: actuator_outputs,
    mavlink2.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    mavlink2.MAVLINK_MSG_ID_ALTITUDE: altitude,
    mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME: system_time,
    mavlink2.MAVLINK_MSG_ID_ODOMETRY: odometry,
    mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
    mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS: battery.battery_status,
    estimator_status.MSGID_ESTIMATOR_STATUS: estimator_status.estimator_status,
    orbit_status.MSGID_ORBIT_EXECUTION_STATUS: orbit_status.orbit_execution_status,
    standard_modes.MSGID_PROTOCOL_VERSION: standard_modes.protocol_version,
    standard_modes.MSGID_CURRENT_MODE: standard_modes.current_mode,
    standard_modes.MSGID_AVAILABLE_MODES_MONITOR: standard_modes.available_modes_monitor,
}


@dataclass
class Stream:
    interval_s: float | None  # None = off
    next_s: float = 0.0


def interval_of(rate_hz: float | None) -> float | None:
    return None if rate_hz is None else 1.0 / rate_hz


class Streams:
    """The stream schedule of one ground link on the autopilot clock: :meth:`due` lists the
    message ids to send at ``now_s`` and advances their deadlines (late, or after a clock
    reset: no burst).

    ``floor_s``: the shortest interval a stream may have (at least :data:`MIN_INTERVAL_S`).
    The node sets it to :data:`FLOOR_PERIODS` control periods: telemetry goes out at most
    once per control step, so a faster request could not be served anyway; it is clamped
    (:meth:`clamps` says so, and the command is ACCEPTED with a STATUSTEXT)."""

    def __init__(self, floor_s: float = MIN_INTERVAL_S):
        self.streams = {mid: Stream(interval_of(hz)) for mid, hz in DEFAULT_RATES_HZ.items()}
        self.next_due_s = -math.inf  # the earliest deadline of the enabled streams
        self.floor_s = max(float(floor_s), MIN_INTERVAL_S)

    def clamps(self, interval_us: float | None) -> bool:
        """Whether SET_MESSAGE_INTERVAL ``interval_us`` asks for more than the floor allows."""
        return interval_us is not None and 0 < interval_us * 1e-6 < self.floor_s

    def set_interval(self, mid: int, interval_us: float | None, now_s: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: None or 0 = the default rate, < 0 = off, else [us]
        (at most one per ``floor_s``). False when ``mid`` is not streamed here."""
        st = self.streams.get(mid)
        if st is None:
            return False
        if interval_us is None or interval_us == 0:
            st.interval_s = interval_of(DEFAULT_RATES_HZ[mid])
        elif interval_us < 0:
            st.interval_s = None
        else:
            st.interval_s = max(interval_us * 1e-6, self.floor_s)
        st.next_s = now_s
        self.next_due_s = -math.inf
        return True

    def due(self, now_s: float) -> list[int]:
        if now_s < self.next_due_s:
            return []
        return [mid for mid, st in self.streams.items() if st.interval_s is not None and now_s >= st.next_s]

    def sent(self, mid: int, now_s: float) -> None:
        st = self.streams[mid]
        if st.interval_s is None:  # switched off: nothing is due
            return
        if now_s > st.next_s + 2 * st.interval_s or now_s < st.next_s - 2 * st.interval_s:
            st.next_s = now_s + st.interval_s  # late or clock reset: no burst
        else:
            st.next_s += st.interval_s

    def refresh(self) -> None:
        self.next_due_s = min(
            (st.next_s for st in self.streams.values() if st.interval_s is not None), default=math.inf
        )

    def reset(self, now_s: float) -> None:
        for st in self.streams.values():
            st.next_s = now_s
        self.next_due_s = -math.inf
