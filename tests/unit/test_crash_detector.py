"""The failure detector (autopilot.vehicle.crash_detector) through the commander: flip, free fall
and crash disarm with a CRITICAL reason; no arming or take-off upside down (issue 26)."""

import math

import numpy as np
import pytest

from autopilot.laws.types import VehicleState
from autopilot.vehicle import commander as cm
from autopilot.vehicle import crash_detector, failsafes
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.decisions import FlightState, Level, Outcome
from sitl_common.params import ParamStore

pytestmark = pytest.mark.unit
PERIOD = 0.004
UPSIDE_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # 180 deg about body x
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def vs(q=LEVEL, z=0.0, v=(0.0, 0.0, 0.0)):
    return VehicleState(0.0, np.array([0.0, 0.0, z]), np.array(v, dtype=float), np.asarray(q, float), np.zeros(3))


def tilted(angle_rad):
    return np.array([math.cos(angle_rad / 2), math.sin(angle_rad / 2), 0.0, 0.0])


@pytest.fixture
def c():
    c = Commander(ParamStore(cm.PARAMS + failsafes.PARAMS + crash_detector.PARAMS), PERIOD)
    c.set_sim_link(True)
    c.on_imu(0.0, 0.0, 0.0, -9.81)  # resting on the ground
    c.update(0.0, 0.0, vs())
    return c


def hold_at(c, z=-3.0):
    assert c.arm(0.1, 0.1, vs()).accepted
    assert c.takeoff(0.2, vs(), -z).accepted
    c.update(30.0, 30.0, vs(z=z))
    assert c.state is FlightState.HOLD
    c.pop_events()


def run(c, t0, t1, state, imu=(0.0, 0.0, -9.81)):
    t = t0
    while t < t1 and c.armed:
        c.on_imu(t, *imu)
        c.update(t, t, state)
        t += PERIOD
    return t


def test_a_flip_after_a_takeoff_from_the_ground_disarms_and_says_why(c):
    hold_at(c)
    run(c, 30.0, 30.2, vs(tilted(math.radians(100)), z=-2.0, v=(0, 0, 3.0)))
    assert c.armed  # not yet FD_FAIL_TTRI
    t = run(c, 30.2, 31.0, vs(tilted(math.radians(100)), z=-2.0, v=(0, 0, 3.0)))
    assert not c.armed and t < 30.0 + 0.3 + 0.01
    texts = [(lvl, txt) for lvl, txt in c.pop_events()]
    assert (Level.CRITICAL, "failsafe: disarmed (flip)") in texts
    assert any(lvl is Level.CRITICAL and txt.startswith("flip detected: tilt 100 deg") for lvl, txt in texts)


def test_a_short_excursion_beyond_the_limit_is_not_a_flip(c):
    hold_at(c)
    run(c, 30.0, 30.2, vs(tilted(math.radians(80)), z=-3.0, v=(1.0, 0, 0)))
    run(c, 30.2, 32.0, vs(tilted(math.radians(20)), z=-3.0, v=(1.0, 0, 0)))
    assert c.state is FlightState.HOLD
    assert not [t for _, t in c.pop_events() if "detected" in t]


def test_a_flight_armed_in_the_air_is_told_but_not_disarmed(c):
    """FD_ACT 1: an experiment that starts in the air (paper case 3 upside down) is not ended."""
    c.on_imu(0.0, 0.0, 0.0, 0.0)  # free fall: airborne
    assert c.arm(0.1, 0.1, vs(UPSIDE_DOWN)).accepted
    assert c.state is FlightState.HOLD
    run(c, 0.1, 2.0, vs(UPSIDE_DOWN, v=(0, 0, 5.0)), imu=(0.0, 0.0, 9.81))
    assert c.armed
    assert any(t.startswith("flip detected") and not t.endswith("disarming") for _, t in c.pop_events())


