"""The pre-arm checks alone (autopilot.vehicle.preflight), the auto-disarm's two clocks and the
simulator-state failsafe's timer (autopilot.vehicle.failsafes.StateFailsafe), without the commander."""

import numpy as np
import pytest

from autopilot.laws.types import VehicleState
from autopilot.vehicle.decisions import Outcome
from autopilot.vehicle.failsafes import StateFailsafe
from autopilot.vehicle.preflight import ArmChecks, arm_refusal, disarm_due

pytestmark = pytest.mark.unit

V = VehicleState(0.0, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))


def checks(**kw):
    base = dict(sim_ok=True, state_ok=True, estimator=None, fence=lambda v: None, offboard_source=False,
                offboard_owner=None, tilt=lambda v: None)  # fmt: skip
    return ArmChecks(**{**base, **kw})


def test_all_checks_pass_and_each_refusal_says_why_in_order():
    assert arm_refusal(V, checks()) is None
    cases = [
        (None, checks(), Outcome.TEMPORARILY_REJECTED, "arming denied: no vehicle state yet"),
        (V, checks(sim_ok=False, state_ok=False), Outcome.TEMPORARILY_REJECTED, "arming denied: simulator link down"),
        (V, checks(state_ok=False), Outcome.TEMPORARILY_REJECTED, "arming denied: simulator state invalid"),
        (V, checks(estimator="not converged"), Outcome.TEMPORARILY_REJECTED, "arming denied: not converged"),
        (V, checks(fence=lambda v: "outside", tilt=lambda v: "tilted"), Outcome.DENIED, "arming denied: outside"),
        (V, checks(offboard_source=True), Outcome.DENIED,
         "arming denied: OFFBOARD selected but no setpoint stream or upload"),
        (V, checks(offboard_owner="offboard denied: theirs"), Outcome.DENIED, "arming denied: theirs"),
        (V, checks(tilt=lambda v: "tilted 40 deg"), Outcome.DENIED, "arming denied: tilted 40 deg"),
    ]  # fmt: skip
    for v, c, outcome, reason in cases:
        d = arm_refusal(v, c)
        assert d is not None and (d.outcome, d.reason) == (outcome, reason)


def test_auto_disarm_needs_both_clocks_and_zero_is_never():
    assert disarm_due(10.0, 10.5, 10.5)
    assert not disarm_due(10.0, 10.5, 2.0)  # high speed factor: wall time says wait
    assert not disarm_due(10.0, 2.0, 60.0)  # simulated time stood still
    assert not disarm_due(0.0, 1e6, 1e6)


def test_state_failsafe_fires_after_com_sim_bad_t_of_bad_states_and_resets_on_a_good_one():
    fs = StateFailsafe({"COM_SIM_BAD_T": 1.0})
    assert fs.check(5.0, False) is None and fs.check(5.9, False) is None
    assert fs.check(6.0, False) == "failsafe: simulator state invalid for 1.0 s: landing"
    assert fs.check(6.1, True) is None and fs.check(6.2, False) is None  # a good state restarts the count
    assert StateFailsafe({"COM_SIM_BAD_T": 0.0}).check(100.0, False) is None
