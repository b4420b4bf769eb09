"""The HIL link contract between ``sitl-sim`` and ``sitl-autopilot``: who talks, which messages,
which field carries which quantity in which frame and unit. docs/architecture.md ("The HIL
link") is the prose version of this module; both processes code against the names here.

Identities: the simulator is (system, :data:`SIM_COMPONENT_ID`), the autopilot (system,
:data:`AUTOPILOT_COMPONENT_ID`); the system id is 1 unless ``--sysid`` says otherwise.

Simulator -> autopilot, one datagram per exchange, all frames with one ``time_usec`` (simulated
time [us]):

1. ``ODOMETRY`` (331), ground truth: frame_id ``MAV_FRAME_LOCAL_NED``; x, y, z NED [m]; q
   body -> NED [w, x, y, z]; child_frame_id ``MAV_FRAME_LOCAL_NED``: vx, vy, vz NED [m/s] (each
   quantity crosses once in the frame the autopilot uses; a ``MAV_FRAME_BODY_FRD`` child frame,
   PX4's default, is also read); rollspeed, pitchspeed, yawspeed body FRD [rad/s];
   covariances unknown (NaN first).
2. ``HIL_SENSOR`` (107), closes the exchange: xacc..zacc specific force FRD [m/s^2], x..zgyro
   FRD [rad/s], x..zmag FRD [gauss], abs_pressure [hPa], pressure_alt [m], temperature [degC],
   fields_updated (the fresh readings: :data:`SENSOR_FIELDS_ACCEL` and :data:`SENSOR_FIELDS_GYRO`
   every exchange, :data:`SENSOR_FIELDS_MAG` and :data:`SENSOR_FIELDS_BARO` at the compass's and
   the barometer's rates; stale fields hold the last reading). The autopilot runs (or holds) its
   control step on it.

Every SIM_GPS_RATE (10 Hz) of simulated time while the GPS is on, ``HIL_GPS`` (113) in PX4's
format sits between the two in that exchange's datagram (same ``time_usec``; a re-sent state
carries it again): lat/lon [degE7], alt AMSL [mm], eph/epv [cm], ground speed and vn/ve/vd
[cm/s], cog [cdeg], fix_type 3, satellites_visible, id 0, yaw 0. The fix is SIM_GPS_LAG_MS
old.

``HIL_STATE_QUATERNION`` (115, lat/lon, cm/s: too coarse for the truth link) goes only to tools
that talk to the simulator, never to the autopilot.

Autopilot -> simulator: exactly one ``HIL_ACTUATOR_CONTROLS`` (93) per HIL_SENSOR, its
``time_usec`` echoing the state's; ``mode`` has :data:`ARMED_FLAG` when armed; ``flags`` say
how to read ``controls`` (:func:`layout_of`):

- :data:`FLAG_ROTOR_SPEEDS` (4, this project's): ``controls[i]`` = commanded speed of motor
  i+1 [rad/s], paper numbering; self-describing, so the simulator needs no copy of the
  autopilot's motor limits (it clips to its own physical ones);
- :data:`FLAG_IDEAL_WRENCH` (2, this project's): ``controls[0]`` = collective thrust f [N]
  along -z body (may be negative), ``controls[1:4]`` = torque FRD [N m];
- neither (PX4): ``controls[i]`` in [0, 1] = motor i+1's speed / the simulator's maximum;
- :data:`FLAG_LOCKSTEP` (1, PX4's) marks a lockstep autopilot;
- disarmed: all zero.
"""

from __future__ import annotations

from typing import NamedTuple

from pymavlink.dialects.v20 import common as _dialect

from sitl_common.hil_codec import HilCodec, codecs

SIM_COMPONENT_ID = 25  # MAV_COMP_ID_USER1: MAVLink has no simulator component id
AUTOPILOT_COMPONENT_ID = 1
DEFAULT_SYSTEM_ID = 1

FLAG_LOCKSTEP = 1
FLAG_IDEAL_WRENCH = 2
FLAG_ROTOR_SPEEDS = 4
ARMED_FLAG = _dialect.MAV_MODE_FLAG_SAFETY_ARMED  # 128, in HIL_ACTUATOR_CONTROLS.mode
N_CONTROLS = 16

LAYOUT_ROTOR_SPEEDS = "rotor-speeds"
LAYOUT_IDEAL_WRENCH = "ideal-wrench"
LAYOUT_NORMALISED = "normalised"

FRAME_LOCAL_NED = _dialect.MAV_FRAME_LOCAL_NED
FRAME_BODY_FRD = _dialect.MAV_FRAME_BODY_FRD
SENSOR_FIELDS_IMU = 0x3F  # HIL_SENSOR.fields_updated bits 0-5: accelerometer and gyroscope
SENSOR_FIELDS_ALL = 0x1FFF  # accel, gyro, mag, baro (abs, diff, pressure alt), temperature
SENSOR_FIELDS_ACCEL = 0x007  # bits 0-2
SENSOR_FIELDS_GYRO = 0x038  # bits 3-5
SENSOR_FIELDS_MAG = 0x1C0  # bits 6-8
SENSOR_FIELDS_BARO = 0x200 | 0x800 | 0x1000  # abs pressure, pressure altitude, temperature (no diff pressure)

