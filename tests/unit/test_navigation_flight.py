"""Go-to then RTL flown in this process by the time-tracking laws (Lee, PID): the real autopilot
(commander, flight stack, allocation) and the real simulator session joined by the in-memory
HIL of gcs_tools.runners.inprocess. The paper's law flies the same through the processes
(tests/integration/test_navigation.py).

Criteria: the go-to point is held within 0.05 m (these laws follow x_d(t) and the legs end at
rest, continuous in acceleration: no overshoot worth the name); RTL climbs to RTL_RETURN_ALT,
lands within 0.1 m of home and disarms; in the air the attitude error never exceeds 0.5 rad (a step in a
leg's acceleration, e.g. where two legs join, tilts these laws at once: the legs must not have
one)."""

import numpy as np
import pytest

from autopilot.core import Autopilot
from autopilot.laws.controllers.registry import ctrl_type_of
from autopilot.laws.model import VehicleModel
from autopilot.param_table import make_param_store
from autopilot.vehicle.decisions import FlightState
from gcs_tools.runners.inprocess import InMemoryHil
from simulator.session import create_session
from sitl_common.vehicle_config import load_vehicle

TARGET = (6.0, 4.0, -3.0)


class Flight:
    def __init__(self, controller):
        vehicle = load_vehicle()
        params = make_param_store({"CTRL_TYPE": ctrl_type_of(controller), "RTL_RETURN_ALT": 5.0})
        self.ap = Autopilot(VehicleModel.from_config(vehicle), params, warm_up=False)
        self.session = create_session(vehicle, None)
        self.hil = InMemoryHil()
        self.ap.commander.set_sim_link(True)
        self.att_max = 0.0
        self.step()

    def step(self):
        t_us, state, acc = self.hil.state(self.session.measure())
        self.ap.hil_sensor(t_us, state, t_us * 1e-6, acc)
        if self.ap.command is not None and state.position_ned_m[2] < -0.3:  # in the air (into the ground at
            # the end of a landing the laws ask for a downward force, which the rotors cannot give)
            self.att_max = max(self.att_max, float(self.ap.command.control.att_err_rad))
        reply = self.hil.reply(t_us, self.ap.controls, self.ap.actuator_flags, self.ap.commander.armed)
        self.session.apply_actuators(reply.controls, reply.layout)
        self.session.advance()
        return state

    def run(self, seconds, until=None):
        out = []
        t_end = self.ap.now_s + seconds
        while self.ap.now_s < t_end:
            out.append(self.step().position_ned_m.copy())
            if until is not None and until():
                break
        return np.array(out)


@pytest.mark.parametrize("controller", ["lee", "pid"])
def test_goto_then_rtl_lands_at_home(controller):
    f = Flight(controller)
    c, ap = f.ap.commander, f.ap
    assert c.arm(ap.now_s, 0.0, ap.state).accepted
    assert c.takeoff(ap.now_s, ap.state, 2.0).accepted
    f.run(5.0)
    assert c.reposition(ap.now_s, ap.state, TARGET).accepted
    f.run(6.0)
    held = f.run(2.0)
    assert np.max(np.linalg.norm(held - TARGET, axis=1)) < 0.05
    assert c.rtl(ap.now_s, ap.state).accepted
    path = f.run(30.0, until=lambda: not c.armed)
    assert c.state is FlightState.DISARMED
    assert np.min(path[:, 2]) < -4.9  # climbed to RTL_RETURN_ALT
    assert np.hypot(*path[-1, :2]) < 0.1 and abs(path[-1, 2]) < 0.05
    assert f.att_max < 0.5
