"""Two vehicles for one ground station need two system ids: ``--sysid N`` on both processes.

Criteria: with --sysid 7 the pair runs lockstep (simulated time advances), every message of the
autopilot and of the simulator component comes from system 7, system 7 takes commands and
parameter requests (the simulator's through the autopilot), and system 1 is nobody: a command
to it gets no answer."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, SIM_COMP, WaitTimeout

SYSID = 7


def test_both_processes_speak_as_the_given_system(rig_factory):
    rig = rig_factory(sim_args=("--speed", "max", "--sysid", str(SYSID)), autopilot_args=("--sysid", str(SYSID)))
    gcs = rig.gcs
    systems = set()
    gcs.observers.append(lambda m: systems.add(m.get_srcSystem()))
    t0 = gcs.sim_time_s()
    gcs.wait_sim_time(t0 + 1.0)
    assert systems == {SYSID}, systems

    gcs.mav.param_request_read_send(SYSID, SIM_COMP, b"SIM_MASS", -1)
    p = gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "SIM_MASS", 5.0, SIM_COMP)
    assert p.get_srcSystem() == SYSID and p.param_value > 0

    gcs.mav.command_long_send(SYSID, AUTOPILOT_COMP, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = gcs.wait_for("COMMAND_ACK", lambda m: m.command == mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 5.0, AUTOPILOT_COMP)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED and ack.get_srcSystem() == SYSID
    gcs.wait_for("HEARTBEAT", lambda m: m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, 5.0, AUTOPILOT_COMP)

    gcs.mav.command_long_send(1, AUTOPILOT_COMP, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
    try:
        gcs.wait_for("COMMAND_ACK", lambda m: m.command == mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 2.0)
    except WaitTimeout:
        pass
    else:
        raise AssertionError("a command to system 1 was answered by system 7")