MSGID_ODOMETRY = _dialect.MAVLINK_MSG_ID_ODOMETRY
MSGID_HIL_SENSOR = _dialect.MAVLINK_MSG_ID_HIL_SENSOR
MSGID_HIL_GPS = _dialect.MAVLINK_MSG_ID_HIL_GPS
MSGID_HIL_STATE_QUATERNION = _dialect.MAVLINK_MSG_ID_HIL_STATE_QUATERNION
MSGID_HIL_ACTUATOR_CONTROLS = _dialect.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
# The HIL messages of MAVLink: never forwarded to ground stations (at the exchange rate times
# the speed-up they would swamp them; LOCAL_POSITION_NED and ATTITUDE carry the same state).
HIL_MESSAGE_IDS = frozenset(
    (
        MSGID_HIL_SENSOR,
        MSGID_HIL_STATE_QUATERNION,
        MSGID_HIL_GPS,
        MSGID_ODOMETRY,
        MSGID_HIL_ACTUATOR_CONTROLS,
        _dialect.MAVLINK_MSG_ID_HIL_STATE,
        _dialect.MAVLINK_MSG_ID_HIL_CONTROLS,
        _dialect.MAVLINK_MSG_ID_HIL_RC_INPUTS_RAW,
        _dialect.MAVLINK_MSG_ID_HIL_OPTICAL_FLOW,
    )
)

# Positions in the codecs' flat value tuples (checked against the dialect at import).
_C = codecs(DEFAULT_SYSTEM_ID, SIM_COMPONENT_ID)
ODOM_POSE_TWIST = slice(1, 14)  # x, y, z, qw, qx, qy, qz, vx, vy, vz, p, q, r
ODOM_CHILD_FRAME = _C["ODOMETRY"].index("child_frame_id")
SENSOR_ACCEL = _C["HIL_SENSOR"].span("xacc").start  # xacc, yacc, zacc follow
SENSOR_FIELDS_UPDATED = _C["HIL_SENSOR"].index("fields_updated")
ACT_FLAGS = _C["HIL_ACTUATOR_CONTROLS"].index("flags")
ACT_CONTROLS = _C["HIL_ACTUATOR_CONTROLS"].span("controls")
ACT_MODE = _C["HIL_ACTUATOR_CONTROLS"].index("mode")
if (
    (_C["ODOMETRY"].span("x").start, _C["ODOMETRY"].span("yawspeed").stop) != (1, 14)
    or _C["HIL_SENSOR"].span("zacc") != slice(3, 4)
    or (ACT_FLAGS, ACT_CONTROLS, ACT_MODE) != (1, slice(2, 18), 18)
):
    raise ImportError("ODOMETRY / HIL_SENSOR / HIL_ACTUATOR_CONTROLS field positions differ from the contract")
del _C


class ActuatorReply(NamedTuple):
    """One decoded HIL_ACTUATOR_CONTROLS: ``time_usec`` echoes the state it answers."""

    time_usec: int
    controls: list
    mode: int
    flags: int

    @property
    def layout(self) -> str:
        return layout_of(self.flags)


def layout_of(flags: int) -> str:
    """How ``controls`` are to be read (module docstring); the wrench flag wins over speeds."""
    if flags & FLAG_IDEAL_WRENCH:
        return LAYOUT_IDEAL_WRENCH
    if flags & FLAG_ROTOR_SPEEDS:
        return LAYOUT_ROTOR_SPEEDS
    return LAYOUT_NORMALISED


def actuator_reply(values: tuple) -> ActuatorReply:
    """The record of a HIL_ACTUATOR_CONTROLS codec value tuple."""
    return ActuatorReply(values[0], list(values[ACT_CONTROLS]), values[ACT_MODE], values[ACT_FLAGS])


def roundtrip(codec: HilCodec, values: tuple) -> tuple:
    """``values`` as they arrive after one trip over the wire (float32 fields rounded, integers
    wrapped), without the framing: what the in-memory transport passes."""
    return codec.struct.unpack(codec.struct.pack(*values))


__all__ = [
    "ActuatorReply",
    "HilCodec",
    "codecs",
    "actuator_reply",
    "layout_of",
    "roundtrip",
    "SIM_COMPONENT_ID",
    "AUTOPILOT_COMPONENT_ID",
    "DEFAULT_SYSTEM_ID",
    "FLAG_LOCKSTEP",
    "FLAG_IDEAL_WRENCH",
    "FLAG_ROTOR_SPEEDS",
    "ARMED_FLAG",
    "HIL_MESSAGE_IDS",
]
