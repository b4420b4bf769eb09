"""Each flight mode alone (autopilot.vehicle.modes), without the commander: a ModeContext built
here, the mode's plan / activate / update, and what it asks for (a Switch)."""

import math

import numpy as np
import pytest

from autopilot.laws.types import VehicleState
from autopilot.vehicle import land_detector, navigation
from autopilot.vehicle.decisions import FlightState, LandedState, Level, Outcome
from autopilot.vehicle.land_detector import LandDetector
from autopilot.vehicle.manual import StickInput
from autopilot.vehicle.mission import ItemKind, MissionItem
from autopilot.vehicle.modes import PARAMS, ModeContext, build_modes, position
from autopilot.vehicle.modes import land as land_mode
from autopilot.vehicle.modes import takeoff as takeoff_mode
from autopilot.vehicle.modes.goto import GotoMode
from autopilot.vehicle.modes.hold import HoldMode
from autopilot.vehicle.modes.land import LandMode
from autopilot.vehicle.modes.mission import MissionMode
from autopilot.vehicle.modes.offboard import OffboardMode
from autopilot.vehicle.modes.orbit import OrbitMode
from autopilot.vehicle.modes.position import PositionMode
from autopilot.vehicle.modes.rtl import RtlMode
from autopilot.vehicle.modes.takeoff import TakeoffMode
from autopilot.vehicle.offboard import OffboardInput
from autopilot.vehicle.orbit import CHUNK_S, RENEW_BEFORE_S
from sitl_common.params import ParamStore

pytestmark = pytest.mark.unit


def vs(p=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0), t=0.0):
    return VehicleState(t, np.array(p, dtype=float), np.array(v, dtype=float), np.array([1.0, 0, 0, 0]), np.zeros(3))


class World:
    """The pieces a context is made of, kept between calls (the navigator's speeds, the events)."""

    def __init__(self):
        self.params = ParamStore(PARAMS + position.PARAMS + navigation.PARAMS + land_detector.PARAMS)
        self.navigator = navigation.Navigator(self.params, takeoff_mode.NAV_ACC_RAD)
        self.land_detector = LandDetector(self.params)
        self.events: list[tuple[Level, str]] = []

    def ctx(self, t_s, vehicle, wall_s=None, state_ok=True, home=(0.0, 0.0, 0.0), on_ground=True):
        return ModeContext(
            t_s, t_s if wall_s is None else wall_s, vehicle, self.params, np.array(home, dtype=float), on_ground,
            state_ok, self.navigator, self.land_detector, lambda level, text: self.events.append((level, text)),
        )  # fmt: skip

    def texts(self):
        return [t for _, t in self.events]


@pytest.fixture
def w():
    return World()


def test_registry_has_one_instance_per_mode_and_unique_names():
    made = build_modes(OffboardInput(), StickInput())
    assert set(made) == {"takeoff", "land", "hold", "goto", "offboard", "position", "rtl", "mission", "orbit"}
    assert all(m.name == k for k, m in made.items())
    assert made["goto"].state is made["hold"].state is FlightState.HOLD


def test_each_mode_says_from_which_states_it_may_start():
    made = build_modes(OffboardInput(), StickInput())
    air, ground, off = FlightState.HOLD, FlightState.ARMED, FlightState.DISARMED
    assert made["takeoff"].refusal(ground) is None and made["takeoff"].refusal(air).reason == (
        "takeoff denied: already flying (hold)"
    )
    for name in ("goto", "rtl", "orbit", "position"):
        assert made[name].refusal(air) is None
        assert made[name].refusal(ground).outcome is Outcome.DENIED and made[name].refusal(off) is not None
    assert made["mission"].refusal(ground).reason == "mission denied: no mission uploaded"


