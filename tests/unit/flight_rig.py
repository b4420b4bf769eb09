"""An in-process vehicle on the ground for flight tests of the commander and the laws: the real
autopilot core and the real simulator session joined by the in-memory HIL (gcs_tools.runners.inprocess),
with a ground plane; the test acts as the ground station (commander calls). Simulated time only."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import yaml

from autopilot.param_table import make_param_store
from autopilot.vehicle.decisions import Mode
from gcs_tools.runners.inprocess import InMemoryHil, prepare
from gcs_tools.runners.plan import SCENARIO_PARAMS, upload_samples
from simulator.scenario import load_scenario
from sitl_common.vehicle_config import DEFAULT_VEHICLE, load_vehicle

GROUND_SCENARIO = {
    "name": "ground-rig",
    "duration_s": 600.0,
    "initial": {"position_ned": [0.0, 0.0, 0.0]},
    "trajectory": {"type": "hold", "position_ned": [0.0, 0.0, 0.0]},
    "environment": {"ground": True},
    "actuator": "motors",
    "events": [],
}


class FlightRig:
    """``controller``: a CTRL_TYPE name; ``params``: autopilot parameters."""

    def __init__(self, controller: str = "paper", params=None):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "ground-rig.yaml"
            path.write_text(yaml.safe_dump(GROUND_SCENARIO))
            self.scenario = load_scenario(path)
        # a hand-flown vehicle: the autopilot's defaults, not what a scenario run sets (SCENARIO_PARAMS)
        defaults = make_param_store()
        hand = {name: defaults[name] for name in SCENARIO_PARAMS}
        self.session, self.ap = prepare(
            self.scenario, controller, 250.0, 1000.0, {**hand, **dict(params or {})}, load_vehicle(DEFAULT_VEHICLE)
        )
        self.hil = InMemoryHil()
        self.cmd = self.ap.commander
        self.cmd.set_sim_link(True)
        self.events: list = []
        self.max_tilt_rad = 0.0
        self.step()

    @property
    def now(self) -> float:
        return self.ap.now_s

    @property
    def state(self):
        return self.ap.state

    def step(self) -> None:
        t_us, state, acc = self.hil.state(self.session.measure())
        self.ap.hil_sensor(t_us, state, t_us * 1e-6, acc, self.hil.decoder)
        reply = self.hil.reply(t_us, self.ap.controls, self.ap.actuator_flags, self.cmd.armed)
        self.session.apply_actuators(reply.controls, reply.layout)
        self.session.advance()
        self.events += self.cmd.pop_events()
        if self.ap.state is not None and self.cmd.armed:
            self.max_tilt_rad = max(self.max_tilt_rad, math.acos(max(-1.0, min(1.0, self.ap.state.R[2, 2]))))

    def run(self, duration_s: float, until=None) -> None:
        end = self.now + duration_s
        while self.now < end:
            self.step()
            if until is not None and until(self):
                return

    def texts(self) -> list[str]:
        return [t for _, t in self.events]

    def take_off(self, altitude_m: float = 3.0, settle_s: float = 3.0) -> None:
        d = self.cmd.arm(self.now, self.now, self.state)
        assert d.accepted, d.reason
        d = self.cmd.takeoff(self.now, self.state, altitude_m)
        assert d.accepted, d.reason
        self.run(30.0, until=lambda r: r.cmd.state.value == "hold")
        self.run(settle_s)

    def fly_upload(self, t_s, pos, vel, acc, yaw, lead_s: float = 0.05):
        """Upload x_d(t) to start ``lead_s`` from now, enter OFFBOARD (as sitl-gcs circle does)."""
        t0 = math.ceil((self.now + lead_s) * 1000.0) / 1000.0
        samples = upload_samples(t_s, pos, vel, acc, yaw, t0_s=t0, now_s=self.now)
        d = self.cmd.upload(samples, self.now, self.state)
        assert d.accepted, d.reason
        d = self.cmd.set_mode(self.now, self.now, self.state, Mode.OFFBOARD)
        assert d.accepted, d.reason
        return t0

    def position(self) -> np.ndarray:
        return np.array(self.state.position_ned_m)
