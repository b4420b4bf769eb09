"""The commander's state machine, decisions and failsafes, on a fake clock (autopilot.vehicle.commander)."""

import math

import numpy as np
import pytest
from setpoints import send_setpoint

from autopilot.laws.types import VehicleState
from autopilot.mavlink import modes
from autopilot.mavlink import position_target as pt
from autopilot.mavlink.position_target import SetpointFields
from autopilot.vehicle import commander as cm
from autopilot.vehicle import failsafes, land_detector
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.decisions import FlightState, Health, LandedState, Level, Mode, Outcome
from autopilot.vehicle.modes import land as land_mode
from sitl_common import px4
from sitl_common.params import ParamStore

AIRBORNE_CONFIRM_S = next(s.default for s in land_detector.PARAMS if s.name == "LNDMC_FFALL_TTRI")

PERIOD = 0.004
POS_ONLY = pt._VEL_BITS | pt._ACC_BITS | pt.IGNORE_YAW_RATE
HOME_AMSL = 488.0


def vs(z=0.0, v=(0.0, 0.0, 0.0), x=0.0, t=0.0):
    return VehicleState(t, np.array([x, 0.0, z]), np.array(v, dtype=float), np.array([1.0, 0, 0, 0]), np.zeros(3))


@pytest.fixture
def params():
    return ParamStore(cm.PARAMS + failsafes.PARAMS)


@pytest.fixture
def c(params):
    c = Commander(params, PERIOD, HOME_AMSL)
    c.set_sim_link(True)
    c.update(0.0, 0.0, vs())
    c.pop_events()
    return c


def fly_to_hold(c, alt=2.5):
    assert c.arm(0.1, 0.1, vs()).accepted
    assert c.takeoff(0.2, vs(), alt).accepted
    c.update(30.0, 30.0, vs(z=-alt))
    assert c.state is FlightState.HOLD
    c.pop_events()


def stream(c, now, wall, n=2, z=-3.0, dt=0.1):
    for k in range(n):
        d = send_setpoint(
            c, SetpointFields(0, pt.FRAME_LOCAL_NED, POS_ONLY, 0.0, 0.0, z), now + k * dt, wall + k * dt, vs(z=-2.5)
        )
        assert d.accepted, d.reason


def test_px4_custom_mode_values():
    assert px4.OFFBOARD_MODE == 393216  # what MAVSDK checks for offboard
    assert px4.HOLD_MODE == (4 << 16) | (3 << 24)
    assert px4.LAND_MODE == (4 << 16) | (6 << 24)
    assert px4.TAKEOFF_MODE == (4 << 16) | (2 << 24)


def test_initial_state_is_disarmed_standby_on_ground(c):
    assert c.state is FlightState.DISARMED and not c.armed
    assert modes.custom_mode(c) == px4.HOLD_MODE
    assert modes.base_mode(c.armed) & 1 and not modes.base_mode(c.armed) & 128  # custom modes, disarmed
    assert c.health is Health.STANDBY
    assert c.landed_state is LandedState.ON_GROUND
    assert c.trajectory is None


def test_arming_needs_the_simulator_and_a_state(params):
    c = Commander(params, PERIOD)
    d = c.arm(0.0, 0.0, None)
    assert d.outcome is Outcome.TEMPORARILY_REJECTED and "simulator" in d.reason
    c.set_sim_link(True)
    d = c.arm(0.0, 0.0, None)
    assert d.outcome is Outcome.TEMPORARILY_REJECTED and "state" in d.reason
    assert c.arm(0.0, 0.0, None, force=True).accepted and c.armed  # force skips the checks


