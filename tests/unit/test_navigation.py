"""Legs, the navigator's plans, and the commander's RTL / go-to / change-speed / Position mode
transitions (autopilot.vehicle.legs, navigation, auto_modes, manual), on a fake clock."""

import math

import numpy as np
import pytest

from autopilot.laws.types import VehicleState
from autopilot.mavlink import modes
from autopilot.param_table import make_param_store
from autopilot.vehicle import legs
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.decisions import FlightState, LandedState, Mode, Outcome
from autopilot.vehicle.legs import LegLimits, straight_leg
from autopilot.vehicle.manual import STALE_S, StickInput
from sitl_common import px4

PERIOD = 0.004
LIMITS = LegLimits(speed_h=5.0, speed_up=3.0, speed_down=1.5, acc_h=3.0, acc_up=4.0, acc_down=3.0)


def vs(p=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0), yaw=0.0):
    q = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    return VehicleState(0.0, np.array(p, dtype=float), np.array(v, dtype=float), q, np.zeros(3))


def dense(traj, dt=1e-3):
    t = np.arange(traj.t_start_s, traj.t_end_s + dt, dt)
    s = [traj.sample(x) for x in t]
    return (
        t,
        np.array([x.position_ned_m for x in s]),
        np.array([x.velocity_ned_m_s for x in s]),
        np.array([x.acceleration_ned_m_s2 for x in s]),
        np.array([x.yaw_rad for x in s]),
    )


# ---------------------------------------------------------------------------- legs
@pytest.mark.parametrize(
    "p0,p1",
    [
        ((0, 0, -2), (30, 10, -2)),  # horizontal, cruises
        ((0, 0, -2), (0, 0, -12)),  # straight up
        ((0, 0, -10), (0, 0, -2)),  # straight down
        ((0, 0, -2), (8, -6, -9)),  # diagonal climb: both limits count
        ((0, 0, -2), (0.4, 0.0, -2)),  # short: a triangle, never at cruise
    ],
)
def test_a_leg_is_continuous_within_its_limits_and_ends_at_rest_on_target(p0, p1):
    traj = straight_leg(p0, p1, LIMITS, 10.0, 0.3)
    t, p, v, a, _ = dense(traj)
    np.testing.assert_allclose(p[0], p0, atol=1e-9)
    np.testing.assert_allclose(traj.sample(traj.t_end_s + 5).position_ned_m, p1, atol=1e-9)
    assert np.linalg.norm(traj.sample(traj.t_end_s).velocity_ned_m_s) == 0.0
    # continuous position and velocity: no step bigger than the limits allow in 1 ms
    assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) <= math.hypot(5.0, 3.0) * 1e-3 * 1.01
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) <= 4.0 * 1e-3 * 1.01 + 1e-9
    # the position is the integral of the velocity (what the laws feed forward is consistent)
    np.testing.assert_allclose(np.gradient(p, t, axis=0)[5:-5], v[5:-5], atol=2e-2)
    ts, vs_, as_ = traj.t_s, traj.velocity_ned_m_s, traj.acceleration_ned_m_s2
    np.testing.assert_allclose(np.gradient(vs_, ts, axis=0)[1:-1], as_[1:-1], atol=5e-2)
    # continuous acceleration, zero at both ends (legs join without a step in the thrust)
    assert np.max(np.linalg.norm(np.diff(a, axis=0), axis=1)) < 0.05
    assert np.linalg.norm(a[0]) < 1e-6 and np.linalg.norm(a[-1]) < 1e-6
    vh = np.linalg.norm(v[:, :2], axis=1)
    assert np.max(vh) <= LIMITS.speed_h + 1e-9
    assert np.max(-v[:, 2]) <= LIMITS.speed_up + 1e-9 and np.max(v[:, 2]) <= LIMITS.speed_down + 1e-9
    assert np.max(np.linalg.norm(a[:, :2], axis=1)) <= LIMITS.acc_h + 1e-9
    u = np.subtract(p1, p0) / np.linalg.norm(np.subtract(p1, p0))
    assert np.all(v @ u >= -1e-12)  # never backwards
    # the paper's law needs motion where the vehicle is: the leg does not start at rest
    assert float(traj.sample(10.0).velocity_ned_m_s @ u) >= min(legs.LEG_START_SPEED_M_S, float(np.max(v @ u))) - 1e-9


