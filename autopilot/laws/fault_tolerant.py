"""The rotor-loss override between the flight stack's controller and the rotors (issue 20). Pure.

Whatever controller CTRL_TYPE selects flies until a rotor is lost. The loss is known either

- announced: MAV_CMD_INJECT_FAILURE (motor, off) relayed by the autopilot and accepted by the
  simulator (:meth:`FaultTolerance.announce`): the override takes over at the next period; or
- detected from the data alone (``autopilot.laws.rotor_failure``: the wrench the commanded rotors
  should have made against the one the motion shows), within a few control periods.

From then on ``autopilot.laws.rotor_loss.RotorLossLaw`` flies the setpoint the flight mode keeps
giving (hold, go-to, land, RTL, offboard: the trajectory sampled at the state's time; the inner
loop's attitude targets have no position, so the override holds the position it took over at).
The loss is latched until :meth:`FaultTolerance.clear` (a new simulator session) or FT_ENABLE 0.

Parameters: FT_ENABLE here, the law's FT_* and the detector's FT_DET_*.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from autopilot.laws import rotor_failure, rotor_loss
from autopilot.laws.model import VehicleModel
from autopilot.laws.rotor_failure import RotorFailureDetector
from autopilot.laws.rotor_loss import RotorLossLaw, pair_geometry
from autopilot.laws.types import ActuatorCommand, OutputKind
from sitl_common.params import ParamSpec, read_param

ENABLE = ParamSpec(
    "FT_ENABLE",
    1,
    0,
    2,
    "",
    "Rotor-loss flight: 0 = off, 1 = on (announced or detected loss), 2 = announced losses only (no detector).",
    type="int",
    values={0: "off", 1: "announced or detected", 2: "announced only"},
)
PARAMS: tuple[ParamSpec, ...] = (ENABLE, *rotor_loss.PARAMS, *rotor_failure.PARAMS)


def supports(model: VehicleModel) -> bool:
    """The override knows the '+' quadrotor of eq. (7) only."""
    if model.airframe is None or model.airframe.n_motors != 4:
        return False
    try:
        pair_geometry(model, 1)
    except ValueError:
        return False
    return True


class FaultTolerance:
    """Detector + override for one flight stack (module docstring).

    Attributes:
        lost_motor: the lost rotor (1-based) or None; announced: it was announced.
        detected_at_s: autopilot time the loss became known [s].
    """

    def __init__(self, model: VehicleModel, params: Mapping[str, float], dt_s: float):
        self.model = model
        self.dt_s = float(dt_s)
        self.params = dict(params)
        self.mode = int(read_param(ENABLE, params))
        self.detector = RotorFailureDetector(model, params, dt_s)
        self.lost_motor: int | None = None
        self.announced = False
        self.detected_at_s: float | None = None
        self.law: RotorLossLaw | None = None
        self._pending: int | None = None  # an announcement not yet flown
        self._hold_ned_m: np.ndarray | None = None
        self._last_speeds: np.ndarray | None = None
        self._news: list[str] = []

    def configure(self, params: Mapping[str, float]) -> None:
        """New FT_* values: the detector restarts; a law in flight keeps flying with new gains."""
        self.params = dict(params)
        self.mode = int(read_param(ENABLE, params))
        self.detector = RotorFailureDetector(self.model, params, self.dt_s)
        if self.law is not None and self.lost_motor is not None:
            self.law = RotorLossLaw(self.model, self.lost_motor, params, self.dt_s)

    def clear(self) -> None:
        """Forget the loss (a new simulator session: the rotors are whole again)."""
        self.lost_motor = None
        self.announced = False
        self.detected_at_s = None
        self.law = None
        self._pending = None
        self._hold_ned_m = None
        self._last_speeds = None
        self.detector.reset()

    def reset(self) -> None:
        """A new flight or a switch of loop (the flight stack's reset): integrators restart, the
        loss stays (the rotor is still lost)."""
        self.detector.reset()
        self._last_speeds = None
        self._hold_ned_m = None
        if self.law is not None:
            self.law.reset()

    def announce(self, motor: int) -> None:
        """A motor-off failure the simulator accepted (1-based ``motor``): flown at the next period."""
        if self.mode != 0 and self.lost_motor is None and motor in (1, 2, 3, 4):
            self._pending = int(motor)

    @property
    def has_news(self) -> bool:
        return bool(self._news)

    def take_news(self) -> list[str]:
        """Texts for the person watching since the last call (STATUSTEXT, CRITICAL)."""
        news, self._news = self._news, []
        return news

    def _engage(self, motor: int, t_s: float, announced: bool) -> None:
        self.lost_motor = motor
        self.announced = announced
        self.detected_at_s = t_s
        self.law = RotorLossLaw(self.model, motor, self.params, self.dt_s)
        self._news.append(f"motor {motor} lost: fault-tolerant flight")

    def process(self, state, reference, command: ActuatorCommand) -> ActuatorCommand:
        """The command to send: ``command`` (the selected controller's) until a rotor is lost,
        then the override's. ``reference``: a callable giving (x_d, v_d, a_d) NED at ``state.t_s``,
        or None (hold where the override took over)."""
        if self.mode == 0:
            return command
        if self.lost_motor is None:
            if self._pending is not None:
                self._engage(self._pending, state.t_s, True)
                self._pending = None
            elif self.mode == 1:
                lost = self.detector.update(state, self._last_speeds)
                if lost is not None:
                    self._engage(lost, state.t_s, False)
        if self.law is None:
            self._last_speeds = command.motor_speeds_rad_s
            return command
        if reference is not None:
            x_d, v_d, a_d = reference()
        else:
            if self._hold_ned_m is None:
                self._hold_ned_m = state.position_ned_m.copy()
            x_d, v_d, a_d = self._hold_ned_m, np.zeros(3), np.zeros(3)
        speeds = self.law.update(state, x_d, v_d, a_d)
        self._last_speeds = speeds
        wrench = self.model.rotors.effectiveness() @ (speeds * speeds)
        return ActuatorCommand(OutputKind.MOTORS, float(wrench[0]), wrench[1:4], speeds, command.control)