def test_takeoff_plan_checks_the_altitude_and_changes_nothing_when_refused(w):
    m = TakeoffMode()
    ctx = w.ctx(1.0, vs())
    assert m.plan(ctx, 0.0, 488.0).outcome is Outcome.DENIED
    assert m.plan(ctx, 150.0, 0.0).outcome is Outcome.DENIED
    assert m.target_ned_m is None
    assert m.plan(w.ctx(1.0, vs((0, 0, -5.0))), 3.0, 488.0).reason == "takeoff denied: already above 3 m"
    assert m.plan(ctx, 490.5, 488.0).accepted  # AMSL: 2.5 m above the origin
    assert m.target_ned_m[2] == pytest.approx(-2.5)
    assert m.plan(ctx, None, 488.0).accepted  # MIS_TAKEOFF_ALT
    assert m.target_ned_m[2] == pytest.approx(-2.5)


def test_takeoff_climbs_then_asks_for_hold_at_the_target(w):
    m = TakeoffMode()
    assert m.plan(w.ctx(1.0, vs()), 3.0, 0.0).accepted
    assert m.activate(w.ctx(1.0, vs())) is None
    assert w.texts() == ["takeoff to 3.0 m"] and m.landed_state is LandedState.TAKEOFF
    end = m.trajectory.t_end_s
    assert end == pytest.approx(1.0 + 3.0 / 1.5)  # NAV_TKO_SPEED
    assert m.update(w.ctx(end - 0.1, vs((0, 0, -3.0)))) is None  # the climb's time is not over
    assert m.update(w.ctx(end + 1.0, vs((0, 0, -2.0)))) is None  # 1 m short, within the grace
    sw = m.update(w.ctx(end + 0.1, vs((0, 0, -2.9))))
    assert sw.to is FlightState.HOLD and sw.text == "takeoff complete: holding"
    np.testing.assert_allclose(sw.position_ned_m, [0, 0, -3.0])
    late = m.update(w.ctx(end + takeoff_mode.TAKEOFF_GRACE_S + 0.1, vs((0, 0, -2.0))))
    assert late is not None and late.to is FlightState.HOLD


def test_land_descends_into_the_ground_and_disarms_only_when_landed(w):
    m = LandMode()
    m.activate(w.ctx(0.0, vs((0, 0, -2.0))))
    assert m.trajectory.sample(m.trajectory.t_end_s).position_ned_m[2] == pytest.approx(land_mode.LAND_BELOW_HOME_M)
    assert w.events == [] and m.landed_state is LandedState.LANDING  # who asked says why
    # on the ground, still, the reference pressing 1 m below it
    t_end = m.trajectory.t_end_s
    on_ground = vs((0, 0, 0.0))
    assert m.update(w.ctx(t_end + 0.1, on_ground, state_ok=False)) is None  # a frozen state never lands
    assert m.update(w.ctx(t_end + 0.1, on_ground)) is None  # still since now
    assert m.update(w.ctx(t_end + 0.6, on_ground)) is None  # not COM_DISARM_LAND yet
    sw = m.update(w.ctx(t_end + 1.2, on_ground))
    assert sw.to is FlightState.DISARMED and sw.text == "landed: disarmed"
    m.activate(w.ctx(20.0, vs((0, 0, -2.0))))  # a new landing starts its watch anew
    assert m.update(w.ctx(t_end + 20.0, vs((0, 0, 0.0), v=(0, 0, 0.5)))) is None  # moving: not still


def test_land_from_a_home_in_the_air_goes_far_down(w):
    m = LandMode()
    m.activate(w.ctx(0.0, vs((0, 0, -10.0)), on_ground=False, home=(0, 0, -10.0)))
    end = m.trajectory.sample(m.trajectory.t_end_s).position_ned_m[2]
    assert end == pytest.approx(-10.0 + land_mode.LAND_FROM_AIR_M)


