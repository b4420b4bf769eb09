"""Time and state sanity on the HIL path, in process (no sockets): which HIL_SENSOR times the
autopilot core accepts (docs/architecture.md, "HIL trust"), what it does with a bad or missing
state, that no uint64 time raises anywhere downstream, and the simulator's bounded schedule.

Criteria: a clock reset (disarm) only when the time returns below 1 s; any other backwards time,
a lockstep jump of more than 1 s and any time >= 2^53 us are dropped, counted and change nothing
(clock, commander state, reply); nothing but such times for 2 s of wall time are taken as the
simulator's truth; a hovering vehicle whose poses turn NaN keeps flying on the last good state
(altitude kept), reports DEGRADED and refuses to arm, and recovers after 50 good states.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

import simulator.hil_values as hv
from autopilot.core import CLOCK_RESET_WINDOW_US, MAX_TIME_JUMP_US, MAX_TIME_USEC, STATE_RECOVER_N, Autopilot
from autopilot.laws.types import VehicleState
from autopilot.mavlink import modes, telemetry
from autopilot.mavlink.hil import HilDecoder
from autopilot.param_table import make_param_store
from autopilot.vehicle.decisions import FlightState, Health, Outcome
from autopilot.vehicle.failsafes import BatteryReport
from gcs_tools.runners.inprocess import InMemoryHil
from simulator.session import MAX_PENDING_CHANGES, create_session
from simulator.sim_params import ParamError
from sitl_common import px4
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane
from sitl_common.hil import roundtrip
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
UINT64_MAX = (1 << 64) - 1


@pytest.fixture
def ap():
    a = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, warm_up=False)
    a.commander.set_sim_link(True)
    return a


def at(t_us, z=0.0):
    return VehicleState(t_us * 1e-6, np.array([0.0, 0.0, z]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))


def run_to(ap, t0_us, t1_us, z=0.0):
    t = t0_us
    while t <= t1_us:
        assert ap.hil_sensor(t, at(t, z), 0.0) != "dropped"
        t += 4000
    return t - 4000


def test_clock_resets_only_when_time_returns_near_zero(ap):
    last = run_to(ap, 0, 3_000_000)
    assert ap.commander.arm(ap.now_s, 0.0, None).accepted
    # backwards, but not near zero: a stale or forged state, not a restart
    assert ap.hil_sensor(2_000_000, at(2_000_000), 0.0) == "dropped"
    assert ap.stats["time_past"] == 1 and ap.stats["clock_resets"] == 0
    assert ap.commander.armed and ap.now_s == pytest.approx(last * 1e-6)
    assert ap.hil_sensor(last + 4000, at(last + 4000), 0.0) == "step"  # the genuine stream goes on
    # back below the window: the simulator restarted
    assert ap.hil_sensor(CLOCK_RESET_WINDOW_US - 4000, at(0), 0.0) == "reset"
    assert ap.stats["clock_resets"] == 1 and ap.commander.state is FlightState.DISARMED


def test_far_future_times_are_dropped_and_counted_in_lockstep(ap):
    last = run_to(ap, 0, 1_000_000)
    steps = ap.stats["steps"]
    for jump in (MAX_TIME_JUMP_US + 1, 10_000_000, MAX_TIME_USEC, UINT64_MAX):
        assert ap.hil_sensor(last + jump if jump < MAX_TIME_USEC else jump, at(0, -5.0), 0.0) == "dropped"
    assert ap.stats["time_future"] == 4 and ap.stats["steps"] == steps
    assert ap.now_s == pytest.approx(last * 1e-6) and ap.state.position_ned_m[2] == 0.0  # nothing changed
    assert ap.hil_sensor(last + MAX_TIME_JUMP_US, at(0), 0.0) == "step"  # 1 s ahead is still in range
    assert ap.stats["clock_resets"] == 0


def test_the_first_time_may_be_anything_below_the_bound(ap):
    assert ap.hil_sensor(UINT64_MAX, at(0), 0.0) == "dropped"  # never a clock
    assert ap.hil_sensor(MAX_TIME_USEC - 1, at(0), 0.0) == "step"  # an autopilot restarted late in a run
    assert ap.now_s == pytest.approx((MAX_TIME_USEC - 1) * 1e-6)


def test_wall_clock_mode_accepts_forward_jumps():
    a = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, lockstep=False, warm_up=False)
    a.hil_sensor(0, at(0), 0.0)
    assert a.hil_sensor(10_000_000, at(10_000_000), 0.0) == "held"  # a simulator stepping on without us
    assert a.hil_sensor(UINT64_MAX, at(0), 0.0) == "dropped"


@pytest.mark.parametrize("t_new_us", [60_000_000, 2_000_000])
def test_only_out_of_range_times_for_two_seconds_are_the_new_truth(ap, t_new_us):
    """A simulator that stepped on while we were stopped (ahead), or restarted and ran on while
    we did not listen (behind, not near zero): after 2 s of wall time of nothing else, followed."""
    run_to(ap, 0, 30_000_000)
    for wall in (100.0, 101.0, 101.9):
        assert ap.hil_sensor(t_new_us, at(t_new_us), wall) == "dropped"
    result = ap.hil_sensor(t_new_us, at(t_new_us), 102.0)
    assert result == ("step" if t_new_us > 30_000_000 else "reset")
    assert ap.stats["time_resyncs"] == 1 and ap.now_s == pytest.approx(t_new_us * 1e-6)
    # one good state in between restarts the 2 s: a lone forged time is never followed
    ap.hil_sensor(t_new_us + 999_999_999, at(0), 200.0)
    ap.hil_sensor(t_new_us + 4000, at(t_new_us + 4000), 201.0)
    assert ap.hil_sensor(t_new_us + 999_999_999, at(0), 203.0) == "dropped"


def test_huge_times_never_raise_in_telemetry_or_the_commanders_paths(ap):
    """A clock at the largest accepted time: hold, land, takeoff paths and every telemetry
    builder (uint64 time_usec, uint32 time_boot_ms) still work."""
    t = MAX_TIME_USEC - 1
    ap.hil_sensor(t, at(t), 0.0)
    cmd = ap.commander
    assert cmd.arm(ap.now_s, 0.0, None).accepted
    assert cmd.takeoff(ap.now_s, None, 3.0).accepted
    for k in range(1, 50):
        ap.hil_sensor(t + 4000 * k, at(t + 4000 * k, -0.01 * k), 0.0)
    assert cmd.hold(ap.now_s, None).accepted and cmd.land(ap.now_s, None).accepted
    for now_s in (ap.now_s, UINT64_MAX * 1e-6):  # and beyond it, should a clock ever get there
        snap = telemetry.Snapshot(
            now_s, 0, ap.state, ap.command, cmd.trajectory, cmd.home_ned_m, LocalTangentPlane.at(DEFAULT_HOME),
            cmd.armed, True, 0, ap.stats, 0, 0, VEHICLE.motor.max_speed_rad_s, px4.LAND_MODE,
            BatteryReport(25.0, 30.0, 0.5, 1.0, 1e5, (4.2,) * 6, 600.0), 1,
        )  # fmt: skip
        enc = telemetry.Encoder(mavlink2.MAVLink(None, srcSystem=1, srcComponent=1))
        for mid, build in telemetry.BUILDERS.items():
            for frame in build(enc, snap):
                assert mavlink2.MAVLink(None).parse_buffer(frame)[0].get_msgId() == mid


def test_sensor_without_pose_has_no_state_and_never_reuses_an_old_pose():
    dec = HilDecoder()
    sensor = lambda t: (t, 0.0, 0.0, -9.8) + (0.0,) * 10 + (0x1FFF, 0)  # noqa: E731
    assert dec.sensor(sensor(1000))[1] is None and dec.no_pose == 1  # no ODOMETRY at all
    pose = (1.0, 2.0, -3.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dec.odometry((2000, *pose) + (0,) * 47)
    assert dec.sensor(sensor(2000))[1].position_ned_m[2] == -3.0
    assert dec.sensor(sensor(3000))[1] is None  # the 2000 us pose was this exchange's, not the next
    dec.odometry((3500, *pose) + (0,) * 47)
    assert dec.sensor(sensor(4000))[1] is None and dec.no_pose == 3  # a pose of another time


def _poisoned(hil: InMemoryHil, meas, field: int):
    """The in-memory HIL exchange of ``meas`` with ODOMETRY field ``field`` NaN."""
    head = hil._odom_head
    values = list(head.unpack(head.pack(*hv.odometry_head(meas))) + hil._odom_rest)
    values[field] = math.nan
    hil.decoder.odometry(tuple(values))
    return hil.decoder.sensor(roundtrip(hil._sensor, hv.sensor_values(meas)))


def test_nan_poses_fly_on_the_last_good_state_degraded_until_good_states_resume():
    session = create_session(VEHICLE, rate_hz=250.0)
    ap = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, warm_up=False)
    hil = InMemoryHil()
    cmd = ap.commander
    cmd.set_sim_link(True)

    def exchange(poison=None):
        meas = session.measure()
        t_us, state, acc = hil.state(meas) if poison is None else _poisoned(hil, meas, poison)
        assert ap.hil_sensor(t_us, state, session.t_s, acc) != "dropped"
        session.apply_actuators(ap.controls, "rotor-speeds")
        session.advance()
        return state

    exchange()
    assert cmd.arm(ap.now_s, 0.0, None).accepted and cmd.takeoff(ap.now_s, None, 3.0).accepted
    while cmd.state is not FlightState.HOLD or session.t_s < 12.0:
        exchange()
    z_hold = session.plant.state.position_ned_m[2]
    assert z_hold == pytest.approx(-3.0, abs=0.05) and cmd.health is Health.ACTIVE
    for k in range(62):  # 0.25 s of NaN poses (x, then the quaternion)
        assert exchange(poison=1 if k % 2 else 4) is None
        assert cmd.health is Health.DEGRADED and cmd.state is FlightState.HOLD
        assert ap.state.t_s == pytest.approx(ap.now_s)  # the last good state, moved to now
        assert min(ap.controls[:4]) > 0.0  # still flying it
    assert modes.MAV_STATE[cmd.health] == mavlink2.MAV_STATE_CRITICAL
    drift = abs(session.plant.state.position_ned_m[2] - z_hold)
    assert drift < 0.05  # flown on the last good state (motors off: 0.3 m of fall)
    assert ap.stats["bad_states"] == 62 and hil.decoder.dropped == 62
    assert any("invalid" in text for _, text in cmd.pop_events())
    disarmed = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, warm_up=False)
    disarmed.commander.set_sim_link(True)
    disarmed.hil_sensor(0, at(0), 0.0)
    disarmed.hil_sensor(4000, None, 0.0)
    decision = disarmed.commander.arm(0.004, 0.0, None)
    assert decision.outcome is Outcome.TEMPORARILY_REJECTED and "state invalid" in decision.reason
    for _ in range(STATE_RECOVER_N - 1):
        exchange()
    assert cmd.health is Health.DEGRADED  # not one good state too early
    exchange()
    assert cmd.health is Health.ACTIVE and any("valid again" in text for _, text in cmd.pop_events())
    for _ in range(250):
        exchange()
    assert session.plant.state.position_ned_m[2] == pytest.approx(z_hold, abs=0.05)


def test_pending_scheduled_changes_are_capped():
    session = create_session(VEHICLE, rate_hz=250.0)
    for k in range(MAX_PENDING_CHANGES):
        session.schedule("SIM_MASS", 4.0 + 0.001 * k, 100.0 + k)
    with pytest.raises(ParamError, match="already pending"):
        session.schedule("SIM_WIND_N", 1.0, 50.0)
    assert session.pending_changes == MAX_PENDING_CHANGES
    session.schedule("SIM_WIND_N", 1.0, math.nan)  # 'now' is not queued: still allowed
    assert session.params["SIM_WIND_N"] == 1.0
