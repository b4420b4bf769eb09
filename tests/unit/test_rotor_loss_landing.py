"""Issue 20 on the real autopilot in process (FlightRig: the commander, the land detector, the
simulator session, no sockets): take off to 5 m, lose a motor (announced through the autopilot's
hook or unannounced), hold, then `land`: touch down within 1.5 m of the point below at < 1 m/s."""

import math

import numpy as np
import pytest
from flight_rig import FlightRig

from sitl_common import failures as F

PHYSICS = {"SIM_ROT_DAMP_Z": 0.01707, "SIM_ROTOR_J": 8.0e-5, "SIM_MOTOR_TAU": 0.03}


def lose_and_land(motor: int, announced: bool, hold_s: float = 8.0):
    rig = FlightRig("paper")
    for name, value in PHYSICS.items():
        rig.session.set_param(name, value)
    rig.take_off(5.0, settle_s=2.0)
    hover = rig.position()
    if announced:
        assert rig.session.inject_failure(F.UNIT_MOTOR, F.TYPE_OFF, motor).accepted
        rig.ap.announce_failure(F.UNIT_MOTOR, F.TYPE_OFF, motor)  # what the relay does on ACCEPTED
    else:
        rig.session.set_param("SIM_ENGINE_FAIL", 1 << (motor - 1))
        rig.session.set_param("SIM_ENGINE_MUL", 0.0)
    t_fail = rig.now
    lowest = [0.0]

    def watch(r):
        lowest[0] = max(lowest[0], r.session.plant.state.position_ned_m[2] - hover[2])
        return False

    rig.run(hold_s, until=watch)
    held = rig.position()
    d = rig.cmd.land(rig.now, rig.state)
    assert d.accepted, d.reason
    touch = {}

    def landed(r):
        s = r.session.plant.state
        if not touch and s.on_ground:
            touch["v"] = prev["v"]
            touch["x"] = s.position_ned_m.copy()
        prev["v"] = s.velocity_ned_m_s.copy()
        return not r.cmd.armed

    prev = {"v": np.zeros(3)}
    rig.run(40.0, until=landed)
    return rig, t_fail, hover, held, lowest[0], touch


@pytest.mark.parametrize("motor,announced", [(2, True), (3, False)])
def test_lose_a_motor_hold_then_land(motor, announced):
    rig, t_fail, hover, held, altitude_loss, touch = lose_and_land(motor, announced)
    ft = rig.ap.stack.fault_tolerance
    assert ft.lost_motor == motor and ft.announced == announced
    assert ft.detected_at_s - t_fail <= 0.3
    assert f"motor {motor} lost: fault-tolerant flight" in rig.texts()
    assert rig.ap.motor_lost == motor
    assert altitude_loss < 2.0
    assert math.hypot(*(held - hover)[:2]) < 1.0
    assert touch, "never touched down"
    assert touch["v"][2] < 1.0  # vertical speed at contact [m/s]
    assert math.hypot(*(touch["x"] - held)[:2]) < 1.5
    assert not rig.cmd.armed  # the land detector saw it land


def test_on_the_default_simulator_a_motor_lost_after_the_circle_is_flown_and_landed():
    """sitl-sim's defaults (no yaw damping, no rotor inertia, no motor lag): take-off to 3 m, the
    4 s of `sitl-gcs circle`, hold, motor 1 off (announced), `land`. The gain built for the rotors'
    gyroscopic coupling alone flipped it within 1 s (tilt 146 deg, disarmed); the robust one keeps
    it upright (measured 12 deg) while the spin grows without damping, and it lands."""
    from gcs_tools.circle_path import circle_path

    rig = FlightRig("paper")
    rig.take_off(3.0, settle_s=1.0)
    here = rig.position()
    path = circle_path(2.0, 1.0, here, 4.0, 0.005, start_ned_m=here)
    rig.fly_upload(path.t_s, path.position_ned_m, path.velocity_ned_m_s, path.acceleration_ned_m_s2, path.yaw_rad)
    rig.run(path.t_s[-1] + 0.1, until=lambda r: r.cmd.state.value == "hold")
    rig.run(2.0)
    hold = rig.position()
    assert rig.session.inject_failure(F.UNIT_MOTOR, F.TYPE_OFF, 1).accepted
    rig.ap.announce_failure(F.UNIT_MOTOR, F.TYPE_OFF, 1)
    rig.max_tilt_rad = 0.0
    rig.run(4.0, until=lambda r: not r.cmd.armed)
    assert rig.cmd.armed, rig.texts()[-3:]
    assert math.degrees(rig.max_tilt_rad) < 30.0
    assert math.hypot(*(rig.position() - hold)[:2]) < 1.0
    assert rig.cmd.land(rig.now, rig.state).accepted
    rig.run(40.0, until=lambda r: not r.cmd.armed)
    assert "landed: disarmed" in rig.texts(), rig.texts()[-3:]
    assert not [t for t in rig.texts() if t.startswith("flip detected")]