def test_hold_holds_where_it_is_told_or_where_the_vehicle_is(w):
    m = HoldMode()
    m.at((1.0, 2.0, -3.0), 0.5)
    m.activate(w.ctx(2.0, vs((5, 5, -5))))
    ref = m.trajectory.sample(10.0)
    np.testing.assert_allclose(ref.position_ned_m, [1, 2, -3])
    assert ref.yaw_rad == pytest.approx(0.5) and m.update(w.ctx(3.0, vs())) is None
    m.at()
    m.activate(w.ctx(2.0, vs((5, 5, -5))))
    np.testing.assert_allclose(m.trajectory.sample(10.0).position_ned_m, [5, 5, -5])


def test_goto_checks_the_target_flies_the_leg_and_holds_its_end(w):
    m = GotoMode()
    v = vs((0, 0, -3.0))
    ctx = w.ctx(0.0, v)
    assert m.plan(ctx, (20_000.0, 0.0, -3.0)).outcome is Outcome.DENIED
    assert m.plan(ctx, (5.0, 0.0, 0.2)).outcome is Outcome.DENIED  # below 0.5 m above home
    assert m.plan(ctx, (5.0, 0.0, -3.0), speed_m_s=100.0).outcome is Outcome.DENIED
    assert m.plan(ctx, (5.0, math.nan, math.nan)).accepted  # NaN keeps the vehicle's
    m.activate(ctx)
    end = m.trajectory.t_end_s
    np.testing.assert_allclose(m.trajectory.sample(end).position_ned_m, [5, 0, -3], atol=1e-9)
    assert w.texts() == ["go to N 5.0 E 0.0 D -3.0 m, then hold"]
    assert m.going(w.ctx(end / 2, v)) and not m.going(w.ctx(end + 0.1, v))
    assert m.update(w.ctx(end + 0.1, vs((5, 0, -3)))) is None  # done: holds the end


def test_offboard_follows_the_upload_and_holds_at_its_last_sample(w):
    ob = OffboardInput()
    t = np.array([1000, 2000, 3000])
    pos = np.array([[0, 0, -2.0], [1, 0, -2.0], [2, 0, -2.0]])
    ob.upload_batch(t, pos, np.zeros((3, 3)), np.zeros((3, 3)), np.array([0.0, 0.0, 0.3]), 0.5, 300.0)
    m = OffboardMode(ob)
    m.activate(w.ctx(0.9, None))  # judged on the clock alone: no vehicle state needed
    assert m.trajectory is ob.upload and m.attitude_setpoint is None
    assert m.update(w.ctx(2.5, None)) is None
    sw = m.update(w.ctx(3.1, None))
    assert sw.to is FlightState.HOLD and sw.text == "offboard upload finished: holding"
    np.testing.assert_allclose(sw.position_ned_m, [2, 0, -2.0])
    assert sw.yaw_rad == pytest.approx(0.3) and ob.upload is None


def test_position_mode_sticks_move_the_setpoint_and_released_sticks_hold(w):
    sticks = StickInput()
    m = PositionMode(sticks)
    m.activate(w.ctx(0.0, vs((0, 0, -3.0)), wall_s=0.0))
    assert w.texts() == ["position mode"] and len(m.trajectory) == 1
    for k in range(1, 51):  # half forward stick for 1 s
        sticks.submit(500, 0, 500, 0, k * 0.02)
        m.update(w.ctx(k * 0.02, vs((0, 0, -3.0)), wall_s=k * 0.02))
    assert m.v_ned_m_s[0] > 0.5 and abs(m.v_ned_m_s[1]) < 1e-9  # north: the heading
    assert m.trajectory.sample(1.0).velocity_ned_m_s[0] > 0.5
    for k in range(51, 200):  # stale sticks count as centred: brake, then hold
        m.update(w.ctx(k * 0.02, vs((0, 0, -3.0)), wall_s=1.0 + k * 0.02))
    assert np.all(m.v_ned_m_s == 0.0) and len(m.trajectory) == 1