def test_arm_takeoff_hold_land_disarm(c):
    v0 = c.version
    assert c.arm(1.0, 1.0, vs()).accepted
    assert c.state is FlightState.ARMED and c.armed
    assert c.health is Health.ACTIVE and c.version > v0
    assert c.update(1.1, 1.1, vs()) is None  # armed on the ground: motors idle
    assert c.arm(1.2, 1.2, vs()).accepted  # idempotent
    assert c.takeoff(2.0, vs(), math.nan).accepted  # NaN = MIS_TAKEOFF_ALT
    assert c.state is FlightState.TAKEOFF and modes.custom_mode(c) == px4.TAKEOFF_MODE
    assert c.landed_state is LandedState.TAKEOFF
    traj = c.trajectory
    target = -c.params["MIS_TAKEOFF_ALT"]
    assert traj.sample(traj.t_end_s).position_ned_m[2] == pytest.approx(target)
    # constant climb speed from the start: eq. (9) needs motion where the vehicle is
    np.testing.assert_allclose(traj.sample(2.0).velocity_ned_m_s, [0, 0, -c.params["NAV_TKO_SPEED"]])
    assert traj.t_end_s - 2.0 == pytest.approx(-target / c.params["NAV_TKO_SPEED"], rel=1e-6)
    assert c.takeoff(2.1, vs(), 5.0).accepted  # a retry while taking off
    c.update(traj.t_end_s + 0.1, 10.0, vs(z=target + 1.0))  # not there yet
    assert c.state is FlightState.TAKEOFF
    c.update(traj.t_end_s + 0.2, 10.0, vs(z=target + 0.1))
    assert (
        c.state is FlightState.HOLD and modes.custom_mode(c) == px4.HOLD_MODE and c.landed_state is LandedState.IN_AIR
    )
    np.testing.assert_allclose(c.trajectory.sample(0).position_ned_m, [0, 0, target])
    d = c.disarm(10.0, vs(z=target))
    assert d.outcome is Outcome.DENIED and "in flight" in d.reason and c.armed
    assert c.land(20.0, vs(z=target)).accepted
    assert (
        c.state is FlightState.LAND and modes.custom_mode(c) == px4.LAND_MODE and c.landed_state is LandedState.LANDING
    )
    land = c.trajectory
    assert land.sample(land.t_end_s).position_ned_m[2] == pytest.approx(land_mode.LAND_BELOW_HOME_M)  # into the ground
    np.testing.assert_allclose(land.sample(20.0).velocity_ned_m_s, [0, 0, c.params["NAV_LAND_SPEED"]])
    # descending: not landed; on the ground (still, reference below it) for COM_DISARM_LAND: disarmed
    c.update(21.0, 21.0, vs(z=-1.8, v=(0, 0, 0.7)))
    assert c.state is FlightState.LAND
    t = 25.0
    c.update(t, t, vs(z=0.0))
    c.update(t + 0.5, t, vs(z=0.0))
    assert c.state is FlightState.LAND  # still for only 0.5 s of the 1 s
    c.update(t + 1.01, t, vs(z=0.0))
    assert c.state is FlightState.DISARMED and not c.armed
    assert any("landed" in text for _, text in c.pop_events())


def test_hovering_still_in_land_mode_is_not_landed(c):
    fly_to_hold(c)
    c.land(40.0, vs(z=-2.5))
    for k in range(20):  # still, but the reference is not below the vehicle: no ground contact
        c.update(40.0 + 0.1 * k, 0.0, vs(z=-2.5 + 0.07 * k))
    assert c.state is FlightState.LAND


def test_takeoff_decisions(c):
    d = c.takeoff(0.0, vs(), 2.0)
    assert d.outcome is Outcome.DENIED and "arm first" in d.reason
    c.arm(0.0, 0.0, vs())
    for bad in (0.0, -1.0, 150.0, math.inf):
        d = c.takeoff(0.0, vs(), bad)
        assert d.outcome is Outcome.DENIED and "altitude" in d.reason, bad
    assert c.state is FlightState.ARMED
    assert c.takeoff(0.0, vs(), HOME_AMSL + 4.0).accepted  # QGC/PX4 send AMSL
    traj = c.trajectory
    assert traj.sample(traj.t_end_s).position_ned_m[2] == pytest.approx(-4.0)


def test_takeoff_in_flight_is_denied(c):
    fly_to_hold(c)
    d = c.takeoff(31.0, vs(z=-2.5), 3.0)
    assert d.outcome is Outcome.DENIED and "already flying" in d.reason


def test_land_and_disarm_edge_cases(c):
    d = c.land(0.0, vs())
    assert d.outcome is Outcome.DENIED and "disarmed" in d.reason
    c.arm(0.0, 0.0, vs())
    assert c.land(0.1, vs()).accepted and c.state is FlightState.DISARMED  # on the ground: just disarm
    fly_to_hold(c)
    assert c.disarm(40.0, vs(z=-2.5), force=True).accepted and not c.armed  # forced, in the air
    assert c.disarm(41.0, vs()).accepted  # already disarmed


