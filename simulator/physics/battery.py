"""A simulated lithium-polymer battery drained by the rotors' power. Pure: no sockets, no clocks.

It never acts on the physics: thrust does not depend on its voltage and an empty battery does
not stop the rotors (the paper's runs stay what they are); it only says what a battery would.

Model, units in the names:

- rotor shaft power ``P_shaft = sum_i c_M |w_i|^3`` [W]: each rotor's drag torque of eq. (7),
  ``c_M w_i^2`` [N m], times its speed ``w_i`` [rad/s]. With the ideal-wrench actuator (no rotors)
  the rotors that would make the thrust ``f`` are used: ``w_eq = sqrt(|f| / (n c_T))``;
- electrical power drawn ``P = P_shaft / ELECTRICAL_EFFICIENCY + AVIONICS_POWER_W`` [W] (motors
  and speed controllers 70 % efficient, 5 W of avionics while the simulator runs);
- the pack: ``cells`` in series, open-circuit voltage per cell :func:`open_circuit_cell_v` of the
  state of charge (4.2 V full, 3.5 V empty, a LiPo's discharge curve, piecewise linear and
  increasing), internal resistance ``CELL_RESISTANCE_OHM`` per cell: terminal voltage
  ``V = cells (OCV(soc) - I r)``; the current ``I`` [A] solves ``P = V I``. Beyond the pack's
  maximum power ``V_oc^2 / (4 R)`` the current is that of the maximum (``overloaded``);
- state of charge ``soc' = -I / (3600 capacity_ah)``, integrated per call of :meth:`Battery.drain`
  with the power held over the interval (exact for a constant power: rotor speeds are held
  between exchanges with ideal rotors), clipped to [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ELECTRICAL_EFFICIENCY = 0.7  # shaft power / electrical power of motors + speed controllers
AVIONICS_POWER_W = 5.0  # flight computer, radios, sensors
CELL_RESISTANCE_OHM = 0.005  # internal resistance of one cell [ohm] (a ~10 Ah LiPo)
CELL_FULL_V, CELL_EMPTY_V = 4.2, 3.5
# (state of charge, open-circuit cell voltage [V]): a LiPo's resting discharge curve
_OCV_TABLE = (
    (0.0, 3.50),
    (0.05, 3.61),
    (0.10, 3.69),
    (0.20, 3.74),
    (0.40, 3.80),
    (0.60, 3.87),
    (0.80, 3.98),
    (0.95, 4.12),
    (1.0, 4.20),
)


def open_circuit_cell_v(soc: float) -> float:
    """Open-circuit voltage of one cell [V] at state of charge ``soc`` (clipped to [0, 1])."""
    soc = 0.0 if soc <= 0.0 else 1.0 if soc >= 1.0 else soc
    lo_s, lo_v = _OCV_TABLE[0]
    for hi_s, hi_v in _OCV_TABLE[1:]:
        if soc <= hi_s:
            return lo_v + (hi_v - lo_v) * (soc - lo_s) / (hi_s - lo_s)
        lo_s, lo_v = hi_s, hi_v
    return _OCV_TABLE[-1][1]


def rotor_shaft_power_w(speeds_rad_s, moment_coefficient: float) -> float:
    """Sum of c_M |w|^3 [W] over the rotors (``speeds_rad_s`` plain floats [rad/s])."""
    total = 0.0
    for w in speeds_rad_s:
        total += w * w * abs(w)
    return moment_coefficient * total


def wrench_shaft_power_w(thrust_n: float, n_rotors: int, thrust_coefficient: float, moment_coefficient: float) -> float:
    """The shaft power [W] of ``n_rotors`` equal rotors making thrust |``thrust_n``| [N]."""
    w = math.sqrt(abs(thrust_n) / (n_rotors * thrust_coefficient))
    return n_rotors * moment_coefficient * w * w * w


@dataclass
class BatteryReading:
    """What a battery monitor would measure: terminal voltage [V], current [A], the state of
    charge (remaining fraction, 0..1), charge and energy drawn since the start [Ah], [J]; the
    pack's cells and capacity [Ah]; ``overloaded``: asked for more than its maximum power."""

    voltage_v: float
    current_a: float
    remaining: float
    consumed_ah: float
    energy_j: float
    cells: int
    capacity_ah: float
    overloaded: bool


