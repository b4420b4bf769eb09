"""Geofence and rally points: the pure checks, and their enforcement flown in this process (the
real autopilot and simulator session joined by the in-memory HIL, as test_navigation_flight.py).

Criteria: point-in-polygon and circle membership (inclusion: inside any; exclusion: outside all),
GF_MAX_HOR_DIST / GF_MAX_VER_DIST; a malformed polygon run is refused naming the item. In flight,
a go-to out of a 10 m inclusion square breaches it: one CRITICAL text, the GF_ACTION (hold: the
vehicle stops within 2 m of the edge; land: it lands; return: it heads for the nearest safe
point), the breach kept in ``fence_breaches``; RTL goes to a rally point nearer than home and
lands within 0.3 m of it.
"""

import math

import numpy as np
import pytest
from test_navigation_flight import Flight

from autopilot.vehicle import geofence as gf
from autopilot.vehicle.decisions import FlightState, Level

pytestmark = pytest.mark.unit


def square(half, inclusion=True):
    return [gf.FenceItem("polygon", inclusion, n, e, vertex_count=4) for n, e in
            [(-half, -half), (half, -half), (half, half), (-half, half)]]  # fmt: skip


def test_membership_and_limits():
    areas = gf.build_fence(square(10.0) + [gf.FenceItem("circle", False, 5.0, 5.0, radius_m=2.0)])
    home = np.zeros(3)
    assert gf.breach(areas, (0, 0, -3), home, 0, 0) is None
    assert gf.breach(areas, (11, 0, -3), home, 0, 0) == "outside the inclusion areas"
    assert gf.breach(areas, (5.5, 5.5, -3), home, 0, 0) == "inside an exclusion area"
    assert "GF_MAX_HOR_DIST" in gf.breach([], (30, 40, -3), home, 49.0, 0)
    assert "GF_MAX_VER_DIST" in gf.breach([], (0, 0, -31), home, 0, 30.0)
    zero = gf.build_fence(square(10.0) + [gf.FenceItem("circle", True, 0.0, 0.0, radius_m=0.0)])
    assert gf.breach(zero, (1, 1, -3), home, 0, 0) is None  # MAVSDK's empty circle: the square still includes
    with pytest.raises(gf.FenceError, match="fence item 0: polygon of 4"):
        gf.build_fence(square(10.0)[:3])
    with pytest.raises(gf.FenceError, match="fence item 4"):
        gf.build_fence(square(10.0) + [gf.FenceItem("polygon", True, 0, 0, vertex_count=2)])
    assert np.allclose(gf.nearest_safe_point((9, 0, -3), home, [np.array([10.0, 1.0, -2.0])]), (10, 1, -2))


def airborne(controller="pid", **params):
    f = Flight(controller)
    c, ap = f.ap.commander, f.ap
    for k, v in params.items():
        ap.params.set(k, v)
    assert c.arm(ap.now_s, ap.now_s, ap.state).accepted
    assert c.takeoff(ap.now_s, ap.state, 3.0).accepted
    f.run(4.0)
    c.pop_events()
    return f, c, ap


@pytest.mark.parametrize("action", [gf.ACTION_HOLD, gf.ACTION_LAND, gf.ACTION_RTL])
def test_breach_acts_once_with_a_text(action):
    f, c, ap = airborne(GF_ACTION=action)
    assert c.set_fence(square(10.0)).accepted
    assert c.reposition(ap.now_s, ap.state, (25.0, 0.0, -3.0)).accepted
    path = f.run(12.0, until=lambda: bool(c.fence_breaches) and c.state is not FlightState.HOLD or False)
    texts = [(lvl, t) for lvl, t in c.pop_events() if "geofence" in t]
    assert len(c.fence_breaches) == 1 and "outside the inclusion areas" in c.fence_breaches[0][1]
    assert texts[0][0] is Level.CRITICAL and "geofence breached" in texts[0][1]
    if action == gf.ACTION_HOLD:
        f.run(3.0)
        assert c.state is FlightState.HOLD and ap.state.position_ned_m[0] < 12.0
    elif action == gf.ACTION_LAND:
        assert c.state is FlightState.LAND
    else:
        assert c.state is FlightState.RTL
    assert np.max(path[:, 0]) < 12.0  # stopped near the edge, not at the go-to's 25 m
    assert c.fence_status == (True, action != gf.ACTION_HOLD)  # SYS_STATUS: held back inside, re-armed


def test_rtl_goes_to_a_nearer_rally_point():
    f, c, ap = airborne()
    assert c.set_rally([(12.0, 3.0, -5.0)]).accepted
    assert c.reposition(ap.now_s, ap.state, (10.0, 0.0, -3.0)).accepted
    f.run(8.0)
    assert c.rtl(ap.now_s, ap.state).accepted
    assert any("rally point" in t for _, t in c.pop_events())
    f.run(40.0, until=lambda: not c.armed)
    assert c.state is FlightState.DISARMED
    assert math.hypot(ap.state.position_ned_m[0] - 12.0, ap.state.position_ned_m[1] - 3.0) < 0.3


def test_arming_outside_the_fence_is_denied():
    f = Flight("pid")
    c, ap = f.ap.commander, f.ap
    assert c.set_fence([gf.FenceItem("circle", False, 0.0, 0.0, radius_m=3.0)]).accepted  # home excluded
    d = c.arm(ap.now_s, ap.now_s, ap.state)
    assert not d.accepted and "inside an exclusion area of the geofence" in d.reason
    ap.params.set("GF_ACTION", gf.ACTION_NONE)
    assert c.arm(ap.now_s, ap.now_s, ap.state).accepted