def test_a_leg_cruises_at_the_cruise_speed_and_turns_the_yaw_with_the_distance():
    traj = straight_leg((0, 0, -2), (40, 0, -2), LIMITS, 0.0, 0.0, math.pi / 2)
    t, p, v, _, yaw = dense(traj)
    assert np.max(v[:, 0]) == pytest.approx(5.0)
    # 40 m at 5 m/s plus what the ramps lose (raised cosines peaking at 3 m/s^2: from 0.3 m/s up
    # in 2 dv / a, down to rest in 2 v / a, each at its mean speed)
    assert traj.t_end_s == pytest.approx(40 / 5 + (5 - 0.3) ** 2 / (3 * 5) + 5 / 3, rel=1e-3)
    assert yaw[0] == pytest.approx(0.0) and yaw[-1] == pytest.approx(math.pi / 2)
    half = np.argmin(abs(p[:, 0] - 20.0))
    assert yaw[half] == pytest.approx(math.pi / 4, abs=0.01)


def test_a_leg_starts_at_the_speed_the_vehicle_already_has_along_it():
    traj = straight_leg((0, 0, -2), (40, 0, -2), LIMITS, 0.0, 0.0, v0_ned_m_s=(4.0, 2.0, 0.0))
    np.testing.assert_allclose(traj.sample(0.0).velocity_ned_m_s, [4.0, 0, 0])
    # too fast to stop within the leg: it starts at the speed that can stop
    short = straight_leg((0, 0, -2), (1, 0, -2), LIMITS, 0.0, 0.0, v0_ned_m_s=(5.0, 0, 0))
    assert short.sample(0.0).velocity_ned_m_s[0] == pytest.approx(math.sqrt(3.0 * 1.0))


def test_a_leg_of_no_length_is_a_hold_with_the_new_yaw():
    traj = straight_leg((1, 2, -3), (1, 2, -3), LIMITS, 5.0, 0.0, 1.0)
    assert len(traj) == 1 and traj.sample(5.0).yaw_rad == pytest.approx(1.0)


# ---------------------------------------------------------------------------- commander
@pytest.fixture
def c():
    params = make_param_store({"RTL_RETURN_ALT": 6.0, "RTL_DESCEND_ALT": 3.0})
    c = Commander(params, PERIOD, 488.0)
    c.set_sim_link(True)
    c.update(0.0, 0.0, vs())
    assert c.arm(0.1, 0.1, vs()).accepted
    assert c.takeoff(0.2, vs(), 2.5).accepted
    c.update(30.0, 30.0, vs((0, 0, -2.5)))
    assert c.state is FlightState.HOLD
    c.pop_events()
    return c


def fly_leg(c, now, p):
    """The vehicle at the current leg's end ``p`` after its time: the commander's next step."""
    now = max(now, c.trajectory.t_end_s) + 0.01
    c.update(now, now, vs(p))
    return now


