"""A recorded ``.tlog`` (the autopilot's, or ``sitl-gcs record``'s) -> :class:`~gcs_tools.run_log.RunLog`.

One row per control step, keyed by the autopilot's clock (``time_boot_ms`` = simulated time in
lockstep), rounded to the control period (``time_boot_ms`` is a truncated millisecond count).
Where each column comes from:

============================  =====================================================================
column                        message (system 1)
============================  =====================================================================
position_ned_m, velocity      LOCAL_POSITION_NED (component 1): the state the control step used
q_wxyz, omega_frd_rad_s       ATTITUDE_QUATERNION (component 1)
x_ref_ned_m, v_desired        POSITION_TARGET_LOCAL_NED (component 1): x_d(t1) and v_1 of eq. (9)
att_err_rad, t1_s             NAMED_VALUE_FLOAT ATT_ERR, T1 (component 1)
tether_tension_n, mass_true   NAMED_VALUE_FLOAT TETHER_N, TRUE_MASS (simulator, component 25)
thrust_n                      NAMED_VALUE_FLOAT THRUST (component 1): the realised thrust of the
                              step; logs without it: THRUST_N (component 25) one control period
                              LATER (the simulator reports the thrust of the step that just ended)
torque_frd_nm                 DEBUG_VECT TAU (component 1), realised torque [N m]
motor_speeds_rad_s            ACTUATOR_OUTPUT_STATUS (component 1), rotor speed commands [rad/s]
x_desired_ned_m               the scenario's schedule x_d(t) when a scenario is given, else the
                              uploaded setpoints (SET_POSITION_TARGET_LOCAL_NED, linear in time)
============================  =====================================================================

With EST_TYPE 1 (the autopilot flew on its estimator) the autopilot also logs the simulator's
ODOMETRY (component 25) of every exchange: it becomes position, velocity, q and omega (the
truth), and LOCAL_POSITION_NED / ATTITUDE_QUATERNION go to the ``est_*`` columns (NEES NaN: no
covariance is logged).

Rows need position and attitude; a row missing the rest keeps NaN there. The log is cut at the
first non-finite or far (|x| > 100 m) state, which is then marked ``diverged`` as the in-process
runner does.
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.vehicle.failsafes import FAILSAFE_PREFIX  # noqa: E402
from gcs_tools.metrics import DIVERGENCE_RADIUS_M  # noqa: E402
from gcs_tools.run_log import RunLog, RunLogBuilder, RunLogError  # noqa: E402

_IDS = {
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
    mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    mavlink2.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED,
    mavlink2.MAVLINK_MSG_ID_PARAM_VALUE,
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT,
    mavlink2.MAVLINK_MSG_ID_DEBUG_VECT,
    mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS,
    mavlink2.MAVLINK_MSG_ID_STATUSTEXT,
    mavlink2.MAVLINK_MSG_ID_ODOMETRY,  # the simulator's truth, logged by the autopilot with EST_TYPE 1
}
INJECTED = "failure injected: "  # the simulator's STATUSTEXT of an applied failure (metadata ``injections``)
BREACHED = "geofence breached: "  # the autopilot's STATUSTEXT of a breach (metadata ``geofence_breaches``)


def is_failsafe_text(severity: int, text: str) -> bool:
    """An autopilot STATUSTEXT that goes on the run's record of failsafe events (metadata
    ``failsafes``): every failsafe event, whatever its severity (its text begins with
    ``autopilot.vehicle.failsafes.FAILSAFE_PREFIX``: offboard stream loss, GCS link loss, the
    battery's, the disarms), and whatever else is CRITICAL or worse (the failure detector's,
    the simulator link's); ``severity`` is MAV_SEVERITY."""
    return severity <= mavlink2.MAV_SEVERITY_CRITICAL or text.startswith(FAILSAFE_PREFIX)


# NAMED_VALUE_FLOAT of the autopilot (component 1) -> RunLog column
_NAMED_COLUMNS = {"ATT_ERR": "att_err_rad", "T1": "t1_s", "THRUST": "thrust_n"}


def read_tlog(path: str | Path, ids=frozenset(_IDS)):
    """Yield (unix_us, message) for the messages of ``ids`` in a .tlog (others are skipped undecoded).

    Frames with a bad CRC are skipped; a truncated tail ends the iteration. RunLogError when the
    file cannot be read or holds no MAVLink at all.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RunLogError(f"{path}: cannot read: {exc}") from None
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    i, n, frames = 0, len(data), 0
    while i + 8 < n:
        t_us = struct.unpack_from(">Q", data, i)[0]
        j = i + 8
        magic = data[j]
        if magic == 0xFD and j + 10 <= n:
            length = 12 + data[j + 1] + (13 if data[j + 2] & 1 else 0)
            mid = data[j + 7] | data[j + 8] << 8 | data[j + 9] << 16
        elif magic == 0xFE and j + 6 <= n:
            length = 8 + data[j + 1]
            mid = data[j + 5]
        else:  # lost sync: look for the next plausible record
            i += 1
            continue
        if j + length > n:
            break
        frames += 1
        if mid in ids:
            try:
                msg = mav.decode(bytearray(data[j : j + length]))
            except Exception:
                msg = None
            if msg is not None:
                yield t_us, msg
        i = j + length
    if frames == 0 and n > 0:
        raise RunLogError(f"{path}: no MAVLink messages in this file (not a .tlog?)")


def _name(msg) -> str:
    raw = msg.name
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).rstrip("\x00")


def _estimate_and_truth(rows: dict, odom: dict) -> None:
    """EST_TYPE 1: each row's state (LOCAL_POSITION_NED, ATTITUDE_QUATERNION: the estimate) moves
    to the est_* columns and the simulator's ODOMETRY of the same step becomes the state; rows
    without an ODOMETRY lose their state (they are not flown rows of the log). No covariance is
    logged: the NEES columns stay NaN."""
    for k, r in rows.items():
        m = odom.get(k)
        if "position_ned_m" in r:
            r["est_position_ned_m"] = r.pop("position_ned_m")
            r["est_velocity_ned_m_s"] = r.pop("velocity_ned_m_s")
        if "q_wxyz" in r:
            r["est_q_wxyz"] = r.pop("q_wxyz")
            r.pop("omega_frd_rad_s", None)
        if m is None:
            continue
        r["position_ned_m"] = (m.x, m.y, m.z)
        r["velocity_ned_m_s"] = (m.vx, m.vy, m.vz)  # LOCAL_NED child frame: the simulator's
        r["q_wxyz"] = tuple(m.q)
        r["omega_frd_rad_s"] = (m.rollspeed, m.pitchspeed, m.yawspeed)


def tlog_to_runlog(
    path: str | Path,
    scenario=None,
    *,
    control_rate_hz: float | None = None,
    metadata: dict | None = None,
    t_end_s: float | None = None,
    t_offset_s: float | None = None,
) -> RunLog:
    """Build the RunLog of the run recorded in ``path`` (see the module docstring).

    Args:
        scenario: a :class:`simulator.scenario.Scenario` (x_d(t) and metadata), or None.
        control_rate_hz: the autopilot's rate; None = one row per LOCAL_POSITION_NED, at the rate
            inferred from their spacing (metadata ``sample_rate_hz``; the control rate is unknown).
        metadata: merged into the log's metadata.
        t_end_s: drop rows after this autopilot time [s] (e.g. the scenario's duration).
        t_offset_s: autopilot time of the run's t = 0 (rows before it are dropped). None: 0 with a
            scenario (its x_d(t) runs on the autopilot's clock), else the first logged step, so a
            hand-recorded log starts at t = 0 and its settle times are from its start
            (metadata ``autopilot_t0_s`` keeps the offset).
    """
    rows: dict[int, dict] = {}
    truth: dict[str, dict[int, float]] = {"TETHER_N": {}, "TRUE_MASS": {}, "THRUST_N": {}}
    upload: dict[int, tuple] = {}
    ctrl_type = None
    flown_ms: list[int] = []
    raw_ms: list[tuple[int, int, object]] = []  # (msg id, time_boot_ms, msg) of component 1
    injections: list[list] = []  # [simulated time of the simulator's latest truth [s], what]
    breaches: list[list] = []  # [the same time [s], why]
    failsafes: list[list] = []  # [the same time [s], the autopilot's failsafe or CRITICAL text]
    sim_ms = 0
    odom_ms: list[tuple[int, object]] = []  # the simulator's ODOMETRY (truth) the autopilot logged
    for _, msg in read_tlog(path):
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mid = msg.get_msgId()
        if mid == mavlink2.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED:
            if msg.coordinate_frame == mavlink2.MAV_FRAME_LOCAL_NED and not msg.type_mask & 7:
                upload[int(msg.time_boot_ms)] = (msg.x, msg.y, msg.z)
            continue
        if src[0] != 1:
            continue
        if mid == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
            text = str(msg.text).rstrip("\x00")  # the first 50 characters: enough for an injection's words
            if src[1] == 25 and text.startswith(INJECTED):
                injections.append([sim_ms * 1e-3, text[len(INJECTED) :]])
            elif src[1] == 1 and text.startswith(BREACHED):
                breaches.append([sim_ms * 1e-3, text[len(BREACHED) :]])
            elif src[1] == 1 and int(msg.chunk_seq) == 0 and is_failsafe_text(int(msg.severity), text):
                failsafes.append([sim_ms * 1e-3, text])  # the failure detector's, the failsafes' (first chunk)
            continue
        if mid == mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
            name = _name(msg)
            if src[1] == 25:
                sim_ms = int(msg.time_boot_ms)
            if src[1] == 25 and name in truth:
                truth[name][int(msg.time_boot_ms)] = float(msg.value)
            elif src[1] == 1 and name in _NAMED_COLUMNS:
                raw_ms.append((mid, int(msg.time_boot_ms), (name, float(msg.value))))
            continue
        if mid == mavlink2.MAVLINK_MSG_ID_ODOMETRY and src[1] == 25:  # the truth, logged with EST_TYPE 1
            odom_ms.append((int(msg.time_usec) // 1000, msg))
            continue
        if src[1] != 1:
            continue
        if mid == mavlink2.MAVLINK_MSG_ID_PARAM_VALUE:
            if str(msg.param_id).rstrip("\x00") == "CTRL_TYPE":
                ctrl_type = (
                    struct.unpack("<i", struct.pack("<f", msg.param_value))[0]
                    if msg.param_type == mavlink2.MAV_PARAM_TYPE_INT32
                    else int(msg.param_value)
                )
            continue
        if mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
            continue
        if mid in (mavlink2.MAVLINK_MSG_ID_DEBUG_VECT, mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS):
            if mid == mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS or _name(msg) == "TAU":
                raw_ms.append((mid, int(msg.time_usec) // 1000, msg))
            continue
        raw_ms.append((mid, int(msg.time_boot_ms), msg))
        if mid == mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            flown_ms.append(int(msg.time_boot_ms))

    if not flown_ms:
        raise RunLogError(f"{path}: no LOCAL_POSITION_NED from the autopilot in this log")
    rate_key = "control_rate_hz"
    if control_rate_hz is None:  # the telemetry's sample rate, which is not the control rate
        d = np.diff(np.unique(np.asarray(flown_ms, dtype=float)))
        d = d[d > 0]
        control_rate_hz = 1000.0 / float(np.median(d)) if d.size else 250.0
        rate_key = "sample_rate_hz"
    period_ms = 1000.0 / control_rate_hz

    def key(ms: int) -> int:
        return int(round(ms / period_ms))

    for mid, ms, msg in raw_ms:
        r = rows.setdefault(key(ms), {})
        if mid == mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            r["position_ned_m"] = (msg.x, msg.y, msg.z)
            r["velocity_ned_m_s"] = (msg.vx, msg.vy, msg.vz)
        elif mid == mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            r["q_wxyz"] = (msg.q1, msg.q2, msg.q3, msg.q4)
            r["omega_frd_rad_s"] = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        elif mid == mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED:
            r["x_ref_ned_m"] = (msg.x, msg.y, msg.z)
            r["v_desired_ned_m_s"] = (msg.vx, msg.vy, msg.vz)
        elif mid == mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
            name, value = msg
            r[_NAMED_COLUMNS[name]] = value
        elif mid == mavlink2.MAVLINK_MSG_ID_DEBUG_VECT:
            r["torque_frd_nm"] = (msg.x, msg.y, msg.z)
        elif mid == mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS:
            r["motor_speeds_rad_s"] = tuple(msg.actuator[:4]) if msg.active else (math.nan,) * 4
    if odom_ms:  # the autopilot flew on its estimator: its telemetry is the estimate, the truth is ODOMETRY
        _estimate_and_truth(rows, {key(ms): m for ms, m in odom_ms})
    tension = {key(ms): v for ms, v in truth["TETHER_N"].items()}
    mass = {key(ms): v for ms, v in truth["TRUE_MASS"].items()}
    thrust = {key(ms): v for ms, v in truth["THRUST_N"].items()}

    # Only steps the controller flew (it publishes the target only then) and with a full state.
    keys = sorted(k for k, r in rows.items() if "position_ned_m" in r and "q_wxyz" in r and "x_ref_ned_m" in r)
    if not keys:
        raise RunLogError(f"{path}: no control step with position, attitude and target in this log")
    if t_end_s is not None:
        keys = [k for k in keys if k * period_ms * 1e-3 <= t_end_s + 1e-9]
    if t_offset_s is None:
        t_offset_s = 0.0 if scenario is not None or not keys else keys[0] * period_ms * 1e-3
    keys = [k for k in keys if k * period_ms * 1e-3 >= t_offset_s - 1e-9]
    if not keys:
        raise RunLogError(f"{path}: no control step in the requested time window")

    meta = {"source": "mavlink-tlog", "tlog": str(path), rate_key: float(control_rate_hz)}
    meta["autopilot_t0_s"] = float(t_offset_s)
    meta["injections"] = [[t - t_offset_s, what] for t, what in injections]
    meta["geofence_breaches"] = [[t - t_offset_s, why] for t, why in breaches]
    meta["failsafes"] = [[t - t_offset_s, what] for t, what in failsafes]
    if ctrl_type is not None:
        from autopilot.laws.controllers.registry import CTRL_TYPE_NAMES

        meta["controller"] = CTRL_TYPE_NAMES.get(int(ctrl_type), str(ctrl_type))
    if scenario is not None:
        meta.update(
            scenario=scenario.name,
            scenario_source=scenario.source,
            actuator=scenario.actuator,
            duration_s=float(scenario.duration_s),
        )
    meta.update(metadata or {})
    if odom_ms:
        meta["estimator"] = "ekf"
    log = RunLogBuilder(capacity=len(keys) + 1, n_motors=4, metadata=meta, estimator=bool(odom_ms))
    limit2 = DIVERGENCE_RADIUS_M**2
    diverged, why, t_div = False, None, None
    for k in keys:
        r = rows[k]
        t = k * period_ms * 1e-3 - t_offset_s
        x = r["position_ned_m"]
        state = list(x) + list(r["velocity_ned_m_s"]) + list(r["q_wxyz"]) + list(r["omega_frd_rad_s"])
        if not all(math.isfinite(v) for v in state):
            diverged, why, t_div = True, "non-finite state", t
            break
        if x[0] * x[0] + x[1] * x[1] + x[2] * x[2] > limit2:
            diverged, why, t_div = True, f"|x| > {DIVERGENCE_RADIUS_M:g} m", t
            break
        r.setdefault("thrust_n", thrust.get(k + 1))
        log.append(t_s=t, **r, tether_tension_n=tension.get(k), mass_true_kg=mass.get(k))
    if len(log) == 0:
        raise RunLogError(f"{path}: the first logged state is already diverged ({why})")
    t_col = log.column("t_s").copy()
    if scenario is not None:
        from gcs_tools.runners.plan import build_trajectory, schedule_positions

        log.set_column("x_desired_ned_m", schedule_positions(build_trajectory(scenario), t_col))
    elif upload:
        ms = np.array(sorted(upload), dtype=float)
        pos = np.array([upload[int(m)] for m in ms], dtype=float)
        t_abs = t_col + t_offset_s
        log.set_column("x_desired_ned_m", np.column_stack([np.interp(t_abs, ms * 1e-3, pos[:, i]) for i in range(3)]))
    else:
        log.set_column("x_desired_ned_m", log.column("x_ref_ned_m").copy())
    return log.build(diverged=diverged, diverge_reason=why, diverge_t_s=t_div)


__all__ = ["read_tlog", "tlog_to_runlog"]
