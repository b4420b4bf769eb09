"""Attitude and rate offboard (SET_ATTITUDE_TARGET): the decoder's rules and refusals, and flights
in this process (the real autopilot and simulator session joined by the in-memory HIL, as
test_navigation_flight.py) where each controller's inner loop flies an attitude, a body rate and
a hover thrust, and the stream-loss failsafe holds when the targets stop.

Criteria: a 20 deg roll target is reached within 0.03 rad after 1.5 s; a 0.5 rad/s yaw-rate
target is flown within 0.05 rad/s; MPC_THR_HOVER level holds the climb rate within 0.5 m/s
(the scale is the controller's assumed mass, which is the simulated one here); silence for
COM_OF_LOSS_T -> HOLD."""

import math

import numpy as np
import pytest
from setpoints import send_setpoint
from test_navigation_flight import Flight

from autopilot.vehicle.attitude_offboard import AttitudeError, AttitudeFields, decode_attitude_target
from autopilot.vehicle.decisions import FlightState
from sitl_common.rotation import euler_zyx

pytestmark = pytest.mark.unit


def quat_rpy(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2),
                              math.cos(yaw / 2), math.sin(yaw / 2))  # fmt: skip
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)  # fmt: skip


def test_mavsdk_masks_decode():
    sp = decode_attitude_target(AttitudeFields(7, quat_rpy(0.3, 0.0, 0.0), thrust=0.6))
    assert sp.omega_frd_rad_s is None and np.allclose(np.linalg.norm(sp.q_wxyz), 1.0) and sp.thrust == 0.6
    sp = decode_attitude_target(AttitudeFields(128, (math.nan,) * 4, 0.1, -0.2, 0.3, 0.5))
    assert sp.q_wxyz is None and np.allclose(sp.omega_frd_rad_s, [0.1, -0.2, 0.3])
    sp = decode_attitude_target(AttitudeFields(0, (1.0, 0, 0, 0), 9.0, 9.0, 9.0, 0.5))  # both: the attitude flies
    assert sp.q_wxyz is not None and sp.omega_frd_rad_s is None
    sp = decode_attitude_target(AttitudeFields(7 | 32, (1.0, 0, 0, 0), thrust=0.9, thrust_body=(0.0, 0.0, -0.4)))
    assert sp.thrust == pytest.approx(0.4)


@pytest.mark.parametrize(
    "fields, words",
    [
        (AttitudeFields(7 | 64, (1.0, 0, 0, 0), thrust=0.5), "ignores the thrust"),
        (AttitudeFields(7 | 8), "unknown bits"),
        (AttitudeFields(255), "unknown bits"),
        (AttitudeFields(128 | 1, thrust=0.5), "some body rates"),
        (AttitudeFields(128 | 7, thrust=0.5), "some body rates"),
        (AttitudeFields(7, (math.nan, 0, 0, 0), thrust=0.5), "quaternion is not finite"),
        (AttitudeFields(7, (0.0, 0, 0, 0), thrust=0.5), "norm"),
        (AttitudeFields(7, (2.0, 0, 0, 0), thrust=0.5), "norm"),
        (AttitudeFields(7, (1.0, 0, 0, 0), thrust=1.5), "outside [0, 1]"),
        (AttitudeFields(7, (1.0, 0, 0, 0), thrust=-0.1), "outside [0, 1]"),
        (AttitudeFields(7, (1.0, 0, 0, 0), thrust=math.inf), "thrust is not finite"),
        (AttitudeFields(128, (1.0, 0, 0, 0), math.nan, 0, 0, 0.5), "body rate is not finite"),
        (AttitudeFields(128, (1.0, 0, 0, 0), 1e6, 0, 0, 0.5), "exceeds"),
        (AttitudeFields(7 | 32, (1.0, 0, 0, 0), thrust_body=(0.3, 0.0, -0.5)), "z only"),
    ],
)
def test_refusals_name_the_reason(fields, words):
    with pytest.raises(AttitudeError, match=None) as exc:
        decode_attitude_target(fields)
    assert words in str(exc.value)