def test_rtl_climbs_flies_home_descends_lands_and_disarms(c):
    far = (20.0, -10.0, -2.5)
    assert c.reposition(31.0, vs((0, 0, -2.5)), far).accepted
    now = fly_leg(c, 31.0, far)
    assert c.state is FlightState.HOLD
    d = c.rtl(now, vs(far))
    assert d.accepted and c.state is FlightState.RTL
    assert modes.custom_mode(c) == px4.RTL_MODE and c.landed_state is LandedState.IN_AIR
    assert any("return to launch" in text for _, text in c.pop_events())
    ends = []
    for p in [(20.0, -10.0, -6.0), (0.0, 0.0, -6.0), (0.0, 0.0, -3.0)]:
        ends.append(c.trajectory.sample(c.trajectory.t_end_s).position_ned_m)
        now = fly_leg(c, now, p)
    np.testing.assert_allclose(ends, [(20, -10, -6), (0, 0, -6), (0, 0, -3)], atol=1e-9)  # climb, home, descend
    # then the landing path from above home, into the ground
    assert c.state is FlightState.RTL and c.landed_state is LandedState.LANDING and c.modes.rtl.landing
    land = c.trajectory
    np.testing.assert_allclose(land.sample(land.t_end_s).position_ned_m, [0, 0, 1.0])
    assert land.sample(now).velocity_ned_m_s[2] == pytest.approx(c.params["NAV_LAND_SPEED"])
    # on the ground, still, the reference below it: landed for COM_DISARM_LAND -> disarmed
    for _ in range(10):
        now += 1.0
        c.update(now, now, vs((0.05, 0.0, 0.0)))
    assert c.state is FlightState.DISARMED


def test_rtl_from_higher_keeps_the_altitude_and_near_home_only_descends(c):
    assert c.reposition(31.0, vs((0, 0, -2.5)), (5.0, 5.0, -9.0)).accepted
    now = fly_leg(c, 31.0, (5.0, 5.0, -9.0))
    assert c.rtl(now, vs((5.0, 5.0, -9.0))).accepted
    first = c.trajectory.sample(c.trajectory.t_end_s).position_ned_m
    np.testing.assert_allclose(first, [5, 5, -9])  # no climb: a leg of no length, then home at 9 m
    now = fly_leg(c, now, (5.0, 5.0, -9.0))
    np.testing.assert_allclose(c.trajectory.sample(c.trajectory.t_end_s).position_ned_m, [0, 0, -9])
    c2 = c
    assert c2.hold(now, vs((0.1, 0, -2.5))).accepted
    assert c2.rtl(now, vs((0.1, 0.0, -2.5))).accepted  # within NAV_ACC_RAD of home: straight down
    assert len(c2.navigator.plan) == 1
    np.testing.assert_allclose(c2.trajectory.sample(c2.trajectory.t_end_s).position_ned_m, [0, 0, -2.5])


def test_rtl_and_goto_are_refused_on_the_ground_with_a_reason():
    c = Commander(make_param_store(), PERIOD)
    c.set_sim_link(True)
    c.update(0.0, 0.0, vs())
    d = c.rtl(0.1, vs())
    assert d.outcome is Outcome.DENIED and "disarmed" in d.reason
    assert c.arm(0.1, 0.1, vs()).accepted
    for d in (c.rtl(0.2, vs()), c.reposition(0.2, vs(), (1, 1, -3)), c.set_mode(0.2, 0.2, vs(), Mode.POSCTL)):
        assert d.outcome is Outcome.DENIED and ("ground" in d.reason or "air" in d.reason), d.reason
    assert c.state is FlightState.ARMED


