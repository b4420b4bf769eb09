"""The autopilot's side of the HIL link (contract: ``sitl_common.hil``): the simulator's
ODOMETRY + HIL_SENSOR values -> (time, :class:`VehicleState`, specific force), and the reply's
values. Pure (no socket): the node feeds it decoded frames, the in-process transport the same
values without the framing, so both paths share every conversion.

This is where outside data enters the autopilot, so it is checked here once: a state whose pose
or twist is not finite, or whose quaternion is not normalisable, is dropped (counted in
:attr:`HilDecoder.dropped`); a HIL_SENSOR without an ODOMETRY of its own ``time_usec`` (a
sensor without pose, or a pose left over from an earlier exchange) has no state (counted in
:attr:`HilDecoder.no_pose`). Either way the core flies on the last good state and reports the
state as bad (``autopilot.core``); the laws below trust what they get. Who may send these
(the pinned simulator) and which times are accepted is decided by the node and the core.

For the estimator (EST_TYPE 1) the latest HIL_SENSOR's raw values are kept
(:attr:`HilDecoder.sensor_values`, checked by ``autopilot.estimation.samples.imu_sample`` when
used) and each HIL_GPS is checked here (:meth:`HilDecoder.gps`: out of range, not finite, too
far from home: dropped and counted in :attr:`HilDecoder.gps_dropped`) and queued, at most
:data:`MAX_GPS_PENDING`, for the core (:meth:`HilDecoder.pop_gps`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from autopilot.estimation.samples import GpsSample, gps_sample
from autopilot.laws.types import VehicleState
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane
from sitl_common.hil import FRAME_BODY_FRD, ODOM_CHILD_FRAME, SENSOR_FIELDS_UPDATED
from sitl_common.jit import njit
from sitl_common.rotation import rotation_entries

_STATE_SIZE = 22  # x (3), v (3), q (4), omega (3), R row major (9)
MAX_GPS_PENDING = 8  # HIL_GPS samples kept between two HIL_SENSORs (10 Hz GPS: one)


@njit
def odometry_to_state(x, y, z, qw, qx, qy, qz, vx, vy, vz, p, q, r, body_velocity, out):
    """ODOMETRY's fields -> the VehicleState block ``out`` (22,): position NED [m], velocity NED
    [m/s] (rotated from body FRD by R when ``body_velocity``), q as received, omega FRD [rad/s],
    R body -> NED (row major) of the normalised q. Returns False (``out`` unspecified) when a
    value is not finite or q cannot be normalised."""
    n2 = qw * qw + qx * qx + qy * qy + qz * qz
    s = x + y + z + vx + vy + vz + p + q + r
    if not (n2 >= 1e-12 and math.isfinite(n2) and math.isfinite(s)):  # NaN fails every comparison
        return False
    n = math.sqrt(n2)
    w = qw / n
    a = qx / n
    b = qy / n
    c = qz / n
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(w, a, b, c)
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
    return True


class HilDecoder:
    """ODOMETRY values are kept until the HIL_SENSOR that closes the exchange (and used by it
    only: one pose per exchange)."""

    def __init__(self, home: tuple[float, float, float] = DEFAULT_HOME) -> None:
        self.ltp = LocalTangentPlane.at(home)
        self.sensor_values: tuple | None = None  # the latest HIL_SENSOR's codec values (unchecked)
        self._gps: list[GpsSample] = []
        self.gps_dropped = 0  # HIL_GPS rejected (out of range) or beyond MAX_GPS_PENDING
        self._gps_time_usec: int | None = None  # the last fix taken: a re-sent exchange repeats it
        self._odom: tuple | None = None
        self.dropped = 0  # states rejected (not finite, q not normalisable)
        self.no_pose = 0  # HIL_SENSORs without an ODOMETRY of the same time_usec
        self.sensors = 0

    def odometry(self, values: tuple) -> None:
        self._odom = values

    def sensor(self, values: tuple) -> tuple:
        """One HIL_SENSOR's values -> (time_usec, VehicleState | None, specific force (fx, fy,
        fz) [m/s^2, FRD] | None). The state is the latest ODOMETRY's when it has this
        time_usec (None without one, or when it was rejected); the specific force is None unless
        fields_updated bits 0-2 are set."""
        self.sensors += 1
        self.sensor_values = values
        time_usec = values[0]
        acc = (values[1], values[2], values[3]) if values[SENSOR_FIELDS_UPDATED] & 7 == 7 else None
        return time_usec, self._state(time_usec), acc

    def gps(self, msg) -> bool:
        """One HIL_GPS (a pymavlink message, or an object with its fields): checked and queued
        for the core; False when it was dropped. One fix per time_usec: the simulator repeats an
        exchange's HIL_GPS when it re-sends the exchange (lockstep resend, pause); the copy is
        ignored (True, not counted as dropped)."""
        sample = gps_sample(msg, self.ltp)
        if sample is None or len(self._gps) >= MAX_GPS_PENDING:
            self.gps_dropped += 1
            return False
        if sample.time_usec == self._gps_time_usec:
            return True
        self._gps_time_usec = sample.time_usec
        self._gps.append(sample)
        return True

    def pop_gps(self) -> Sequence[GpsSample]:
        """The HIL_GPS samples received since the last call (a shared empty tuple when none: once
        per exchange, no allocation)."""
        if not self._gps:
            return ()
        out, self._gps = self._gps, []
        return out

    def _state(self, time_usec: int) -> VehicleState | None:
        o = self._odom
        self._odom = None  # consumed: a later sensor without pose must not reuse it
        if o is None or o[0] != time_usec:
            self.no_pose += 1
            return None
        b = np.empty(_STATE_SIZE)
        if not odometry_to_state(*o[1:14], o[ODOM_CHILD_FRAME] == FRAME_BODY_FRD, b):
            self.dropped += 1
            return None
        return VehicleState.of_arrays(time_usec * 1e-6, b[0:3], b[3:6], b[6:10], b[10:13], b[13:22].reshape(3, 3))