def test_auto_disarm_without_takeoff(c, params):
    c.arm(0.0, 0.0, vs())
    c.update(9.9, 9.9, vs())
    assert c.armed
    c.update(10.1, 10.1, vs())
    assert not c.armed
    params.set("COM_DISARM_PRFLT", 0)
    c.arm(20.0, 20.0, vs())
    c.update(1000.0, 1000.0, vs())
    assert c.armed  # 0 = never


@pytest.mark.parametrize("speed", [50.0, 0.0])  # 50x real time (PX4 SIH's factor); 0: paused
def test_auto_disarm_waits_for_both_clocks(c, speed):
    """COM_DISARM_PRFLT waits for the operator's takeoff: at 50x real time 10 s of simulated time
    are 0.2 s of wall time, too short for a person (PX4 and ArduPilot count simulated time there);
    while the simulator is paused, simulated time stands still and the vehicle has not waited."""

    def step(wall_s):  # the autopilot clock at a speed factor, 0 = paused at t = 5 s
        c.update(5.0 + speed * wall_s, 100.0 + wall_s, vs())

    c.arm(5.0, 100.0, vs())
    step(1.0)  # 50x: 55 s of simulated time; paused: 1 s of wall time
    assert c.armed
    step(9.9)
    assert c.armed
    step(10.1)
    assert c.armed is (speed == 0.0)  # paused: 0 s of simulated time yet
    if speed == 0.0:
        c.update(15.2, 111.0, vs())  # running again: 10.2 s of simulated time since the arming
        assert not c.armed


def test_arming_while_moving_holds_in_the_air(c):
    c.update(0.0, 0.0, vs(z=-5.0, v=(0, 0, 2.0)))
    assert c.arm(0.0, 0.0, vs(z=-5.0, v=(0, 0, 2.0))).accepted
    assert c.state is FlightState.HOLD
    np.testing.assert_allclose(c.trajectory.sample(0).position_ned_m, [0, 0, -5])


def test_px4_modes_map_onto_the_commanders_modes():
    assert modes.requested_mode(px4.PX4_MAIN_OFFBOARD) is Mode.OFFBOARD
    assert modes.requested_mode(px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LOITER) is Mode.HOLD
    assert modes.requested_mode(px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_TAKEOFF) is Mode.TAKEOFF
    assert modes.requested_mode(px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LAND) is Mode.LAND
    assert modes.requested_mode(px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_RTL) is Mode.RTL
    assert modes.requested_mode(px4.PX4_MAIN_POSCTL) is Mode.POSCTL
    d = modes.requested_mode(px4.PX4_MAIN_ALTCTL)
    assert d.outcome is Outcome.DENIED and "Position (3)" in d.reason
    d = modes.requested_mode(px4.PX4_MAIN_AUTO, 8)  # AUTO.FOLLOW_TARGET
    assert d.outcome is Outcome.DENIED and "unsupported" in d.reason


def test_set_mode_decisions(c):
    d = c.set_mode(0.0, 0.0, vs(), Mode.OFFBOARD)
    assert d.outcome is Outcome.DENIED and "no setpoint stream" in d.reason
    assert c.set_mode(0.0, 0.0, vs(), Mode.HOLD).accepted
    c.arm(0.0, 0.0, vs())
    assert c.set_mode(0.0, 0.0, vs(), Mode.TAKEOFF).accepted
    assert c.state is FlightState.TAKEOFF
    assert c.set_mode(1.0, 1.0, vs(z=-1), Mode.HOLD).accepted
    assert c.state is FlightState.HOLD
    assert c.set_mode(2.0, 2.0, vs(z=-1), Mode.LAND).accepted
    assert c.state is FlightState.LAND