def test_refused_target_changes_nothing():
    f = Flight("paper")
    c, ap = f.ap.commander, f.ap
    d = c.on_attitude_target(AttitudeFields(7, (0.0, 0, 0, 0), thrust=0.5), ap.now_s, ap.now_s, ap.state)
    assert not d.accepted and "norm" in d.reason
    assert c.offboard.source is None and c.offboard.attitude is None
    assert not c.start_offboard(ap.now_s, ap.now_s, ap.state).accepted  # no stream: PX4's entry rule


def fly_targets(f, fields, seconds):
    """Stream ``fields`` at 20 Hz of simulated time (= the harness's wall time) for ``seconds``."""
    c, ap = f.ap.commander, f.ap
    out = []
    t_end = ap.now_s + seconds
    while ap.now_s < t_end:
        assert c.on_attitude_target(fields, ap.now_s, ap.now_s, ap.state).accepted
        for _ in range(int(round(0.05 / ap.period_s))):
            st = f.step()
            out.append((st.t_s, *st.position_ned_m, *st.velocity_ned_m_s, *euler_zyx(st.q_wxyz), *st.omega_frd_rad_s))
    return np.array(out)


@pytest.mark.parametrize("controller", ["paper", "paper-adaptive", "lee", "pid"])
def test_inner_loop_flies_attitude_rate_and_thrust(controller):
    f = Flight(controller)
    c, ap = f.ap.commander, f.ap
    assert c.arm(ap.now_s, ap.now_s, ap.state).accepted
    assert c.takeoff(ap.now_s, ap.state, 3.0).accepted
    f.run(4.0)
    hover = float(ap.params["MPC_THR_HOVER"])
    level = AttitudeFields(7, (1.0, 0.0, 0.0, 0.0), thrust=hover)
    assert c.on_attitude_target(level, ap.now_s, ap.now_s, ap.state).accepted
    assert c.start_offboard(ap.now_s, ap.now_s, ap.state).accepted and c.state is FlightState.OFFBOARD
    rec = fly_targets(f, level, 2.0)
    assert np.max(np.abs(rec[-20:, 6])) < 0.5  # vz: the hover thrust holds the height
    roll = math.radians(20.0)
    rec = fly_targets(f, AttitudeFields(7, quat_rpy(roll, 0.0, 0.0), thrust=hover / math.cos(roll)), 1.5)
    assert abs(rec[-1, 7] - roll) < 0.03 and abs(rec[-1, 8]) < 0.03
    rec = fly_targets(f, AttitudeFields(128, (1.0, 0, 0, 0), 0.0, 0.0, 0.5, hover), 1.5)
    assert abs(rec[-1, 12] - 0.5) < 0.05  # body yaw rate
    assert c.state is FlightState.OFFBOARD
    f.run(1.5)  # targets stop: COM_OF_LOSS_T (1 s) later the stream-loss failsafe holds
    assert c.state is FlightState.HOLD


def test_position_setpoint_takes_over_from_attitude():
    from autopilot.mavlink.position_target import SetpointFields

    f = Flight("paper")
    c, ap = f.ap.commander, f.ap
    assert c.arm(ap.now_s, ap.now_s, ap.state).accepted
    assert c.takeoff(ap.now_s, ap.state, 3.0).accepted
    f.run(4.0)
    level = AttitudeFields(7, (1.0, 0.0, 0.0, 0.0), thrust=0.5)
    assert c.on_attitude_target(level, ap.now_s, ap.now_s, ap.state).accepted
    assert c.start_offboard(ap.now_s, ap.now_s, ap.state).accepted
    fly_targets(f, level, 0.5)
    assert c.attitude_setpoint is not None
    hold = SetpointFields(0, 1, 4088, 0.0, 0.0, -3.0)
    assert send_setpoint(c, hold, ap.now_s, ap.now_s, ap.state).accepted
    assert c.attitude_setpoint is None and c.offboard.source == "live" and c.trajectory is c.offboard.live
