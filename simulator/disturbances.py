"""What breaks or blows in a session: turbulence and gusts on the wind, failed rotors, injected
failures (MAV_CMD_INJECT_FAILURE and scenario ``failure`` events). Pure: no sockets, no clocks.

Parameters (appended to the SIM_* table, :data:`DISTURBANCE_PARAMS`):

- ``SIM_WIND_TURB`` [m/s]: Dryden intensity sigma (0 = none, the default: today's wind exactly);
- ``SIM_WIND_TURB_L`` [m]: its length scale L;
- ``SIM_WIND_SEED``: the turbulence's seed (a change restarts the noise from it);
- ``SIM_ENGINE_FAIL``: ArduPilot's motor bitmask (bit 0 = motor 1); those rotors make
  ``SIM_ENGINE_MUL`` times their thrust and drag torque (0 = off, ArduPilot's default).

The wind the drag sees is mean (``SIM_WIND_N/E/D``) + turbulence + active gusts
(:mod:`simulator.physics.turbulence`), updated once per exchange (zero-order hold over its
physics steps; the turbulence's correlation times are seconds, an exchange milliseconds) and at
every change of the mean wind or start of a gust. The turbulence is convected at the airspeed
relative to the mean wind at the update. Without turbulence or gusts the plant's wind is never
touched here, so the numbers are those of the constant wind.

Rotor thrust multiplier of motor i: (SIM_ENGINE_MUL if bit i of SIM_ENGINE_FAIL else 1) x the
injected multiplier (OFF 0, WRONG :data:`WRONG_MUL`, SLOW :data:`SLOW_MUL`, OK 1). Injections
for sensor units go to the session's sensor suite when it has one (``session.sensors.inject(unit,
type, instance) -> None`` applied, or a reason string: UNSUPPORTED), else UNSUPPORTED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.physics.turbulence import Dryden, Gust
from sitl_common import failures as F
from sitl_common.params import ParamSpec

WRONG_MUL = 0.7  # MOTOR WRONG: a damaged propeller, 70 % of the thrust at the commanded speed
SLOW_MUL = 0.5  # MOTOR SLOW: a motor that cannot reach its speed, half the thrust
INJECTED = "failure injected: "  # the operator's text of an applied failure (one STATUSTEXT chunk)
MAX_GUSTS = 64  # gusts waiting or blowing at a time (they come from scenario files only)

DISTURBANCE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SIM_WIND_TURB", 0.0, 0.0, 50.0, "m/s", "Dryden turbulence intensity sigma (all axes); 0 = none."),
    ParamSpec("SIM_WIND_TURB_L", 10.0, 0.5, 10000.0, "m", "Dryden turbulence length scale L (all axes)."),
    ParamSpec("SIM_WIND_SEED", 0, 0, 16777215, "", "Seed of the turbulence; a change restarts it.", type="int"),
    ParamSpec(
        "SIM_ENGINE_FAIL", 0, 0, 255, "", "Failed motors, bitmask (bit 0 = motor 1); see SIM_ENGINE_MUL.", type="int"
    ),
    ParamSpec(
        "SIM_ENGINE_MUL", 0.0, 0.0, 1.0, "", "Thrust (and drag torque) multiplier of the motors in SIM_ENGINE_FAIL."
    ),
)
TURBULENCE_NAMES = ("SIM_WIND_TURB", "SIM_WIND_TURB_L", "SIM_WIND_SEED")
ENGINE_NAMES = ("SIM_ENGINE_FAIL", "SIM_ENGINE_MUL")
DISTURBANCE_NAMES = TURBULENCE_NAMES + ENGINE_NAMES
_MOTOR_MULS = {F.TYPE_OK: 1.0, F.TYPE_OFF: 0.0, F.TYPE_WRONG: WRONG_MUL, F.TYPE_SLOW: SLOW_MUL}


@dataclass(frozen=True)
class FailureResult:
    """The answer to one injection: ``result`` (sitl_common.failures RESULT_*), ``detail`` (a
    DETAIL_* code for COMMAND_ACK result_param2) and ``text`` (for the operator)."""

    result: int
    detail: int
    text: str

    @property
    def accepted(self) -> bool:
        return self.result == F.RESULT_ACCEPTED


class Disturbances:
    """Turbulence, gusts and failures of one session (module docstring).

    Args:
        plant: the session's Plant; params: its SIM_* ParamStore; actuator: 'motors' or
        'ideal-wrench' (no rotors to fail).
    """

    def __init__(self, plant, params, actuator: str = "motors"):
        self.plant = plant
        self.params = params
        self.n_motors = int(plant.n_motors)
        self.rotors = actuator == "motors"
        self._dryden = Dryden(int(params["SIM_WIND_SEED"]))
        self._turb = (0.0, 0.0, 0.0)
        self._gusts: list[Gust] = []
        self._injected = [1.0] * self.n_motors
        self.injections: list[tuple[float, str]] = []  # (t_s, what): the run's record of failures
        self.wind = self.mean_wind()
        self._touched = False  # the plant's wind differs from the mean (turbulence or a gust)
        self.apply_engines()

    # --- wind ------------------------------------------------------------------------------
    def mean_wind(self) -> tuple[float, float, float]:
        p = self.params
        return float(p["SIM_WIND_N"]), float(p["SIM_WIND_E"]), float(p["SIM_WIND_D"])

    @property
    def active(self) -> bool:
        """Anything that moves the wind between exchanges (turbulence on, a gust pending)."""
        return self._touched or bool(self._gusts) or float(self.params["SIM_WIND_TURB"]) > 0.0

    def add_gust(self, gust: Gust, t_s: float) -> None:
        """A gust from t_s on (ValueError beyond MAX_GUSTS)."""
        self._gusts = [g for g in self._gusts if not g.over(t_s)]
        if len(self._gusts) >= MAX_GUSTS:
            raise ValueError(f"{MAX_GUSTS} gusts already blowing")
        self._gusts.append(gust)
        self.push_wind(t_s)

    def exchange(self, t_s: float, h_s: float, velocity_ned_m_s) -> None:
        """Start of an exchange at t_s lasting h_s: advance the turbulence, set the wind."""
        sigma = float(self.params["SIM_WIND_TURB"])
        if sigma > 0.0:
            m = self.mean_wind()
            v = velocity_ned_m_s
            airspeed = math.sqrt((v[0] - m[0]) ** 2 + (v[1] - m[1]) ** 2 + (v[2] - m[2]) ** 2)
            self._turb = self._dryden.step(h_s, airspeed, sigma, float(self.params["SIM_WIND_TURB_L"]), m)
        elif self._turb != (0.0, 0.0, 0.0):
            self._turb = (0.0, 0.0, 0.0)
        self.push_wind(t_s)

    def push_wind(self, t_s: float) -> tuple[float, float, float]:
        """mean + turbulence + gusts at t_s into the plant; the total NED [m/s]."""
        wn, we, wd = self.mean_wind()
        tn, te, td = self._turb
        wn, we, wd = wn + tn, we + te, wd + td
        if self._gusts:
            for g in self._gusts:
                gv = g.velocity(t_s)
                if gv is not None:
                    wn, we, wd = wn + gv[0], we + gv[1], wd + gv[2]
            self._gusts = [g for g in self._gusts if not g.over(t_s)]
        total = (wn, we, wd)
        if total != self.wind or self._touched:
            self.plant.set_wind(list(total))
        self._touched = total != self.mean_wind()
        self.wind = total
        return total

    def on_param(self, name: str, t_s: float) -> None:
        """A disturbance parameter changed (ValueError: the physics refuses it)."""
        if name == "SIM_WIND_SEED":
            self._dryden.reseed(int(self.params[name]))
        elif name in ENGINE_NAMES:
            self.apply_engines()
        elif name == "SIM_WIND_TURB" and float(self.params[name]) == 0.0:
            self._turb = (0.0, 0.0, 0.0)
            self.push_wind(t_s)

    # --- rotors ----------------------------------------------------------------------------
    def multipliers(self) -> list[float]:
        mask = int(self.params["SIM_ENGINE_FAIL"])
        mul = float(self.params["SIM_ENGINE_MUL"])
        return [(mul if mask >> i & 1 else 1.0) * self._injected[i] for i in range(self.n_motors)]

    def apply_engines(self) -> None:
        mask = int(self.params["SIM_ENGINE_FAIL"])
        if mask >> self.n_motors:
            raise ValueError(f"SIM_ENGINE_FAIL {mask} names motors beyond the vehicle's {self.n_motors}")
        if not self.rotors:
            if mask:
                raise ValueError("the ideal-wrench actuator has no rotors to fail")
            return
        self.plant.set_thrust_multipliers(self.multipliers())

    # --- injection -------------------------------------------------------------------------
    def inject(self, unit: int, ftype: int, instance: int, t_s: float, sensors=None) -> FailureResult:
        """Apply one failure (validated integers, :func:`sitl_common.failures.parse_request`)."""
        what = F.describe(unit, ftype, instance)
        if unit == F.UNIT_MOTOR:
            res = self._inject_motor(ftype, instance, what)
        elif unit in F.UNITS:
            res = self._inject_sensor(unit, ftype, instance, what, sensors)
        else:
            known = "known to PX4 but " if unit in F.PX4_OTHER_UNITS else ""
            res = FailureResult(
                F.RESULT_UNSUPPORTED, F.DETAIL_UNIT_UNSUPPORTED, f"failure unit {unit}: {known}not simulated"
            )
        if res.accepted:  # what the operator was told, without the prefix
            self.injections.append((float(t_s), res.text.removeprefix(INJECTED)))
        return res

    def _inject_motor(self, ftype: int, instance: int, what: str) -> FailureResult:
        if not self.rotors:
            return FailureResult(F.RESULT_UNSUPPORTED, F.DETAIL_UNIT_UNSUPPORTED, f"{what}: ideal-wrench, no rotors")
        if ftype not in _MOTOR_MULS:
            return FailureResult(
                F.RESULT_UNSUPPORTED,
                F.DETAIL_TYPE_UNSUPPORTED,
                f"{what}: not implemented (motor: ok, off, wrong, slow)",
            )
        if instance > self.n_motors:
            return FailureResult(
                F.RESULT_DENIED, F.DETAIL_NO_INSTANCE, f"{what}: the vehicle has motors 1..{self.n_motors}"
            )
        k = _MOTOR_MULS[ftype]
        for i in range(self.n_motors) if instance == 0 else (instance - 1,):
            self._injected[i] = k
        self.apply_engines()
        extra = "" if ftype in (F.TYPE_OK, F.TYPE_OFF) else f" (thrust x{k:g})"
        return FailureResult(F.RESULT_ACCEPTED, F.DETAIL_NONE, f"{INJECTED}{what}{extra}")

    def _inject_sensor(self, unit, ftype, instance, what, sensors) -> FailureResult:
        inject = getattr(sensors, "inject", None)
        if inject is None:
            return FailureResult(
                F.RESULT_UNSUPPORTED, F.DETAIL_UNIT_UNSUPPORTED, f"{what}: no simulated sensors (ideal sensors)"
            )
        reason = inject(unit, ftype, instance)
        if reason is not None:
            return FailureResult(F.RESULT_UNSUPPORTED, F.DETAIL_TYPE_UNSUPPORTED, f"{what}: {reason}"[:200])
        return FailureResult(F.RESULT_ACCEPTED, F.DETAIL_NONE, f"{INJECTED}{what}")