def test_offboard_needs_a_2hz_stream_and_falls_back_to_hold_when_it_stops(c, params):
    fly_to_hold(c)
    stream(c, 40.0, 100.0, n=1)
    assert c.start_offboard(40.0, 100.7, vs(z=-2.5)).outcome is Outcome.DENIED  # 0.7 s old: no 2 Hz stream
    stream(c, 40.1, 100.1, n=1)  # one fresh setpoint is enough (as PX4; MAVSDK relies on it)
    assert c.set_mode(40.2, 100.2, vs(z=-2.5), Mode.OFFBOARD).accepted
    assert c.state is FlightState.OFFBOARD and modes.custom_mode(c) == px4.OFFBOARD_MODE
    np.testing.assert_allclose(c.trajectory.sample(40.2).position_ned_m, [0, 0, -3])
    stream(c, 40.3, 100.3, n=1, z=-4.0)  # a new live setpoint applies at once
    np.testing.assert_allclose(c.trajectory.sample(40.3).position_ned_m, [0, 0, -4])
    c.update(41.0, 101.2, vs(z=-3.5))
    assert c.state is FlightState.OFFBOARD  # 0.9 s of silence < COM_OF_LOSS_T
    c.update(41.1, 101.4, vs(z=-3.9))
    assert c.state is FlightState.HOLD
    np.testing.assert_allclose(c.trajectory.sample(0).position_ned_m, [0, 0, -3.9])
    assert any("setpoints lost" in t for _, t in c.pop_events())
    # COM_OBL_ACT = 2: land instead
    params.set("COM_OBL_ACT", 2)
    stream(c, 50.0, 110.0)
    c.start_offboard(50.2, 110.2, vs(z=-3.9))
    c.check_links(50.3, 111.5)
    assert c.state is FlightState.LAND


def test_offboard_selected_while_disarmed_is_entered_at_arming(c):
    stream(c, 1.0, 1.0)
    assert c.start_offboard(1.1, 1.1, vs()).accepted
    assert c.state is FlightState.DISARMED and modes.custom_mode(c) == px4.OFFBOARD_MODE
    assert c.arm(1.2, 1.2, vs()).accepted
    assert c.state is FlightState.OFFBOARD


def test_gcs_loss_in_offboard(c, params):
    fly_to_hold(c)
    stream(c, 40.0, 100.0)
    c.start_offboard(40.1, 100.1, vs(z=-2.5))
    c.check_links(40.1, 100.15)
    assert c.state is FlightState.OFFBOARD  # no GCS ever seen: no datalink failsafe
    c.on_gcs_heartbeat(100.2)
    for k in range(1, 60):  # keep the setpoint stream alive, the GCS silent
        stream(c, 40.1 + 0.1 * k, 100.1 + 0.1 * k, n=1)
        c.check_links(40.1 + 0.1 * k, 100.1 + 0.1 * k)
    assert c.state is FlightState.HOLD  # 5 s without GCS heartbeat
    assert any("GCS link lost" in t for _, t in c.pop_events())
    params.set("COM_DLL_ACT", 0)
    c.on_gcs_heartbeat(110.0)
    stream(c, 50.0, 110.0)
    c.start_offboard(50.1, 110.1, vs(z=-2.5))
    for k in range(1, 70):
        stream(c, 50.1 + 0.1 * k, 110.1 + 0.1 * k, n=1)
        c.check_links(50.1 + 0.1 * k, 110.1 + 0.1 * k)
    assert c.state is FlightState.OFFBOARD  # action 0: warn only
    assert any("GCS link lost" in t for _, t in c.pop_events())


def test_upload_enters_offboard_runs_in_autopilot_time_and_ends_in_hold(c):
    fly_to_hold(c)
    now = 40.0
    for k in range(11):  # 1 m north over 1 s, starting 0.5 s from now
        d = send_setpoint(
            c,
            SetpointFields(
                int((now + 0.5 + 0.1 * k) * 1000), pt.FRAME_LOCAL_NED, POS_ONLY, 0.1 * k, 0.0, -2.5, yaw=0.0
            ),
            now,
            100.0,
            vs(z=-2.5),
        )
        assert d.accepted, d.reason
    assert c.offboard.source == "upload"
    assert c.start_offboard(now, 100.0, vs(z=-2.5)).accepted  # an upload is enough, no stream needed
    assert c.trajectory is c.offboard.upload
    c.update(now + 1.0, 101.0, vs(z=-2.5, x=0.5))
    assert c.state is FlightState.OFFBOARD  # no stream-loss failsafe for an upload
    c.update(now + 1.6, 103.0, vs(z=-2.5, x=1.0))
    assert c.state is FlightState.HOLD and c.offboard.upload is None
    np.testing.assert_allclose(c.trajectory.sample(0).position_ned_m, [1.0, 0, -2.5], atol=1e-9)


