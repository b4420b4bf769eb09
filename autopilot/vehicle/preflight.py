"""The pre-arm checks (PX4's commander preflight checks, in this project's terms) and the
auto-disarm of a vehicle armed on the ground that never takes off. Pure: the facts are
arguments, no clocks.

:func:`arm_refusal` says why arming must be refused (a :class:`Decision`), checking in order:
the simulator link, a vehicle state, a valid simulator state, the estimator's test (EST_TYPE 1),
the geofence, an OFFBOARD selection's source and owner, the attitude (unless airborne). The
commander skips it for a forced arm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from autopilot.laws.types import VehicleState
from autopilot.vehicle.decisions import Decision, Outcome
from sitl_common.params import ParamSpec

COM_DISARM_PRFLT = ParamSpec(
    "COM_DISARM_PRFLT",
    10.0,
    0.0,
    300.0,
    "s",
    "Armed on the ground without takeoff this long (simulated and wall time): disarm; 0 = never.",
)

_DENIED = "arming denied: "


@dataclass(frozen=True)
class ArmChecks:
    """What the pre-arm checks read, each a reason (str) or None when it passes; the checks
    that need a vehicle state are functions of it (not called before one exists).

    ``estimator``: why the estimator refuses (EST_TYPE 1), ``fence(v)``: outside the geofence,
    ``offboard_source``: OFFBOARD is selected and has no setpoint stream or upload,
    ``offboard_owner``: another client's upload is open (an OFFBOARD refusal's text),
    ``tilt(v)``: the attitude forbids arming (None also when airborne: armed in the air holds).
    """

    sim_ok: bool
    state_ok: bool
    estimator: str | None
    fence: Callable[[VehicleState], str | None]
    offboard_source: bool
    offboard_owner: str | None
    tilt: Callable[[VehicleState], str | None]


def arm_refusal(v: VehicleState | None, checks: ArmChecks) -> Decision | None:
    """Why arming with the vehicle state ``v`` (None: none yet) is refused, or None."""
    temporarily = Outcome.TEMPORARILY_REJECTED
    if not checks.sim_ok:
        return Decision(temporarily, _DENIED + "simulator link down")
    if v is None:
        return Decision(temporarily, _DENIED + "no vehicle state yet")
    if not checks.state_ok:
        return Decision(temporarily, _DENIED + "simulator state invalid")
    if checks.estimator:
        return Decision(temporarily, _DENIED + checks.estimator)
    why = checks.fence(v)
    if why:
        return Decision(Outcome.DENIED, _DENIED + why)
    if checks.offboard_source:
        return Decision(Outcome.DENIED, _DENIED + "OFFBOARD selected but no setpoint stream or upload")
    if checks.offboard_owner:
        return Decision(Outcome.DENIED, checks.offboard_owner.replace("offboard denied", "arming denied"))
    why = checks.tilt(v)
    return Decision(Outcome.DENIED, _DENIED + why) if why else None


def disarm_due(limit_s: float, armed_for_s: float, armed_for_wall_s: float) -> bool:
    """Armed on the ground without takeoff for COM_DISARM_PRFLT ``limit_s`` [s] (0: never) on
    both clocks (``armed_for_s`` simulated, ``armed_for_wall_s`` wall time): so that it fires
    neither early at a high speed factor nor while simulated time stands still (docs/clocks.md)."""
    return limit_s > 0 and armed_for_s > limit_s and armed_for_wall_s > limit_s
