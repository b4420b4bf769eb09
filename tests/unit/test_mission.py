"""The commander's mission (autopilot.vehicle.mission): validation, the implicit climb from the
ground, items reached in order with their hold times, speed items, landing and RTL items, the
end in Hold, set current and clear, on a fake clock."""

import math

import numpy as np
import pytest

from autopilot.laws.types import VehicleState
from autopilot.mavlink import modes
from autopilot.param_table import make_param_store
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.decisions import FlightState, LandedState, Mode, Outcome
from autopilot.vehicle.mission import ItemKind, MissionItem
from sitl_common import px4

NAN = math.nan


def vs(p=(0.0, 0.0, 0.0)):
    return VehicleState(0.0, np.array(p, dtype=float), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))


@pytest.fixture
def c():
    c = Commander(make_param_store({"MIS_TAKEOFF_ALT": 2.0}), 0.004, 488.0)
    c.set_sim_link(True)
    c.update(0.0, 0.0, vs())
    c.pop_events()
    return c


def end_of(c):
    return c.trajectory.sample(c.trajectory.t_end_s).position_ned_m


def arrive(c, now):
    """The vehicle at the current leg's end after its time: the next control step."""
    p = end_of(c)
    now = max(now, c.trajectory.t_end_s) + 0.01
    c.update(now, now, vs(p))
    return now, p


def test_a_mission_from_the_ground_climbs_flies_its_items_in_order_and_lands(c):
    items = [
        MissionItem(ItemKind.WAYPOINT, (5.0, 0.0, -3.0), hold_s=2.0),
        MissionItem(ItemKind.SPEED, speed_type=1.0, speed_m_s=2.0),
        MissionItem(ItemKind.WAYPOINT, (5.0, 5.0, NAN)),  # NaN altitude: the previous item's
        MissionItem(ItemKind.LAND, (1.0, 1.0, NAN)),
    ]
    assert c.set_mission(items).accepted
    d = c.set_mode(0.1, 0.1, vs(), Mode.MISSION)
    assert d.outcome is Outcome.DENIED and "arm first" in d.reason
    assert c.arm(0.1, 0.1, vs()).accepted
    assert c.set_mode(0.2, 0.2, vs(), Mode.MISSION).accepted
    assert c.state is FlightState.MISSION and modes.custom_mode(c) == px4.MISSION_MODE
    np.testing.assert_allclose(end_of(c), [0, 0, -2.0])  # MIS_TAKEOFF_ALT first: no TAKEOFF item
    assert c.landed_state is LandedState.TAKEOFF
    now, _ = arrive(c, 0.2)
    np.testing.assert_allclose(end_of(c), [5, 0, -3])
    c.modes.mission.events.clear()
    now, _ = arrive(c, now)
    assert c.modes.mission.events == [("reached", 0)] and c.modes.mission.current == 0
    c.update(now + 1.9, now + 1.9, vs((5, 0, -3)))  # the hold: 2 s
    assert c.modes.mission.current == 0
    c.update(now + 2.1, now + 2.1, vs((5, 0, -3)))
    # the speed item is done at once, then the leg to (5, 5) at its altitude and 2 m/s
    assert c.modes.mission.current == 2 and ("reached", 1) in c.modes.mission.events
    np.testing.assert_allclose(end_of(c), [5, 5, -3])
    assert max(np.linalg.norm(c.trajectory.velocity_ned_m_s[:, :2], axis=1)) == pytest.approx(2.0)
    now, _ = arrive(c, now + 2.1)
    np.testing.assert_allclose(end_of(c), [1, 1, -3])  # the land point, at this altitude
    now, _ = arrive(c, now)
    assert c.landed_state is LandedState.LANDING and c.state is FlightState.MISSION
    land = c.trajectory
    np.testing.assert_allclose(land.sample(land.t_end_s).position_ned_m, [1, 1, 1.0])
    assert [e for e in c.modes.mission.events if e[0] == "reached"] == [("reached", k) for k in range(4)]
    for _ in range(10):
        now += 1.0
        c.update(now, now, vs((1.0, 1.0, 0.0)))
    assert c.state is FlightState.DISARMED


def test_an_rtl_item_hands_over_to_return_and_the_end_of_a_mission_is_hold(c):
    assert c.arm(0.1, 0.1, vs()).accepted
    assert c.takeoff(0.2, vs(), 2.5).accepted
    c.update(30.0, 30.0, vs((0, 0, -2.5)))
    assert c.set_mission([MissionItem(ItemKind.TAKEOFF, (NAN, NAN, -4.0)), MissionItem(ItemKind.RTL)]).accepted
    assert c.start_mission(31.0, vs((0, 0, -2.5))).accepted
    np.testing.assert_allclose(end_of(c), [0, 0, -4])
    arrive(c, 31.0)
    assert c.state is FlightState.RTL and c.modes.mission.current == 2
    # a mission without an end item: Hold at its last point
    assert c.hold(40.0, vs((0, 0, -4))).accepted
    assert c.set_mission([MissionItem(ItemKind.LOITER_TIME, (2.0, 0.0, -4.0), hold_s=1.0)]).accepted
    assert c.start_mission(41.0, vs((0, 0, -4))).accepted
    now, _ = arrive(c, 41.0)
    c.update(now + 1.5, now + 1.5, vs((2, 0, -4)))
    assert c.state is FlightState.HOLD
    np.testing.assert_allclose(c.trajectory.sample(now + 2).position_ned_m, [2, 0, -4])


def test_bad_missions_are_refused_whole_with_the_item_and_the_reason(c):
    good = [MissionItem(ItemKind.WAYPOINT, (1.0, 0.0, -3.0))]
    assert c.set_mission(good).accepted
    for items, why in [
        ([MissionItem(ItemKind.WAYPOINT, (1.0, 0.0, -0.2))], "item 0 (waypoint) denied: 0.2 m above home"),
        (good + [MissionItem(ItemKind.WAYPOINT, (20000.0, 0.0, -3.0))], "item 1 (waypoint) denied: more than"),
        ([MissionItem(ItemKind.LOITER_TIME, (1.0, 0.0, -3.0), hold_s=-1.0)], "hold time -1 s"),
    ]:
        d = c.set_mission(items)
        assert d.outcome is Outcome.DENIED and why in d.reason, d.reason
    assert c.modes.mission.items == good  # unchanged
    assert c.start_mission(1.0, vs()).outcome is Outcome.DENIED
    assert c.set_mission_current(1.0, vs(), 3).outcome is Outcome.DENIED
    assert c.set_mission([]).accepted
    assert "no mission" in c.start_mission(1.0, vs()).reason


def test_set_current_restarts_there_and_clear_holds(c):
    assert c.arm(0.1, 0.1, vs()).accepted
    assert c.takeoff(0.2, vs(), 2.5).accepted
    c.update(30.0, 30.0, vs((0, 0, -2.5)))
    items = [MissionItem(ItemKind.WAYPOINT, (k * 3.0, 0.0, -3.0)) for k in range(1, 4)]
    assert c.set_mission(items).accepted
    assert c.start_mission(31.0, vs((0, 0, -2.5))).accepted
    assert c.set_mission([]).outcome is Outcome.DENIED  # not while flying it
    assert c.set_mission_current(32.0, vs((1, 0, -3)), 2).accepted
    np.testing.assert_allclose(end_of(c), [9, 0, -3])
    np.testing.assert_allclose(c.trajectory.sample(32.0).position_ned_m, [1, 0, -3])  # from the vehicle
    assert c.clear_mission(33.0).accepted
    assert c.state is FlightState.HOLD and c.modes.mission.items == []
