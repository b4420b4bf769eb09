"""The autopilot's state estimator (EST_TYPE 1): the :class:`~autopilot.estimation.ins_ekf.InsEkf`
fed with checked HIL_SENSOR and HIL_GPS samples (:mod:`autopilot.estimation.samples`), its
alignment, its convergence test for arming, its health for ESTIMATOR_STATUS and its
:class:`VehicleState` for the controllers. Pure: times are the samples' (simulated time).

Alignment: the first IMU sample with a magnetometer reading, taken at rest (the vehicle is
disarmed), sets roll and pitch from the accelerometer and yaw from the magnetometer
(EST_MAG_DECL); the Earth's field in NED is its strength (measured) along EST_MAG_DECL and
EST_MAG_INCL (a field learnt from one tilted sample would carry its tilt error for ever); it
starts the filter with EST_INIT_* uncertainties; position and velocity start at the first GPS fix
(before it, at zero with EST_INIT_POS uncertainty). While disarmed the accelerometer's tilt is
fused (the vehicle does not accelerate); in flight only GPS velocity keeps the tilt.

Inputs per exchange (:meth:`Estimator.on_imu`): the IMU propagates, baro and mag update at
their own rates (HIL_SENSOR.fields_updated says which are fresh: only those are fused), at
most every :data:`FUSE_PERIOD_S` (the latest sample then); GPS
samples (:meth:`Estimator.on_gps`) are fused at their time of validity: receipt time minus
EST_GPS_DELAY (the simulator's latency SIM_GPS_LAG_MS, if it is known).

Convergence (:meth:`Estimator.not_converged`, arming denied while it gives a reason): aligned; a
3D GPS fix within the last :data:`GPS_TIMEOUT_S`; the position, velocity and attitude standard
deviations (sqrt of each block's covariance trace / 3) below EST_ARM_POS, EST_ARM_VEL,
EST_ARM_ATT.

A GPS that the innovation gate rejects for :data:`GPS_RESET_S` while fixes keep coming resets
position and velocity to it (as PX4's EKF2 does): the filter, not the receiver, is then wrong.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.estimation.ins_ekf import BA_, BG_, P_, TH_, V_, InsEkf, tilt_yaw_alignment
from autopilot.estimation.samples import GpsSample, ImuSample
from autopilot.laws.types import VehicleState
from sitl_common.params import ParamSpec

GPS_TIMEOUT_S = 0.5  # a fix older than this (autopilot time) is lost
FUSE_PERIOD_S = 0.02  # baro, mag and the tilt at rest are fused at most at 50 Hz (the cost of an update)
MIN_GPS_STD_M = 0.1  # eph / epv below this are not believed
GPS_RESET_S = 5.0  # GPS rejected by the gate this long (while fixes come): reset position and velocity to it

PARAMS = (
    ParamSpec(
        "EST_TYPE",
        0,
        0,
        1,
        "",
        "State source: 0 = ground truth (ODOMETRY), 1 = the EKF on HIL_SENSOR + HIL_GPS.",
        type="int",
        values={0: "truth", 1: "ekf"},
    ),  # fmt: skip
    ParamSpec("EST_GYR_NOISE", 0.003, 1e-5, 1.0, "rad/s/sqrt(Hz)", "EKF: gyro white noise density."),
    ParamSpec("EST_ACC_NOISE", 0.03, 1e-4, 10.0, "m/s^2/sqrt(Hz)", "EKF: accelerometer white noise density."),
    ParamSpec("EST_GYR_BIAS_RW", 1e-4, 0.0, 0.1, "rad/s^2/sqrt(Hz)", "EKF: gyro bias random walk."),
    ParamSpec("EST_ACC_BIAS_RW", 1e-3, 0.0, 1.0, "m/s^3/sqrt(Hz)", "EKF: accelerometer bias random walk."),
    ParamSpec("EST_GPS_P_NOISE", 0.5, 0.01, 100.0, "m", "EKF: GPS position std when HIL_GPS eph/epv are unknown."),
    ParamSpec("EST_GPS_V_NOISE", 0.1, 0.01, 10.0, "m/s", "EKF: GPS velocity std."),
    ParamSpec("EST_GPS_DELAY", 0.0, 0.0, 500.0, "ms", "EKF: GPS latency (time of validity = receipt - this)."),
    ParamSpec("EST_BARO_NOISE", 0.2, 0.01, 50.0, "m", "EKF: barometric height std."),
    ParamSpec("EST_MAG_NOISE", 0.005, 1e-4, 1.0, "gauss", "EKF: magnetometer std per axis."),
    ParamSpec("EST_MAG_DECL", 0.0, -math.pi, math.pi, "rad", "EKF: magnetic declination (true = magnetic + this)."),
    ParamSpec(
        "EST_MAG_INCL",
        1.107,
        -math.pi / 2,
        math.pi / 2,
        "rad",
        "EKF: magnetic inclination, down positive (1.107 = the simulator's field, 0.21 N + 0.42 D gauss).",
    ),  # fmt: skip
    ParamSpec(
        "EST_TILT_NOISE", 0.1, 0.001, 10.0, "m/s^2", "EKF: tilt update at rest: std added to one sample's noise."
    ),
    ParamSpec("EST_INIT_POS", 10.0, 0.1, 1000.0, "m", "EKF: initial position std before the first GPS fix."),
    ParamSpec("EST_INIT_ATT", 0.2, 0.001, 3.0, "rad", "EKF: initial attitude std after alignment."),
    ParamSpec("EST_INIT_GBIAS", 0.02, 0.0, 1.0, "rad/s", "EKF: initial gyro bias std."),
    ParamSpec("EST_INIT_ABIAS", 0.2, 0.0, 5.0, "m/s^2", "EKF: initial accelerometer bias std."),
    ParamSpec("EST_ARM_POS", 1.5, 0.01, 100.0, "m", "Arming: position std must be below this."),
    ParamSpec("EST_ARM_VEL", 0.5, 0.01, 10.0, "m/s", "Arming: velocity std must be below this."),
    ParamSpec("EST_ARM_ATT", 0.05, 0.001, 1.0, "rad", "Arming: attitude std must be below this."),
)
_SPECS = {s.name: s for s in PARAMS}


def _std(P, block) -> float:
    return math.sqrt(max(0.0, float(np.trace(P[block, block])) / 3.0))


class Estimator:
    """EST_* parameters + the filter + its bookkeeping (module docstring).

    Args:
        params: the autopilot's parameters: the process noise densities are read at
            :meth:`reset` (EST_TYPE set, a clock reset), everything else at every sample.
        gravity_m_s2: g; home_alt_amsl_m: the altitude of the local NED origin (baro -> z).
    """

    counts: dict[str, int]  # samples taken, by kind (set by reset, kept by reset_filter)

    def __init__(self, params, gravity_m_s2: float = 9.81, home_alt_amsl_m: float = 0.0):
        self.params = params
        self.g = float(gravity_m_s2)
        self.home_alt_amsl_m = float(home_alt_amsl_m)
        self.reset()

    def _p(self, name: str) -> float:
        v = self.params.get(name) if hasattr(self.params, "get") else None
        return float(_SPECS[name].default if v is None else v)

    def reset_filter(self) -> None:
        """Forget the estimate (counters kept)."""
        counts = self.counts
        self.reset()
        self.counts = counts

    def reset(self) -> None:
        p = self._p
        self.ekf = InsEkf(p("EST_GYR_NOISE"), p("EST_ACC_NOISE"), p("EST_GYR_BIAS_RW"), p("EST_ACC_BIAS_RW"), self.g)
        self.aligned = False
        self.gps_init = False
        self.last_gps_s = -math.inf
        self.last_imu: ImuSample | None = None
        self.omega_frd_rad_s = np.zeros(3)
        self.counts = {"imu": 0, "gps": 0, "gps_no_fix": 0}
        # per aiding sensor: a sensor at its own rate (the simulator's compass 100 Hz, baro 50 Hz)
        # must not phase-lock against one common 50 Hz tick and never be fused
        self._next_fuse_s = {"baro": -math.inf, "mag": -math.inf, "tilt": -math.inf}
        self._gps_fused_s = -math.inf

    # ------------------------------------------------------------------ inputs
    def on_imu(self, t_s: float, s: ImuSample, at_rest: bool) -> None:
        """One checked HIL_SENSOR at autopilot time ``t_s`` [s]; ``at_rest``: disarmed (tilt update)."""
        self.counts["imu"] += 1
        ekf = self.ekf
        self.last_imu = s
        if not self.aligned:
            if s.mag_frd_gauss is None or not at_rest:
                return
            self._align(t_s, s)
            return
        dt = t_s - ekf.t_s
        if not dt > 0.0:  # a re-sent exchange (lockstep resend, pause): its sample is already in
            return
        ekf.keep_history = self._p("EST_GPS_DELAY") > 0.0
        ekf.propagate(t_s, s.gyro_frd_rad_s, s.accel_frd_m_s2)
        self._fuse(t_s, s, at_rest, dt)
        self.omega_frd_rad_s = np.asarray(s.gyro_frd_rad_s, dtype=float) - ekf.bg

    def _fuse(self, t_s: float, s: ImuSample, at_rest: bool, dt: float) -> None:
        """The aiding sensors of this sample: baro, mag, and the tilt when at rest."""
        ekf = self.ekf
        p = self._p
        due = self._next_fuse_s
        if s.pressure_alt_m is not None and t_s >= due["baro"]:
            due["baro"] = t_s + FUSE_PERIOD_S - 1e-6
            ekf.update_baro(t_s, self.home_alt_amsl_m - s.pressure_alt_m, p("EST_BARO_NOISE"))
        if s.mag_frd_gauss is not None and t_s >= due["mag"]:
            due["mag"] = t_s + FUSE_PERIOD_S - 1e-6
            ekf.update_mag(t_s, s.mag_frd_gauss, p("EST_MAG_NOISE"))
        if at_rest and dt > 0.0 and t_s >= due["tilt"]:
            due["tilt"] = t_s + FUSE_PERIOD_S - 1e-6
            # one sample's white noise (density^2 / dt) plus what the rest does not hold still
            std = math.sqrt(p("EST_TILT_NOISE") ** 2 + p("EST_ACC_NOISE") ** 2 / dt)
            ekf.update_tilt(t_s, s.accel_frd_m_s2, std)

    def _align(self, t_s: float, s: ImuSample) -> None:
        p = self._p
        q = tilt_yaw_alignment(s.accel_frd_m_s2, s.mag_frd_gauss, p("EST_MAG_DECL"))
        ekf = self.ekf
        ekf.initialise(
            t_s, q, np.zeros(3), np.zeros(3), p("EST_INIT_POS"), 1.0, p("EST_INIT_ATT"),
            p("EST_INIT_GBIAS"), p("EST_INIT_ABIAS"),
        )  # fmt: skip
        mag = s.mag_frd_gauss
        strength = 0.0 if mag is None else float(np.linalg.norm(mag))  # rotation-invariant: the only part learnt
        decl, incl = p("EST_MAG_DECL"), p("EST_MAG_INCL")
        ekf.m_ned = strength * np.array(
            [math.cos(incl) * math.cos(decl), math.cos(incl) * math.sin(decl), math.sin(incl)]
        )
        self.aligned = True

    def on_gps(self, t_s: float, g: GpsSample) -> None:
        """One checked HIL_GPS received at autopilot time ``t_s`` [s]."""
        if not g.fix:
            self.counts["gps_no_fix"] += 1
            return
        if not self.aligned:
            return
        self.counts["gps"] += 1
        p = self._p
        default = p("EST_GPS_P_NOISE")
        sh = max(MIN_GPS_STD_M, default if g.eph_m is None else g.eph_m)
        sv = max(MIN_GPS_STD_M, default if g.epv_m is None else g.epv_m)
        sv_v = p("EST_GPS_V_NOISE")
        if not self.gps_init:
            self._reset_to_gps(g, sh, sv, sv_v)
            self.gps_init = True
            self._gps_fused_s = t_s
        else:
            t_meas = t_s - p("EST_GPS_DELAY") * 1e-3
            if self.ekf.update_gps(t_meas, g.position_ned_m, g.velocity_ned_m_s, (sh, sv), sv_v):
                self._gps_fused_s = t_s
            elif t_s - self._gps_fused_s > GPS_RESET_S:  # the filter and GPS disagree for good: GPS wins
                self._reset_to_gps(g, sh, sv, sv_v)
                self.counts["gps_resets"] = self.counts.get("gps_resets", 0) + 1
                self._gps_fused_s = t_s
        self.last_gps_s = t_s

    def _reset_to_gps(self, g: GpsSample, sh: float, sv: float, sv_v: float) -> None:
        """Position (and velocity) at the fix, their covariance the fix's, no history."""
        ekf = self.ekf
        ekf.p = g.position_ned_m
        blocks = [(P_, [sh * sh, sh * sh, sv * sv])]
        if g.velocity_ned_m_s is not None:
            ekf.v = g.velocity_ned_m_s
            blocks.append((V_, [sv_v * sv_v] * 3))
        for block, var in blocks:
            ekf.P[block, :] = 0.0
            ekf.P[:, block] = 0.0
            ekf.P[block, block] = np.diag(var)
        ekf.history.clear()

    # ------------------------------------------------------------------ outputs
    def state(self, t_s: float) -> VehicleState | None:
        """The estimate as the controllers' :class:`VehicleState` (None before alignment)."""
        if not self.aligned:
            return None
        e = self.ekf
        x = e.x.copy()  # one copy, three views: the filter's own arrays change at the next sample
        if not (np.isfinite(x).all() and np.isfinite(self.omega_frd_rad_s).all()):
            self.counts["resets"] = self.counts.get("resets", 0) + 1
            self.reset_filter()  # a numerical failure: start again (aligns at the next sample at rest)
            return None
        return VehicleState.of_arrays(t_s, x[0:3], x[3:6], x[6:10], self.omega_frd_rad_s, e.R.copy())

    def gps_ok(self, t_s: float) -> bool:
        return self.gps_init and 0.0 <= t_s - self.last_gps_s <= GPS_TIMEOUT_S

    def stds(self) -> dict[str, float]:
        P = self.ekf.P
        return {"pos_m": _std(P, P_), "vel_m_s": _std(P, V_), "att_rad": _std(P, TH_),
                "gyro_bias_rad_s": _std(P, BG_), "accel_bias_m_s2": _std(P, BA_)}  # fmt: skip

    def not_converged(self, t_s: float) -> str | None:
        """None when the estimate may be flown on, else the reason (the test that failed)."""
        if not self.aligned:
            return "estimator not converged: not aligned (no IMU + magnetometer at rest)"
        if not self.gps_ok(t_s):
            return "estimator not converged: no 3D GPS fix"
        sd = self.stds()
        for key, name in (("pos_m", "EST_ARM_POS"), ("vel_m_s", "EST_ARM_VEL"), ("att_rad", "EST_ARM_ATT")):
            limit = self._p(name)
            if not sd[key] < limit:
                return f"estimator not converged: {key} std {sd[key]:.3g} >= {name} {limit:g}"
        return None

    def status(self, t_s: float) -> tuple:
        """ESTIMATOR_STATUS's values: (flags, vel_ratio, pos_horiz_ratio, pos_vert_ratio,
        mag_ratio, pos_horiz_accuracy [m], pos_vert_accuracy [m]); test ratios as the gate's
        (above 1: rejected). Flags: MAVLink's ESTIMATOR_STATUS_FLAGS bits."""
        flags = 0
        P = self.ekf.P
        if self.aligned:
            flags |= FLAG_ATTITUDE
            if self.gps_ok(t_s):
                flags |= FLAG_VEL_HORIZ | FLAG_VEL_VERT | FLAG_POS_HORIZ_REL | FLAG_POS_HORIZ_ABS | FLAG_POS_VERT_ABS
            else:
                flags |= FLAG_POS_VERT_ABS  # the barometer
        r = self.ekf.test_ratios
        if r.get("gps_pos", 0.0) > 1.0:
            flags |= FLAG_GPS_GLITCH
        return (
            flags, r.get("gps_vel", 0.0), r.get("gps_pos", 0.0), r.get("baro", 0.0), r.get("mag", 0.0),
            math.sqrt(max(0.0, P[0, 0] + P[1, 1])), math.sqrt(max(0.0, P[2, 2])),
        )  # fmt: skip


# ESTIMATOR_STATUS_FLAGS (MAVLink common)
FLAG_ATTITUDE, FLAG_VEL_HORIZ, FLAG_VEL_VERT, FLAG_POS_HORIZ_REL, FLAG_POS_HORIZ_ABS = 1, 2, 4, 8, 16
FLAG_POS_VERT_ABS, FLAG_GPS_GLITCH = 32, 1024
