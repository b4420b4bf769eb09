"""Offboard over MAVLink: a live SET_POSITION_TARGET_LOCAL_NED stream and an uploaded path.

Criteria (mavlink-compat notes, PX4 offboard semantics):
- live: OFFBOARD is refused without a stream; with a 20 Hz stream to a point the mode switch is
  accepted and the vehicle settles at the point (0.15 m: no disturbance acts, so the position
  loop's steady-state error is zero); when the stream stops, the autopilot falls back to HOLD
  (COM_OBL_ACT = hold) and the vehicle stays where it was;
- upload: setpoints stamped ahead in simulated time (a slow circle, r = 1 m, 0.5 rad/s, so
  centripetal acceleration 0.25 m/s^2) are flown in simulated time: the vehicle stays near the
  circle (0.3 m), goes around it, and the end of the upload brings HOLD at the path's end.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, HOLD_MODE, MASK_POS_VEL_YAW, OFFBOARD_MODE, SIM_COMP
from .test_flight import take_off

ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED


def test_offboard_live_stream_goes_to_the_point_and_falls_back_to_hold(rig):
    gcs = rig.gcs
    take_off(gcs, 2.0)
    # No stream yet: OFFBOARD denied, mode unchanged.
    assert gcs.set_mode(6).result == mavlink2.MAV_RESULT_DENIED
    assert gcs.wait_heartbeat().custom_mode == HOLD_MODE

    target = (1.5, -1.0, -2.5)
    stream = gcs.every(0.05, lambda: gcs.setpoint_local(*target, yaw=0.0))
    gcs.drain(0.3)  # >= 2 Hz for a while: PX4's condition to enter offboard
    assert gcs.set_mode(6).result == ACCEPTED, gcs.texts
    gcs.wait_mode(OFFBOARD_MODE, armed=True)
    near = gcs.wait_for("LOCAL_POSITION_NED", lambda m: math.dist((m.x, m.y, m.z), target) < 0.15, 60.0, AUTOPILOT_COMP)
    # ... and stays there (settled: 3 s of simulated time within 0.15 m, slow).
    gcs.wait_sim_time(near.time_boot_ms * 1e-3 + 5.0)
    for m in gcs.collect_positions(3.0):
        assert math.dist((m.x, m.y, m.z), target) < 0.15, m
        assert math.hypot(m.vx, m.vy) < 0.2, m
    assert gcs.heartbeat().custom_mode == OFFBOARD_MODE

    gcs.cancel(stream)
    stopped = time.monotonic()
    hb = gcs.wait_mode(HOLD_MODE, armed=True, timeout=10.0)
    assert time.monotonic() - stopped >= 0.9  # not before COM_OF_LOSS_T (1 s wall) has passed
    if not any("offboard setpoints lost" in t for _, _, t in gcs.texts):  # the text may trail the heartbeat
        gcs.wait_for("STATUSTEXT", lambda m: "offboard setpoints lost" in m.text, 5.0)
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    t_hold = gcs.sim_time_s()
    for m in gcs.collect_positions(3.0):
        assert math.dist((m.x, m.y, m.z), target) < 0.2, (m, t_hold)

    # the stream-loss failsafe (a WARNING) is said so that the run's record of failsafe events
    # takes it (gcs_tools.log_to_runlog.is_failsafe_text, the report's list): in the autopilot's
    # own .tlog of this flight (issue 26)
    from gcs_tools.log_to_runlog import is_failsafe_text, read_tlog

    rig.autopilot.stop()  # closes the log
    (path,) = rig.tlogs()
    said = [
        (int(m.severity), str(m.text).rstrip("\x00"))
        for _, m in read_tlog(path)
        if m.get_type() == "STATUSTEXT" and (m.get_srcSystem(), m.get_srcComponent()) == (1, AUTOPILOT_COMP)
    ]
    lost = [(sev, text) for sev, text in said if "offboard setpoints lost" in text]
    assert lost == [(mavlink2.MAV_SEVERITY_WARNING, "failsafe: offboard setpoints lost: holding")], said
    assert is_failsafe_text(*lost[0]) and not is_failsafe_text(mavlink2.MAV_SEVERITY_INFO, "armed")


def circle_samples(center, radius_m, omega_rad_s, t0_s, duration_s, dt_s):
    """(t [s], position [m], velocity [m/s]) of a horizontal circle starting at angle 0."""
    out = []
    n = int(round(duration_s / dt_s))
    for k in range(n + 1):
        tau = k * dt_s
        a = omega_rad_s * tau
        p = (center[0] + radius_m * math.cos(a), center[1] + radius_m * math.sin(a), center[2])
        v = (-radius_m * omega_rad_s * math.sin(a), radius_m * omega_rad_s * math.cos(a), 0.0)
        out.append((t0_s + tau, p, v))
    return out


def test_offboard_upload_follows_a_circle_in_simulated_time_then_holds(rig):
    gcs = rig.gcs
    take_off(gcs, 2.0)
    here = gcs.position()
    r, w = 1.0, 0.5
    start = np.array([here.x, here.y, -2.0])
    center = start - np.array([r, 0.0, 0.0])  # the circle passes through the hold point at angle 0
    duration = 2 * math.pi / w  # one turn, 12.6 s
    # Simulated time stands still while the path is uploaded (DO_PAUSE_CONTINUE to the simulator,
    # routed by the autopilot), so the lead time does not depend on the machine's speed.
    ack = gcs.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 0.0, target_component=SIM_COMP)
    assert ack.result == ACCEPTED
    gcs.drain(0.2)
    last_time_s = lambda: gcs.latest[("LOCAL_POSITION_NED", AUTOPILOT_COMP)].time_boot_ms * 1e-3  # noqa: E731
    paused_at = last_time_s()
    t0 = paused_at + 2.0
    samples = circle_samples(center, r, w, t0, duration, 0.1)
    for i, (t, p, v) in enumerate(samples):
        gcs.setpoint_local(
            *p, yaw=0.0, vx=v[0], vy=v[1], vz=v[2], time_boot_ms=int(round(t * 1000)), type_mask=MASK_POS_VEL_YAW
        )
        if i % 10 == 9:
            gcs.drain(0.01)  # pace: no receive-buffer overflow
    gcs.drain(0.2)
    assert not [x for x in gcs.texts if "upload" in x[2] or "setpoint" in x[2]], gcs.texts
    assert last_time_s() == paused_at, "simulated time went on while paused"
    ack = gcs.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 1.0, target_component=SIM_COMP)
    assert ack.result == ACCEPTED
    assert gcs.set_mode(6).result == ACCEPTED, gcs.texts
    gcs.wait_mode(OFFBOARD_MODE, armed=True)

    track = []
    while True:
        m = gcs.position(10.0)
        track.append(m)
        if m.time_boot_ms * 1e-3 > t0 + duration + 0.5:
            break
        assert m.time_boot_ms * 1e-3 < t0 + duration + 30, "simulated time runs but no end"
    pts = np.array([(m.time_boot_ms * 1e-3, m.x, m.y, m.z) for m in track])
    # The paper's law follows the path by its nearest point (eq. 9), with the path's velocity as
    # feed-forward: from the switch on it moves along the circle at about r w; the upload's time
    # stamps set that speed and when the upload ends (t0 + duration, simulated time).
    flying = pts[(pts[:, 0] >= paused_at + 1.0) & (pts[:, 0] <= t0 + duration)]
    rel = flying[:, 1:3] - center[:2]
    radial = np.abs(np.linalg.norm(rel, axis=1) - r)
    assert radial.max() < 0.3, radial.max()
    assert np.abs(flying[:, 3] - center[2]).max() < 0.2
    angle = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    assert angle[-1] - angle[0] > 0.8 * 2 * math.pi, angle[-1] - angle[0]
    early = flying[:, 0] <= paused_at + 7.0
    rate = (angle[early][-1] - angle[early][0]) / (flying[early][-1, 0] - flying[early][0, 0])
    assert abs(rate - w) < 0.25 * w, rate

    gcs.wait_mode(HOLD_MODE, armed=True, timeout=20.0)
    assert any("upload finished" in t for _, _, t in gcs.texts), gcs.texts
    end = samples[-1][1]
    t_h = gcs.sim_time_s()
    gcs.wait_sim_time(t_h + 3.0)
    m = gcs.position()
    assert math.dist((m.x, m.y, m.z), end) < 0.15, m
