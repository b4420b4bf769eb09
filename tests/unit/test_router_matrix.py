"""The autopilot's routing over every (target system, target component) combination
(autopilot.mavlink.router): a command from a ground station reaches at most one handler in
system 1, the autopilot for (0|1, 0|1) and the simulator component for (0|1, 25); nothing else
in the system takes it, and it goes nowhere it was not addressed."""

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.router import Router
from sitl_common.sim_commands import SIM_COMMANDS

SYSTEMS = (0, 1, 2, 255)
COMPONENTS = (0, 1, 25, 190, 191)


class FakeLink:
    def __init__(self, name: str, gcs_side: bool):
        self.name = name
        self.gcs_side = gcs_side
        self.sent: list[bytes] = []

    def send(self, buf: bytes) -> None:
        self.sent.append(buf)


def _command(tsys: int, tcomp: int, command: int = mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, src=(255, 190)):
    mav = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    msg = mav.command_long_encode(tsys, tcomp, command, 0, 1, 0, 0, 0, 0, 0, 0)
    msg.pack(mav)
    return msg


def _sim_handles(tsys: int, tcomp: int, command: int) -> bool:
    """The simulator's own rule (simulator.mavlink.link: commands to component 25, and broadcast
    ones it knows), for what the router hands it."""
    return tsys in (0, 1) and (tcomp == 25 or (tcomp == 0 and command in SIM_COMMANDS))


def _autopilot_handles(for_us: bool, tcomp: int, command: int) -> bool:
    """autopilot.mavlink.commands: a broadcast command the simulator answers is left to it."""
    return for_us and not (tcomp == 0 and command in SIM_COMMANDS)


@pytest.mark.parametrize("command", [mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, next(iter(SIM_COMMANDS))])
@pytest.mark.parametrize("tsys", SYSTEMS)
@pytest.mark.parametrize("tcomp", COMPONENTS)
def test_every_target_has_at_most_one_handler(tsys, tcomp, command):
    sim, gcs, api = FakeLink("sim", False), FakeLink("gcs", True), FakeLink("api", True)
    r = Router(1, [sim, gcs, api], sim, lambda b: None)
    r.route(_command(0, 0, mavlink2.MAV_CMD_REQUEST_MESSAGE, src=(2, 191)), api)  # another system on the API link
    sim.sent.clear()
    gcs.sent.clear()
    api.sent.clear()
    for_us = r.route(_command(tsys, tcomp, command), gcs)
    to_sim = bool(sim.sent)
    handlers = int(_autopilot_handles(for_us, tcomp, command)) + int(to_sim and _sim_handles(tsys, tcomp, command))
    want = 1 if tsys in (0, 1) and tcomp in (0, 1, 25) else 0
    assert handlers == want, (for_us, to_sim)
    assert for_us == (tsys in (0, 1) and tcomp in (0, 1))
    if tcomp == 25 and tsys in (0, 1):
        assert to_sim and not for_us  # the simulator's alone (issue 25: (0, 25) was taken as ours)
    assert not gcs.sent  # never back where it came from
    assert bool(api.sent) == (tsys in (0, 2) and tcomp in (0, 191))  # only where the target was seen


def test_a_target_system_0_with_a_component_goes_only_where_that_component_was_seen():
    sim, gcs, api = FakeLink("sim", False), FakeLink("gcs", True), FakeLink("api", True)
    r = Router(1, [sim, gcs, api], sim, lambda b: None)
    assert not r.route(_command(0, 25), gcs)
    assert len(sim.sent) == 1 and not api.sent  # no ground link saw a component 25
    r.route(_command(0, 0, mavlink2.MAV_CMD_REQUEST_MESSAGE, src=(9, 25)), api)  # now one did
    sim.sent.clear()
    assert not r.route(_command(0, 25), gcs)
    assert len(sim.sent) == 1 and len(api.sent) == 1
