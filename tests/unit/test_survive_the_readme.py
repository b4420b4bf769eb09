"""Issue 26 rows 1-3 in process (the real autopilot core and simulator session, a ground plane,
simulated time only; tests/unit/flight_rig.py): the hand-flown commands (docs/hand-run.md, once the README's) with every
controller, and a motor failure in flight.

- ``takeoff 3``, ``circle --radius 2 --omega 1`` (the tool's path: a ramp-in from the vehicle,
  centred on it) then a landing from 2 m/s mid-circle (what docs/examples/fly_circle.py does with
  NAV_LAND): every controller stays upright (tilt below FD_FAIL_TILT, no failure-detector text),
  lands and disarms. Lee on the old step start (the path without the ramp-in): within its
  set-point limits it no longer flips.
- ``failure motor off -n 1`` at 3 m: the vehicle flips; the failure detector disarms it and says
  why; it may not arm (nor take off) lying tilted.
"""

import math

import numpy as np
import pytest
from flight_rig import FlightRig

from autopilot.vehicle.decisions import FlightState, Outcome
from gcs_tools.circle_path import circle_path
from sitl_common.failures import TYPE_OFF, UNIT_MOTOR

pytestmark = pytest.mark.unit
FD_FAIL_TILT = math.radians(60.0)


def circle_then_land(controller: str, ramp: bool = True, params=None) -> FlightRig:
    r = FlightRig(controller, params)
    r.take_off(3.0)
    here = r.position()
    path = circle_path(2.0, 1.0, here, 4 * math.pi, 0.005, start_ned_m=here if ramp else None)
    r.fly_upload(path.t_s, path.position_ned_m, path.velocity_ned_m_s, path.acceleration_ned_m_s2, path.yaw_rad)
    r.run(path.circle_start_s + 5.0)  # on the circle at speed
    assert r.cmd.state is FlightState.OFFBOARD, r.texts()[-3:]
    speed = float(np.linalg.norm(r.state.velocity_ned_m_s))
    assert speed > 1.8  # r w = 2 m/s
    assert r.cmd.land(r.now, r.state).accepted
    r.run(20.0, until=lambda rig: not rig.cmd.armed)
    return r


@pytest.mark.parametrize("controller", ["paper", "paper-adaptive", "lee", "pid"])
def test_every_controller_flies_the_readme_circle_and_lands_from_speed(controller):
    r = circle_then_land(controller)
    assert not [t for t in r.texts() if "detected" in t], r.texts()
    assert r.max_tilt_rad < FD_FAIL_TILT, math.degrees(r.max_tilt_rad)
    assert r.cmd.state is FlightState.DISARMED and "landed: disarmed" in r.texts()
    assert r.state.R[2, 2] > 0.99  # on its feet


def test_lee_on_the_step_start_no_longer_flips():
    """The circle centred on the vehicle without the ramp-in: a 2 m step at 2 m/s (row 1)."""
    r = circle_then_land("lee", ramp=False)
    assert not [t for t in r.texts() if "detected" in t], r.texts()
    assert r.max_tilt_rad < FD_FAIL_TILT
    assert r.cmd.state is FlightState.DISARMED and "landed: disarmed" in r.texts()


def test_a_motor_off_in_flight_is_detected_disarmed_and_the_vehicle_may_not_fly_again():
    r = FlightRig("paper")
    r.take_off(3.0)
    assert r.session.inject_failure(UNIT_MOTOR, TYPE_OFF, 1).accepted
    r.run(10.0, until=lambda rig: not rig.cmd.armed)
    assert not r.cmd.armed
    texts = r.texts()
    assert any(t.startswith("flip detected") and t.endswith("disarming") for t in texts), texts
    assert "failsafe: disarmed (flip)" in texts
    r.run(3.0)  # fallen, lying there
    d = r.cmd.arm(r.now, r.now, r.state)
    if r.state.R[2, 2] < math.cos(FD_FAIL_TILT):  # lying on its side or upside down
        assert d.outcome is Outcome.DENIED and "vehicle tilted" in d.reason
        assert r.cmd.arm(r.now, r.now, r.state, force=True).accepted
        d = r.cmd.takeoff(r.now, r.state, 3.0)
        assert d.outcome is Outcome.DENIED and "takeoff denied: vehicle tilted" in d.reason
    else:  # it came to rest on its feet: arming is allowed
        assert d.accepted


def test_lee_as_published_flips_landing_from_speed():
    """What the limits prevent (row 2 as reported): Lee 2010 unlimited tumbles on the landing from
    2 m/s (its velocity error alone asks for ~50 deg of tilt, and the attitude loop overshoots); the
    failure detector then disarms it (the flight began on the ground)."""
    r = circle_then_land("lee", params={"LEE_LIMITS": 0})
    assert any(t.startswith("flip detected") for t in r.texts()), r.texts()
    assert "failsafe: disarmed (flip)" in r.texts()
