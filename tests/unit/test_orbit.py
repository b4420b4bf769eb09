"""Orbit mode (DO_ORBIT) flown in this process by every controller (the real autopilot and
simulator session joined by the in-memory HIL, as test_navigation_flight.py), and its refusals.

Criteria: after the approach, over the last 10 s of a 5 m / 2 m/s clockwise orbit around a
centre 8 m north-east, the radius stays within 0.3 m of 5 m (the paper's law, which has no
acceleration feed-forward, within 0.6 m: its radial offset e(r + e) = u^2 / (k_v k_p), see
docs/reproduction.md, case 1 without the tether), the speed within 0.3 m/s of 2 m/s, the turn is clockwise, the
height within 0.3 m and the nose within 0.2 rad of the centre; changed while orbiting to r = -3 m
(counter-clockwise) it turns the other way on the new radius. A renewed circle chunk keeps the
path continuous (phase and speed)."""

import math

import numpy as np
import pytest
from test_navigation_flight import Flight

from autopilot.vehicle import orbit
from autopilot.vehicle.decisions import FlightState
from sitl_common.rotation import yaw_of

pytestmark = pytest.mark.unit
CENTRE = (8.0, 8.0, -4.0)
RADIUS_TOL = {"paper": 0.6, "paper-adaptive": 0.3, "lee": 0.3, "pid": 0.3}


def record(f, seconds):
    out = []
    t_end = f.ap.now_s + seconds
    while f.ap.now_s < t_end:
        st = f.step()
        out.append((*st.position_ned_m, *st.velocity_ned_m_s, yaw_of(st.q_wxyz)))
    return np.array(out)


def judge(rec, radius, centre=CENTRE):
    d = rec[:, :2] - np.array(centre[:2])
    r = np.hypot(d[:, 0], d[:, 1])
    speed = np.hypot(rec[:, 3], rec[:, 4])
    turn = np.sign(d[:, 0] * rec[:, 4] - d[:, 1] * rec[:, 3])  # + clockwise seen from above (north -> east)
    nose_err = np.abs(np.angle(np.exp(1j * (rec[:, 6] - np.arctan2(-d[:, 1], -d[:, 0])))))
    return (
        np.max(np.abs(r - abs(radius))),
        np.max(np.abs(speed - 2.0)),
        turn,
        np.max(np.abs(rec[:, 2] - centre[2])),
        np.max(nose_err),
    )


@pytest.mark.parametrize("controller", ["paper", "paper-adaptive", "lee", "pid"])
def test_each_controller_orbits_and_changes_while_orbiting(controller):
    f = Flight(controller)
    c, ap = f.ap.commander, f.ap
    assert c.arm(ap.now_s, ap.now_s, ap.state).accepted
    assert c.takeoff(ap.now_s, ap.state, 3.0).accepted
    f.run(4.0)
    assert c.orbit(ap.now_s, ap.state, CENTRE, 5.0, 2.0, 0).accepted and c.state is FlightState.ORBIT
    record(f, 20.0)  # approach and a first loop
    dr, dv, turn, dz, nose = judge(record(f, 10.0), 5.0)
    assert dr < RADIUS_TOL[controller] and dv < 0.3 and np.all(turn > 0) and dz < 0.3 and nose < 0.2, (dr, dv, dz, nose)
    assert c.orbit(ap.now_s, ap.state, (math.nan,) * 3, -3.0, None, None).accepted  # change: keep centre, speed
    assert c.orbit_status.radius_m == -3.0 and c.orbit_status.speed_m_s == 2.0
    record(f, 12.0)
    dr, dv, turn, dz, nose = judge(record(f, 6.0), 3.0)
    assert dr < RADIUS_TOL[controller] and np.all(turn < 0) and dz < 0.3, (dr, dz)


def test_refusals_and_limits():
    f = Flight("lee")
    c, ap = f.ap.commander, f.ap
    d = c.orbit(ap.now_s, ap.state, CENTRE, 5.0, 2.0, 0)
    assert not d.accepted and "disarmed" in d.reason
    assert c.arm(ap.now_s, ap.now_s, ap.state).accepted
    assert "take off first" in c.orbit(ap.now_s, ap.state, CENTRE, 5.0, 2.0, 0).reason
    assert c.takeoff(ap.now_s, ap.state, 3.0).accepted
    f.run(3.0)
    for args, words in [
        ((CENTRE, 0.5, 2.0, 0), "|r| must be"),
        ((CENTRE, 2000.0, 2.0, 0), "|r| must be"),
        ((CENTRE, 5.0, 99.0, 0), "MPC_XY_VEL_MAX"),
        ((CENTRE, 5.0, 2.0, 7), "yaw behaviour"),
        (((8.0, 8.0, 3.0), 5.0, 2.0, 0), "above home"),
        (((20_000.0, 0.0, -4.0), 5.0, 2.0, 0), "from home"),
        (((math.inf, 0.0, -4.0), 5.0, 2.0, 0), "not a point"),
    ]:
        d = c.orbit(ap.now_s, ap.state, *args)
        assert not d.accepted and words in d.reason, (args, d)
        assert c.state is FlightState.HOLD
    c.pop_events()
    assert c.orbit(ap.now_s, ap.state, CENTRE, 2.0, 5.0, None).accepted  # 5 m/s on 2 m: 12.5 m/s^2
    assert c.orbit_status.speed_m_s == pytest.approx(math.sqrt(3.0 * 2.0))  # MPC_ACC_HOR 3 m/s^2
    assert any("lowered" in text for _, text in c.pop_events())
    assert c.orbit(ap.now_s, ap.state, CENTRE, 4.0, -2.0, None).accepted  # negative speed: reversed
    assert c.orbit_status.radius_m == -4.0 and c.orbit_status.speed_m_s == 2.0


def test_renewed_chunk_is_continuous():
    spec = orbit.OrbitSpec(np.array(CENTRE), 5.0, 2.0, 0, 0.0)
    first = orbit.Trajectory.from_arrays(*orbit.circle_samples(spec, 0.0, 0.3, 0.0, orbit.CHUNK_S))
    t = orbit.CHUNK_S - orbit.RENEW_BEFORE_S
    ref = first.sample(t)
    theta = orbit.phase_of(spec, ref.position_ned_m)
    nxt = orbit.Trajectory.from_arrays(
        *orbit.circle_samples(spec, t, theta, float(np.hypot(*ref.velocity_ned_m_s[:2])), 5.0)
    )
    a, b = first.sample(t + 1.0), nxt.sample(t + 1.0)
    assert np.allclose(a.position_ned_m, b.position_ned_m, atol=1e-3)
    assert np.allclose(a.velocity_ned_m_s, b.velocity_ned_m_s, atol=1e-3)
