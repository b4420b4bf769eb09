"""MAV_CMD_INJECT_FAILURE through the real processes: a ground station asks the autopilot, the
autopilot relays it to the simulator, the physics changes.

Criteria: garbage (NaN unit, a fractional type, an out-of-range instance) is DENIED by the
autopilot with a reason and never reaches the simulator; SYS_FAILURE_EN = 0 is DENIED naming
it; a sensor unit without a sensor suite is UNSUPPORTED with the simulator's detail code (never
ACCEPTED-and-nothing); motor 1 OFF in a 2.5 m hover is IN_PROGRESS then ACCEPTED, the simulator
says "failure injected: motor 1 off" to the ground, and the vehicle (rotor-loss override off,
FT_ENABLE 0), which cannot hover on three rotors of a '+' quad at the same yaw, leaves its hover:
it drops or tilts beyond what a hover holds.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common import failures as F

from .harness import AUTOPILOT_COMP, HOLD_MODE, SIM_COMP, float_as_int32

INJECT = F.MAV_CMD_INJECT_FAILURE


def _inject(gcs, p1, p2, p3, target=AUTOPILOT_COMP, timeout=5.0):
    """Send one injection, return (results seen in order, the final COMMAND_ACK)."""
    seen = []
    gcs.mav.command_long_send(1, target, INJECT, 0, p1, p2, p3, 0, 0, 0, 0)
    while True:
        ack = gcs.wait_for("COMMAND_ACK", lambda m: m.command == INJECT, timeout, target)
        seen.append(ack.result)
        if ack.result != mavlink2.MAV_RESULT_IN_PROGRESS:
            return seen, ack


def test_inject_failure_is_relayed_and_changes_the_physics(rig):
    gcs = rig.gcs
    # garbage: refused by the autopilot, with the reason, before the simulator
    for p1, p2, p3, words in (
        (math.nan, 1, 1, "unit (param1) missing"),
        (101, 1.5, 1, "failure type (param2) must"),  # STATUSTEXT: 50 characters a chunk
        (101, 1, 300, "instance (param3) must"),
        (101, 9, 1, "failure type (param2) must"),
    ):
        seen, ack = _inject(gcs, p1, p2, p3)
        assert seen == [mavlink2.MAV_RESULT_DENIED] and ack.result_param2 == F.DETAIL_BAD_PARAMS, (p1, p2, p3)
        gcs.wait_for("STATUSTEXT", lambda m, w=words: w in m.text, 3.0, AUTOPILOT_COMP)
    # a sensor: applied by the simulator's sensor suite, relayed; a second gyro does not exist here
    for p2, result in ((2, mavlink2.MAV_RESULT_ACCEPTED), (0, mavlink2.MAV_RESULT_ACCEPTED)):  # stuck, then ok
        seen, ack = _inject(gcs, 0, p2, 1)
        assert seen == [mavlink2.MAV_RESULT_IN_PROGRESS, result], p2
    seen, ack = _inject(gcs, 0, 2, 2)
    assert seen == [mavlink2.MAV_RESULT_IN_PROGRESS, mavlink2.MAV_RESULT_UNSUPPORTED]
    assert ack.result_param2 == F.DETAIL_TYPE_UNSUPPORTED
    # the same directly to the simulator (component 25, routed by the autopilot): one final ACK
    seen, ack = _inject(gcs, 101, 2, 1, target=SIM_COMP)  # motor stuck: not implemented
    assert seen == [mavlink2.MAV_RESULT_UNSUPPORTED] and ack.result_param2 == F.DETAIL_TYPE_UNSUPPORTED
    # SYS_FAILURE_EN = 0: denied, naming it
    int32 = mavlink2.MAV_PARAM_TYPE_INT32
    assert float_as_int32(gcs.set_param("SYS_FAILURE_EN", 0, param_type=int32).param_value) == 0
    seen, ack = _inject(gcs, 101, 1, 1)
    assert seen == [mavlink2.MAV_RESULT_DENIED] and ack.result_param2 == F.DETAIL_DISABLED
    gcs.wait_for("STATUSTEXT", lambda m: "SYS_FAILURE_EN is 0" in m.text, 3.0, AUTOPILOT_COMP)
    assert float_as_int32(gcs.set_param("SYS_FAILURE_EN", 1, param_type=int32).param_value) == 1

    # the rotor-loss override off (FT_ENABLE 0): this is the physics' test; with it on the vehicle
    # flies on (tests/clients/test_mavsdk_rotor_loss.py)
    assert float_as_int32(gcs.set_param("FT_ENABLE", 0, param_type=int32).param_value) == 0
    assert gcs.arm().result == mavlink2.MAV_RESULT_ACCEPTED
    assert gcs.takeoff(2.5).result == mavlink2.MAV_RESULT_ACCEPTED
    gcs.wait_mode(HOLD_MODE, armed=True, timeout=30.0)
    t0 = gcs.sim_time_s()
    gcs.wait_sim_time(t0 + 2.0)
    before = gcs.position()
    assert abs(before.z + 2.5) < 0.5  # holding near 2.5 m
    seen, ack = _inject(gcs, 101, 1, 1)  # motor 1 off
    assert seen == [mavlink2.MAV_RESULT_IN_PROGRESS, mavlink2.MAV_RESULT_ACCEPTED], seen
    said = "failure injected: motor 1 off"
    if not any(c == SIM_COMP and t == said for c, _, t in gcs.texts):  # it may come before the final ACK
        gcs.wait_for("STATUSTEXT", lambda m: m.text == said, 3.0, SIM_COMP)
    t1 = gcs.sim_time_s()
    worst_dz, worst_tilt = 0.0, 0.0
    while gcs.sim_time_s() < t1 + 2.0:
        p = gcs.position()
        att = gcs.wait_for("ATTITUDE", None, 5.0, AUTOPILOT_COMP)
        worst_dz = max(worst_dz, p.z - before.z)
        worst_tilt = max(worst_tilt, math.acos(max(-1.0, min(1.0, math.cos(att.roll) * math.cos(att.pitch)))))
    # a healthy hover holds z within centimetres and the tilt near zero
    assert worst_dz > 0.5 or worst_tilt > math.radians(30.0), (worst_dz, math.degrees(worst_tilt))