class Battery:
    """A pack of ``cells`` LiPo cells of ``capacity_ah`` [Ah], at state of charge ``soc`` (0..1).

    Raises ValueError for a capacity that is not > 0, a cell count not in 1..14 or a charge not in
    [0, 1] (the SIM_BAT_* ranges; nothing changes then)."""

    MAX_CELLS = 14

    def __init__(self, capacity_ah: float, cells: int, soc: float = 1.0):
        self.capacity_ah = 1.0
        self.cells = 1
        self.soc = 1.0
        self.consumed_ah = 0.0
        self.energy_j = 0.0
        self.current_a = 0.0
        self.overloaded = False
        self.configure(capacity_ah, cells)
        self.set_charge(soc)

    def configure(self, capacity_ah: float, cells: int | float) -> None:
        """A new capacity [Ah] and cell count; the state of charge (fraction) stays."""
        c, n = float(capacity_ah), cells
        if not (math.isfinite(c) and c > 0.0):
            raise ValueError(f"battery capacity must be > 0 Ah, got {capacity_ah}")
        if isinstance(n, float) and n.is_integer():
            n = int(n)
        if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= self.MAX_CELLS:
            raise ValueError(f"battery cells must be an integer in 1..{self.MAX_CELLS}, got {cells}")
        self.capacity_ah, self.cells = c, n

    def set_charge(self, soc: float) -> None:
        """A battery at state of charge ``soc`` (0..1) from now on (a swap: the counters restart)."""
        s = float(soc)
        if not 0.0 <= s <= 1.0:
            raise ValueError(f"battery state of charge must be in [0, 1], got {soc}")
        self.soc = s
        self.consumed_ah = self.energy_j = self.current_a = 0.0
        self.overloaded = False

    def open_circuit_v(self) -> float:
        return self.cells * open_circuit_cell_v(self.soc)

    def current_for(self, power_w: float) -> float:
        """The current [A] that delivers ``power_w`` [W] at the terminals now (sets ``overloaded``)."""
        v_oc = self.open_circuit_v()
        r = self.cells * CELL_RESISTANCE_OHM
        p = max(float(power_w), 0.0)
        disc = v_oc * v_oc - 4.0 * r * p
        self.overloaded = disc < 0.0
        if self.overloaded:
            return v_oc / (2.0 * r)
        return 2.0 * p / (v_oc + math.sqrt(disc))  # (V_oc - sqrt(disc)) / 2R without cancellation

    def terminal_v(self, current_a: float | None = None) -> float:
        i = self.current_a if current_a is None else current_a
        return self.open_circuit_v() - self.cells * CELL_RESISTANCE_OHM * i

    def drain(self, power_w: float, dt_s: float) -> None:
        """Draw ``power_w`` [W] (electrical) for ``dt_s`` [s]."""
        i = self.current_for(power_w)
        self.current_a = i
        self.energy_j += i * self.terminal_v(i) * dt_s
        ah = i * dt_s / 3600.0
        self.consumed_ah += ah
        soc = self.soc - ah / self.capacity_ah
        self.soc = soc if soc > 0.0 else 0.0

    def reading(self) -> BatteryReading:
        return BatteryReading(
            self.terminal_v(), self.current_a, self.soc, self.consumed_ah, self.energy_j, self.cells,
            self.capacity_ah, self.overloaded,
        )  # fmt: skip


def electrical_power_w(shaft_power_w: float) -> float:
    """What the battery must deliver [W] for ``shaft_power_w`` [W] at the rotors."""
    return shaft_power_w / ELECTRICAL_EFFICIENCY + AVIONICS_POWER_W