def test_goto_holds_at_the_target_keeps_nan_axes_and_refuses_bad_targets(c):
    here = vs((0, 0, -2.5), yaw=0.5)
    assert c.reposition(31.0, here, (4.0, math.nan, math.nan), 2.0, 1.0).accepted
    assert c.state is FlightState.HOLD and modes.custom_mode(c) == px4.HOLD_MODE
    traj = c.trajectory
    end = traj.sample(traj.t_end_s + 100.0)
    np.testing.assert_allclose(end.position_ned_m, [4.0, 0.0, -2.5])
    assert end.yaw_rad == pytest.approx(1.0)
    assert max(np.linalg.norm(traj.velocity_ned_m_s[:, :2], axis=1)) == pytest.approx(2.0)  # param1 speed
    fly_leg(c, 31.0, (4.0, 0.0, -2.5))
    assert c.state is FlightState.HOLD and c.trajectory is traj  # holds the leg's end
    assert c.hold(40.0, here).accepted and c.trajectory is traj  # Hold again: nothing changes
    assert c.reposition(41.0, here, (8.0, 0.0, -2.5)).accepted
    assert c.hold(41.5, vs((0.5, 0, -2.5))).accepted  # Hold during a go-to: stops where it is
    assert len(c.trajectory) == 1
    np.testing.assert_allclose(c.trajectory.sample(50.0).position_ned_m, [0.5, 0, -2.5])
    traj = c.trajectory
    for target, speed, why in [
        ((1.0, 1.0, 0.2), None, "above home"),  # into the ground
        ((20000.0, 0.0, -3.0), None, "from home"),
        ((1.0, 1.0, -3.0), 50.0, "MPC_XY_VEL_MAX"),
    ]:
        d = c.reposition(40.0, here, target, speed)
        assert d.outcome is Outcome.DENIED and why in d.reason, d.reason
    assert c.trajectory is traj


def test_change_speed_rebuilds_the_leg_being_flown_and_refuses_bad_values(c):
    assert c.reposition(31.0, vs((0, 0, -2.5)), (60.0, 0.0, -2.5)).accepted
    assert max(c.trajectory.velocity_ned_m_s[:, 0]) == pytest.approx(c.params["MPC_XY_CRUISE"])
    assert c.change_speed(32.0, vs((2.0, 0, -2.5), (3.0, 0, 0)), 1.0, 8.0).accepted
    leg = c.trajectory
    np.testing.assert_allclose(leg.sample(32.0).position_ned_m, [2.0, 0, -2.5])  # from the vehicle
    np.testing.assert_allclose(leg.sample(32.0).velocity_ned_m_s, [3.0, 0, 0])  # at its speed
    assert max(leg.velocity_ned_m_s[:, 0]) == pytest.approx(8.0)
    for st, sp, why in [(1.0, 30.0, "MPC_XY_VEL_MAX"), (7.0, 3.0, "speed type"), (2.0, 20.0, "climb"), (1, None, "")]:
        d = c.change_speed(33.0, None, st, sp)
        assert d.outcome is Outcome.DENIED and why in d.reason, d.reason
    assert c.trajectory is leg
    assert c.change_speed(33.0, vs((2.0, 0, -2.5)), 1.0, -1.0).accepted  # back to the default
    assert max(c.trajectory.velocity_ned_m_s[:, 0]) == pytest.approx(c.params["MPC_XY_CRUISE"])


def test_position_mode_sticks_fly_along_the_heading_and_released_sticks_hold(c):
    yaw = math.pi / 2  # facing east
    here = vs((0, 0, -2.5), yaw=yaw)
    c.hold(30.0, here)
    assert c.set_mode(30.0, 30.0, here, Mode.POSCTL).accepted
    assert c.state is FlightState.POSCTL and modes.custom_mode(c) == px4.POSCTL_MODE
    now, wall = 30.0, 100.0
    for k in range(500):  # 2 s of full forward stick, hold altitude
        now += PERIOD
        wall += PERIOD
        if k % 25 == 24:  # 10 Hz, the last at the end of the 2 s
            assert c.on_manual_control(1000, 0, 500, 0, wall).accepted
        c.update(now, wall, here)
    ref = c.trajectory.sample(now)
    np.testing.assert_allclose(ref.velocity_ned_m_s, [0.0, c.params["MPC_VEL_MANUAL"], 0.0], atol=1e-6)
    assert ref.position_ned_m[2] == pytest.approx(-2.5)
    east = ref.position_ned_m[1]
    assert 0.5 * 5.0 * 2.0 < east < 5.0 * 2.0
    # the joystick goes silent: stale after STALE_S, centred, the setpoint brakes and holds
    for _ in range(int(4.0 / PERIOD)):
        now += PERIOD
        wall += PERIOD
        c.update(now, wall, here)
    hold = c.trajectory
    assert len(hold) == 1
    stop = hold.sample(now).position_ned_m[1]
    v = c.params["MPC_VEL_MANUAL"]
    # it ran on for STALE_S, then braked at MPC_ACC_HOR
    assert stop - east == pytest.approx(v * STALE_S + v * v / (2 * c.params["MPC_ACC_HOR"]), rel=0.05)
    c.update(now + 1.0, wall + 1.0, here)
    assert c.trajectory.sample(now + 1).position_ned_m[1] == pytest.approx(stop)