def test_fd_act_2_disarms_a_flight_begun_in_the_air_and_0_only_tells(c):
    c.params.set("FD_ACT", 2)
    c.on_imu(0.0, 0.0, 0.0, 0.0)
    assert c.arm(0.1, 0.1, vs(UPSIDE_DOWN)).accepted
    run(c, 0.1, 2.0, vs(UPSIDE_DOWN, v=(0, 0, 5.0)), imu=(0.0, 0.0, 9.81))
    assert not c.armed
    c.params.set("FD_ACT", 0)
    c.on_imu(3.0, 0.0, 0.0, 0.0)
    assert c.arm(3.0, 3.0, vs(UPSIDE_DOWN)).accepted
    run(c, 3.0, 6.0, vs(UPSIDE_DOWN), imu=(0.0, 0.0, 9.81))
    assert c.armed
    kinds = [t.split(" detected")[0] for _, t in c.pop_events() if " detected" in t]
    assert kinds == ["flip", "flip", "crash"]  # each said once per flight


def test_free_fall_while_flying_disarms(c):
    hold_at(c)
    t = run(c, 30.0, 33.0, vs(z=-3.0, v=(0, 0, 4.0)), imu=(0.0, 0.0, 0.0))
    assert not c.armed and t == pytest.approx(31.0, abs=0.02)
    assert any(t.startswith("free fall detected") for _, t in c.pop_events())


def test_lying_upside_down_is_a_crash_then_no_arming_nor_takeoff(c):
    """Issue 26 row 3: after a motor failure the vehicle lay upside down in HOLD, armed; disarm was
    DENIED 'in flight' and a take-off was ACCEPTED."""
    c.params.set("FD_ACT", 0)  # told only: the vehicle stays armed, but a plain disarm is allowed
    hold_at(c)
    run(c, 30.0, 33.0, vs(UPSIDE_DOWN))
    assert c.armed and c.crash_detector.crashed
    assert any(t.startswith("crash detected: still at 180 deg tilt for 1 s") for _, t in c.pop_events())
    d = c.disarm(33.0, vs(UPSIDE_DOWN))
    assert d.accepted, d.reason
    assert c.arm(40.0, 40.0, vs(UPSIDE_DOWN)).accepted  # FD_ACT 0: no attitude pre-arm check either
    assert c.disarm(40.0, vs(UPSIDE_DOWN)).accepted
    c.params.set("FD_ACT", 1)
    d = c.arm(40.0, 40.0, vs(UPSIDE_DOWN))
    assert d.outcome is Outcome.DENIED and "arming denied: vehicle tilted 180 deg" in d.reason
    assert c.arm(40.0, 40.0, vs(UPSIDE_DOWN), force=True).accepted
    d = c.takeoff(40.1, vs(UPSIDE_DOWN), 3.0)
    assert d.outcome is Outcome.DENIED and "takeoff denied: vehicle tilted 180 deg" in d.reason


def test_a_crash_disarms_a_flight_begun_in_the_air(c):
    """FD_ACT 1: the flip of a flight armed in the air is only told; lying still upside down after
    it (fallen onto the ground) is a crash, which disarms."""
    c.on_imu(0.0, 0.0, 0.0, 0.0)
    assert c.arm(0.1, 0.1, vs(UPSIDE_DOWN)).accepted
    run(c, 0.1, 1.0, vs(UPSIDE_DOWN, v=(0, 0, 5.0)), imu=(0.0, 0.0, 9.81))
    assert c.armed
    run(c, 1.0, 3.0, vs(UPSIDE_DOWN), imu=(0.0, 0.0, 9.81))  # on the ground, still
    assert not c.armed
    texts = [t for _, t in c.pop_events()]
    assert any(t.startswith("crash detected") and t.endswith("disarming") for t in texts), texts
    assert "failsafe: disarmed (crash)" in texts


def test_arming_upright_on_the_ground_is_unaffected(c):
    assert c.arm(0.1, 0.1, vs(tilted(math.radians(10)))).accepted
    assert c.takeoff(0.2, vs(tilted(math.radians(10))), 2.0).accepted