def test_position_mode_never_goes_below_a_home_on_the_ground(w):
    sticks = StickInput()
    m = PositionMode(sticks)
    m.activate(w.ctx(0.0, vs((0, 0, -0.2))))
    for k in range(1, 100):  # full down stick
        sticks.submit(0, 0, 0, 0, k * 0.02)
        m.update(w.ctx(k * 0.02, vs((0, 0, -0.2)), wall_s=k * 0.02))
    assert m.p_ned_m[2] == pytest.approx(0.0)


def test_rtl_flies_its_legs_then_lands_and_disarms(w):
    m = RtlMode()
    v = vs((20.0, 0.0, -3.0))
    assert m.plan(w.ctx(0.0, v), [np.array([-30.0, 0.0, -1.0])]).accepted  # the rally point is farther
    m.activate(w.ctx(0.0, v))
    assert w.texts() == ["return to launch: 20.0 m to home"] and m.landed_state is LandedState.IN_AIR
    t = 0.0
    for _ in range(10):  # each leg's end reached when its time is over
        end = m.trajectory.t_end_s
        p = m.trajectory.sample(end).position_ned_m
        t = end + 0.01
        m.update(w.ctx(t, vs(p)))
        if m.landing:
            break
    assert m.landing and w.texts()[-1] == "return to launch: landing"
    assert m.landed_state is LandedState.LANDING
    np.testing.assert_allclose(m.trajectory.sample(t).position_ned_m[:2], [0, 0], atol=1e-9)
    on_ground = vs((0, 0, 0.0))
    end = m.trajectory.t_end_s
    assert m.update(w.ctx(end + 0.1, on_ground)) is None
    assert m.update(w.ctx(end + 1.2, on_ground)).to is FlightState.DISARMED


def test_rtl_to_a_rally_point_says_so(w):
    m = RtlMode()
    v = vs((20.0, 0.0, -3.0))
    assert m.plan(w.ctx(0.0, v, home=(0, 0, -0.5)), [np.array([18.0, 0.0, -9.0])]).accepted
    np.testing.assert_allclose(m.destination_ned_m, [18, 0, -0.5])  # at home's height
    m.activate(w.ctx(0.0, v, home=(0, 0, -0.5)))
    assert w.texts() == ["return to launch: 2.0 m to rally point"]


def test_mission_load_refuses_a_bad_item_and_keeps_the_old_plan(w):
    m = MissionMode()
    good = [MissionItem(ItemKind.WAYPOINT, (5.0, 0.0, -3.0))]
    assert m.load(good, np.zeros(3), w.navigator).accepted
    bad = [MissionItem(ItemKind.WAYPOINT, (5.0, 0.0, -3.0), hold_s=-1.0)]
    d = m.load(bad, np.zeros(3), w.navigator)
    assert d.outcome is Outcome.DENIED and "item 0" in d.reason and m.items == good
    assert m.set_current(3).outcome is Outcome.DENIED and m.current == 0


def test_mission_from_the_ground_climbs_first_then_flies_and_finishes_in_hold(w):
    m = MissionMode()
    items = [MissionItem(ItemKind.WAYPOINT, (5.0, 0.0, -3.0)), MissionItem(ItemKind.SPEED, speed_type=1, speed_m_s=2.0)]
    assert m.load(items, np.zeros(3), w.navigator).accepted
    m.plan(w.ctx(0.0, vs()), from_ground=True)
    assert m.activate(w.ctx(0.0, vs())) is None
    assert m.phase == "climb" and m.landed_state is LandedState.TAKEOFF
    np.testing.assert_allclose(m.target_ned_m, [0, 0, -2.5])  # MIS_TAKEOFF_ALT
    assert m.update(w.ctx(m.trajectory.t_end_s + 0.01, vs((0, 0, -2.5)))) is None
    assert m.phase == "leg" and m.landed_state is LandedState.IN_AIR
    sw = m.update(w.ctx(m.trajectory.t_end_s + 0.01, vs((5, 0, -3.0))))
    assert sw.to is FlightState.HOLD and sw.text == "mission finished: holding"
    assert ("reached", 0) in m.events and ("reached", 1) in m.events and m.current == 2
    assert w.navigator.limits().speed_h == pytest.approx(2.0)  # the SPEED item


