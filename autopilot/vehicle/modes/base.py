"""What a flight mode is: :class:`FlightMode` (activate / update / deactivate, PX4's navigator
modes' on_activation / on_active / on_inactivation) over a declared :class:`ModeContext`, and the
:class:`Switch` a mode asks for when it is done. Pure: no sockets, no clocks (the context carries
the autopilot's clock value).

A mode owns its setpoint, :attr:`FlightMode.trajectory` (what the flight stack follows while the
mode is active), and whatever state it needs between steps; it reads the world only through the
context it is handed and never changes the commander's state itself: to leave, it returns a
:class:`Switch` and the commander (the transition table, :mod:`autopilot.vehicle.commander`)
carries it out. A mode that needs arguments to start (a go-to's target, an orbit) is given them by
its own ``plan`` method first, which checks them and changes nothing when it refuses.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, LandedState, Level, Outcome
from autopilot.vehicle.land_detector import LandDetector
from autopilot.vehicle.navigation import Navigator
from sitl_common.params import ParamSpec, read_param
from sitl_common.rotation import yaw_of


@dataclass(frozen=True)
class ModeContext:
    """Everything a mode may read or do, for one call.

    ``t_s``: the autopilot's clock [s] (simulated time in lockstep); ``wall_s``: the latest wall
    clock value [s] the commander saw (stick freshness); ``vehicle``: the latest vehicle state
    (None before the first); ``home_ned_m`` [m, NED] and ``home_on_ground`` (False when home was
    set in the air: the ground below is unknown); ``state_ok``: the simulator's states are good
    (a frozen last good state must not be judged landed); ``params``: the live parameters;
    ``navigator``: the shared leg planner and the speeds a ground station set (DO_CHANGE_SPEED
    holds across modes); ``land_detector``: still / held by the ground; ``emit(level, text)``: an
    event for the operator (STATUSTEXT).
    """

    t_s: float
    wall_s: float
    vehicle: VehicleState | None
    params: Mapping[str, float]
    home_ned_m: np.ndarray
    home_on_ground: bool
    state_ok: bool
    navigator: Navigator
    land_detector: LandDetector
    emit: Callable[[Level, str], None]

    def param(self, spec: ParamSpec) -> float:
        """The live value of ``spec`` (its default when unset), validated."""
        return float(read_param(spec, self.params))


@dataclass(frozen=True)
class Switch:
    """A mode is done: go to ``to`` (HOLD, RTL or DISARMED), telling ``text`` at ``level`` first.
    HOLD holds at ``position_ned_m`` [m, NED] facing ``yaw_rad`` [rad] (None: the vehicle's)."""

    to: FlightState
    text: str = ""
    level: Level = Level.INFO
    position_ned_m: np.ndarray | None = None
    yaw_rad: float | None = None


class FlightMode:
    """One flight mode (module docstring). Subclasses set :attr:`name` (the registry's key),
    :attr:`state` (what the commander reports while it is active) and :attr:`PARAMS` (the
    parameters it reads, declared once here), and override what they need."""

    name: ClassVar[str] = ""
    state: ClassVar[FlightState]
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = ()
    word: ClassVar[str] = ""  # the request in the operator's words ("go to"), for refusals
    unready: ClassVar[str] = "no vehicle state"  # the refusal before the first vehicle state
    needs_vehicle: ClassVar[bool] = True  # update only once a vehicle state exists
    retry_accepted: ClassVar[bool] = True  # asked for again while active: accepted, nothing changes

    def __init__(self) -> None:
        self.trajectory: Trajectory | None = None
        self.since_s = 0.0  # autopilot time of the activation [s]

    def refusal(self, state: FlightState) -> Decision | None:
        """Why the mode cannot be entered from the commander's ``state``, or None (this default:
        only in the air)."""
        if state is FlightState.DISARMED:
            return Decision(Outcome.DENIED, f"{self.word} denied: disarmed")
        if state is FlightState.ARMED:
            return Decision(Outcome.DENIED, f"{self.word} denied: on the ground, take off first")
        return None

    def plan(self, ctx: ModeContext) -> Decision:
        """Check the request's arguments (subclasses take their own) and keep them for
        :meth:`activate`; refused: nothing changes."""
        return ACCEPTED

    def change(self, ctx: ModeContext) -> bool:
        """Asked for again while active (after :meth:`plan`): True when changed in place, False
        to be entered afresh."""
        return False

    def activate(self, ctx: ModeContext) -> Switch | None:
        """Entered at ``ctx.t_s``: build the setpoint; a Switch when there is nothing to fly."""
        self.since_s = ctx.t_s
        return None

    def update(self, ctx: ModeContext) -> Switch | None:
        """One control step while active; a Switch to leave."""
        return None

    def deactivate(self, ctx: ModeContext) -> None:
        """Left at ``ctx.t_s`` (before the next mode's activation)."""

    def replan(self, ctx: ModeContext) -> None:
        """The navigator's speeds changed (DO_CHANGE_SPEED): a leg of its plan being flown is
        rebuilt from the vehicle's position and velocity (the modes that fly its legs)."""
        if ctx.navigator.active(self.trajectory):
            leg = ctx.navigator.replan(ctx.t_s, ctx.vehicle)
            if leg is not None:
                self.trajectory = leg

    @property
    def landed_state(self) -> LandedState:
        return LandedState.IN_AIR


def hold_path(ctx: ModeContext, position_ned_m=None, yaw_rad: float | None = None) -> Trajectory:
    """A hold at ``position_ned_m`` (None: the vehicle's, else home) facing ``yaw_rad`` (None:
    the vehicle's heading, else 0), from ``ctx.t_s``."""
    v = ctx.vehicle
    if position_ned_m is None:
        position_ned_m = v.position_ned_m if v is not None else ctx.home_ned_m
    if yaw_rad is None:
        yaw_rad = yaw_of(v.q_wxyz) if v is not None else 0.0
    return Trajectory.hold(np.asarray(position_ned_m, dtype=float), float(yaw_rad), ctx.t_s)