def test_stick_input_ignores_out_of_range_counts_why_and_treats_unused_axes_as_centred():
    s = StickInput()
    assert s.submit(0, 0, 1000, 0, 1.0) is None
    assert s.now(1.0, 0.1) == (0.0, 0.0, 1.0, 0.0)
    assert "x=2000" in s.submit(2000, 0, 500, 0, 1.1)
    assert "z=-1" in s.submit(0, 0, -1, 0, 1.1)
    assert s.rejected == {"x out of range": 1, "z out of range": 1}
    assert s.now(1.1, 0.1)[2] == 1.0  # the bad ones changed nothing
    assert s.submit(32767, 32767, 32767, 600, 1.2) is None
    assert s.now(1.2, 0.1) == pytest.approx((0.0, 0.0, 0.0, (0.6 - 0.1) / 0.9))
    assert s.now(1.2 + STALE_S + 0.01, 0.1) == (0.0, 0.0, 0.0, 0.0)  # stale: centred


# ---------------------------------------------------------------------------- DO_REPOSITION's point
def test_reposition_target_reads_every_frame_and_unset_fields():
    from pymavlink.dialects.v20 import common as mavlink2

    from autopilot.mavlink.nav_commands import INT32_UNSET, reposition_target
    from sitl_common.command_params import command_params
    from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane

    ltp = LocalTangentPlane.at(DEFAULT_HOME)
    lat, lon, _ = ltp.to_geodetic(30.0, -20.0, 0.0)
    nan = math.nan

    def cmd_int(frame, x, y, z):
        m = mavlink2.MAVLink_command_int_message(1, 1, frame, 192, 0, 0, -1, 1, 0, nan, x, y, z)
        return reposition_target(m, command_params(m, True), ltp, -0.5)

    def cmd_long(lat_deg, lon_deg, alt):
        m = mavlink2.MAVLink_command_long_message(1, 1, 192, 0, -1, 1, 0, nan, lat_deg, lon_deg, alt)
        return reposition_target(m, command_params(m, False), ltp, -0.5)

    xi, yi = round(lat * 1e7), round(lon * 1e7)
    np.testing.assert_allclose(
        cmd_int(mavlink2.MAV_FRAME_GLOBAL_INT, xi, yi, DEFAULT_HOME[2] + 5), (30, -20, -5), atol=0.02
    )
    # above home (home 0.5 m above the origin)
    np.testing.assert_allclose(
        cmd_int(mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, xi, yi, 5.0), (30, -20, -5.5), atol=0.02
    )
    np.testing.assert_allclose(cmd_int(mavlink2.MAV_FRAME_LOCAL_NED, 12345, -20000, -4.0), (1.2345, -2.0, -4.0))
    np.testing.assert_allclose(cmd_long(lat, lon, DEFAULT_HOME[2] + 2), (30, -20, -2), atol=0.02)
    keep = cmd_int(mavlink2.MAV_FRAME_GLOBAL_INT, INT32_UNSET, INT32_UNSET, nan)
    assert all(math.isnan(v) for v in keep)
    n, e, d = cmd_long(nan, nan, DEFAULT_HOME[2] + 3)
    assert math.isnan(n) and math.isnan(e) and d == pytest.approx(-3.0)
    assert "frame 4" in cmd_int(mavlink2.MAV_FRAME_LOCAL_ENU, 0, 0, 1.0)
    assert "out of range" in cmd_long(91.0, 0.0, 500.0)