def test_mission_rtl_item_hands_over_to_return(w):
    m = MissionMode()
    assert m.load([MissionItem(ItemKind.RTL)], np.zeros(3), w.navigator).accepted
    m.plan(w.ctx(0.0, vs()), from_ground=False)
    sw = m.activate(w.ctx(0.0, vs((0, 0, -3.0))))
    assert sw.to is FlightState.RTL and m.events[-2:] == [("reached", 0), ("current", 1)]


def test_orbit_checks_the_request_flies_the_circle_and_renews_it(w):
    m = OrbitMode()
    v = vs((0, 0, -3.0))
    ctx = w.ctx(0.0, v)
    assert m.plan(ctx, (0, 0, -3.0), radius_m=0.5).outcome is Outcome.DENIED
    assert m.plan(ctx, (0, 0, -3.0), yaw_behaviour=7).outcome is Outcome.DENIED
    assert m.spec is None
    assert m.plan(ctx, (5.0, 0.0, math.nan), radius_m=5.0, speed_m_s=-2.0).accepted
    assert m.spec.radius_m == -5.0 and m.spec.speed_m_s == 2.0  # a negative speed reverses
    m.activate(ctx)  # the vehicle is on the circle (5 m from the centre)
    assert w.texts()[-1].startswith("orbit: r -5.0 m, 2.0 m/s")
    first = m.trajectory
    assert abs(np.linalg.norm(first.sample(30.0).position_ned_m[:2] - [5, 0]) - 5.0) < 1e-6
    assert m.update(w.ctx(CHUNK_S - RENEW_BEFORE_S - 1.0, v)) is None and m.trajectory is first
    m.update(w.ctx(CHUNK_S - RENEW_BEFORE_S + 0.1, v))
    assert m.trajectory is not first and m.trajectory.t_end_s > first.t_end_s
    assert (
        m.plan(ctx, (math.nan,) * 3, speed_m_s=1.0).accepted and m.spec.radius_m == -5.0
    )  # unset: the current orbit's
    assert m.change(ctx) and w.texts()[-1].startswith("orbit changed: r -5.0 m, 1.0 m/s")
    m.deactivate(ctx)
    assert m.plan(ctx, (math.nan,) * 3).accepted and m.spec.radius_m == 5.0  # not orbiting: the defaults


def test_offboard_input_needs_a_source_and_an_upload_taken_while_active_is_flown(w):
    m = OffboardMode(OffboardInput())
    assert not m.source_ok(w.ctx(0.5, None))  # nothing to fly
    m.activate(w.ctx(0.5, vs((0, 0, -2.0))))  # (the commander never enters it so: a hold here)
    assert len(m.trajectory) == 1
    t = np.array([1000, 2000])
    pos = np.array([[0, 0, -2.0], [1, 0, -2.0]])
    samples = (t, pos, np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(2))
    assert m.take_upload(w.ctx(0.5, None), samples, active=True).accepted
    assert m.trajectory is m.offboard.upload and m.source_ok(w.ctx(0.5, None))
    again = m.take_upload(w.ctx(0.5, None), samples, active=True)
    assert again.outcome is Outcome.DENIED and "an upload exists" in again.reason


def test_every_mode_parameter_is_in_the_autopilot_table_once():
    from autopilot.param_table import all_param_specs
    from autopilot.vehicle.modes import MODE_CLASSES

    names = [s.name for s in all_param_specs()]
    declared = [s.name for cls in MODE_CLASSES for s in cls.PARAMS]
    assert declared and all(names.count(n) == 1 for n in declared)