def test_rejected_setpoints_change_nothing_and_say_why(c):
    fly_to_hold(c)
    stream(c, 40.0, 100.0)
    c.start_offboard(40.2, 100.2, vs(z=-2.5))
    traj = c.trajectory
    d = send_setpoint(c, SetpointFields(0, pt.FRAME_LOCAL_NED, POS_ONLY, math.nan, 0.0, -3.0), 40.3, 100.3, vs(z=-2.5))
    assert d.outcome is Outcome.DENIED and "not finite" in d.reason
    assert c.trajectory is traj


def test_stale_upload_is_forgotten_and_disarm_clears_it(c):
    send_setpoint(c, SetpointFields(5000, pt.FRAME_LOCAL_NED, POS_ONLY, 0, 0, -2), 1.0, 1.0, vs())
    assert c.offboard.upload is not None
    c.update(5.1, 2.0, vs())
    assert c.offboard.upload is None
    fly_to_hold(c)
    send_setpoint(c, SetpointFields(60_000, pt.FRAME_LOCAL_NED, POS_ONLY, 0, 0, -2), 31.0, 31.0, vs(z=-2.5))
    c.disarm(32.0, vs(z=-2.5), force=True)
    assert c.offboard.upload is None


def test_simulator_loss_is_critical_and_recovers(c):
    c.set_sim_link(False)
    assert c.health is Health.CRITICAL
    assert any(sev == Level.CRITICAL and "lost" in t for sev, t in c.pop_events())
    c.set_sim_link(True)
    assert c.health is Health.STANDBY


def test_clock_reset_disarms_and_forgets(c):
    fly_to_hold(c)
    send_setpoint(c, SetpointFields(60_000, pt.FRAME_LOCAL_NED, POS_ONLY, 0, 0, -2), 31.0, 31.0, vs(z=-2.5))
    c.on_clock_reset(0.0)
    assert not c.armed and c.offboard.upload is None and c.trajectory is None


def test_params_declared_for_the_schema():
    names = {s.name for s in cm.PARAMS + failsafes.PARAMS}
    assert {"COM_OF_LOSS_T", "COM_DL_LOSS_T", "COM_DLL_ACT", "COM_SIM_LOSS_T", "MIS_TAKEOFF_ALT"} <= names
    assert all(len(n) <= 16 for n in names)
    assert ParamStore(cm.PARAMS)["COM_OF_LOSS_T"] == 1.0


# ------------------------------------------------------------------ land detector: the IMU
G = 9.81
ON_GROUND_FRD = (0.0, 0.0, -G)  # resting: the ground's reaction, 1 g upward (-z body)
FREE_FALL_FRD = (0.0, 0.0, 0.0)


def test_armed_at_rest_in_free_fall_holds_where_it_is(c):
    """A scenario that starts in the air (ground off) at v = 0: speed says 'on the ground', the
    accelerometer (nothing holds the vehicle up: ~0 g) says airborne."""
    here = vs(z=-10.0, x=2.0)
    c.on_imu(0.0, *FREE_FALL_FRD)
    assert c.airborne
    assert c.arm(0.0, 0.0, here).accepted
    assert c.state is FlightState.HOLD and c.flying
    np.testing.assert_allclose(c.trajectory.sample(0.0).position_ned_m, [2.0, 0.0, -10.0])
    assert (Level.WARNING, "airborne: holding") in c.pop_events()
    assert c.landed_state is LandedState.IN_AIR
    c.land(1.0, here)  # home was set in the air: the descent goes on below it (ground unknown)
    assert c.trajectory.position_ned_m[-1, 2] > -10.0 + 50.0


def test_armed_on_the_ground_reads_one_g_and_idles(c):
    c.on_imu(0.0, 0.3, -0.2, -G)  # a little tilt/noise: still ~1 g
    assert not c.airborne
    assert c.arm(0.0, 0.0, vs()).accepted and c.state is FlightState.ARMED


def test_armed_idle_then_falling_holds_after_the_confirmation_time(c):
    c.on_imu(0.0, *ON_GROUND_FRD)
    assert c.arm(0.0, 0.0, vs()).accepted and c.state is FlightState.ARMED
    c.pop_events()
    c.on_imu(1.0, 0.0, 0.0, -0.2 * G)  # below 0.3 g: free fall begins
    c.update(1.0, 1.0, vs(z=0.01))
    assert c.state is FlightState.ARMED  # one reading is not enough
    c.on_imu(1.01, 0.0, 0.0, -0.5 * G)  # back above 0.3 g: the count restarts
    c.on_imu(1.02, *FREE_FALL_FRD)
    c.update(1.03, 1.03, vs(z=0.02))
    assert c.state is FlightState.ARMED
    c.on_imu(1.03 + AIRBORNE_CONFIRM_S, *FREE_FALL_FRD)
    c.update(1.03 + AIRBORNE_CONFIRM_S, 1.1, vs(z=0.05, v=(0, 0, 0.3)))
    assert c.state is FlightState.HOLD
    np.testing.assert_allclose(c.trajectory.sample(2.0).position_ned_m, [0, 0, 0.05])
    assert (Level.WARNING, "airborne: holding") in c.pop_events()


def test_bad_imu_readings_are_ignored_and_a_clock_reset_forgets(c):
    c.on_imu(0.0, *FREE_FALL_FRD)
    c.on_imu(0.0, math.nan, 0.0, -G)
    assert c.airborne  # the last good reading stands
    c.on_clock_reset(0.0)
    assert not c.airborne  # unknown: speed alone decides again
    assert c.arm(0.0, 0.0, vs(z=-3.0)).accepted and c.state is FlightState.ARMED


def test_offset_clock_streamer_is_reported(c):
    fly_to_hold(c)
    sender = (1, 190)
    for k in range(3):  # 20 Hz, stamped 5 s ahead of the clock
        now = 40.0 + 0.048 * k
        d = send_setpoint(
            c,
            SetpointFields(45_000 + 50 * k, pt.FRAME_LOCAL_NED, POS_ONLY, 0.0, 0.0, -3.0),
            now,
            100.0 + 0.05 * k,
            vs(z=-2.5),
            sender=sender,
        )
        assert d.accepted
    assert c.offboard.source == "live"
    texts = [t for sev, t in c.pop_events() if sev == Level.NOTICE]
    assert len(texts) == 1 and "1/190" in texts[0] and "live" in texts[0]


def test_an_invalid_simulator_state_for_com_sim_bad_t_while_flying_lands(c):
    fly_to_hold(c, alt=3.0)
    limit = c.params["COM_SIM_BAD_T"]
    c.set_state_ok(False)
    t0 = 31.0
    c.update(t0, t0, vs(z=-3.0))  # the last good state, moved to now (autopilot.core)
    c.update(t0 + 0.5 * limit, t0, vs(z=-3.0))
    assert c.state is FlightState.HOLD  # not yet
    c.update(t0 + limit, t0, vs(z=-3.0))
    assert c.state is FlightState.LAND
    events = c.pop_events()
    assert any(lv is Level.CRITICAL and "simulator state invalid" in t and "landing" in t for lv, t in events), events
    # down from the last good state
    traj = c.trajectory
    assert traj.sample(traj.t_end_s).position_ned_m[2] > -3.0
    # a frozen state on the ground still, is not a landing: no disarm until the state is good
    for k in range(2000):
        c.update(traj.t_end_s + k * PERIOD, t0, vs(z=0.0))
    assert c.state is FlightState.LAND and c.armed


def test_a_short_invalid_state_or_com_sim_bad_t_zero_does_not_land(c):
    fly_to_hold(c, alt=3.0)
    limit = c.params["COM_SIM_BAD_T"]
    c.set_state_ok(False)
    c.update(31.0, 31.0, vs(z=-3.0))
    c.set_state_ok(True)  # good again before the limit: the count starts over
    c.update(31.0 + 0.9 * limit, 31.0, vs(z=-3.0))
    c.set_state_ok(False)
    c.update(31.0 + 1.0 * limit, 31.0, vs(z=-3.0))
    c.update(31.0 + 1.8 * limit, 31.0, vs(z=-3.0))
    assert c.state is FlightState.HOLD
    c.params.set("COM_SIM_BAD_T", 0.0)
    c.update(31.0 + 10 * limit, 31.0, vs(z=-3.0))
    assert c.state is FlightState.HOLD
