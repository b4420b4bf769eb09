"""One simulation run, without I/O: the Plant, the SIM_* parameters, timed changes, pause state.

Pure: no sockets, no clocks. Time is an integer count of physics steps, so a change scheduled at
t_s lands on the first physics step boundary with ``t >= t_s`` (exactly t_s when it lies on the
grid, e.g. the paper's mass change at 5 s with a 1 kHz plant), whatever the exchange rate.

:meth:`Session.advance` runs one exchange (``steps_per_exchange`` physics steps), applying due
changes between steps; :meth:`Session.measure` returns what the simulator publishes for the
current state: truth, IMU, magnetometer, barometer and geodetic position.

Sensors (:mod:`simulator.sensors`, the SIM_GYR_* .. SIM_SENS_SEED parameters, ideal by
default): ``Session.sensors`` is the :class:`~simulator.sensors.suite.SensorSuite`; IMU every
exchange, compass and barometer at their rates (``Measurement.fields_updated`` says which are
fresh), a GPS fix (``Measurement.gps``) at SIM_GPS_RATE. Failures are injected with
``session.sensors.inject(unit, type, instance)`` (PX4's MAV_CMD_INJECT_FAILURE codes).

Battery (SIM_BAT_*, :mod:`simulator.physics.battery`): the rotors' shaft energy is summed after
each run of physics steps (the power at its end, held over it: a few multiplications per
exchange); the battery is drained by its mean over each report interval when a report is due
(:meth:`Session.battery_due`, ``BATTERY_REPORT_HZ`` of simulated time) or read
(:meth:`Session.battery_reading`). It never acts on the plant.

Disturbances and failures (:mod:`simulator.disturbances`): turbulence (SIM_WIND_TURB*) and gusts
move the wind once per exchange; SIM_ENGINE_FAIL / SIM_ENGINE_MUL and
:meth:`Session.inject_failure` (MAV_CMD_INJECT_FAILURE, scenario ``failure`` events) scale rotor
thrust. A scenario's ``failure`` and ``gust`` events are scheduled beside its parameter changes
and land on the same step grid, so the processes and the in-process runner fly them identically.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from simulator.disturbances import DISTURBANCE_NAMES, ENGINE_NAMES, Disturbances, FailureResult
from simulator.physics import layout as L
from simulator.physics.battery import Battery, electrical_power_w, rotor_shaft_power_w, wrench_shaft_power_w
from simulator.physics.turbulence import Gust
from simulator.sensors import SENSOR_PARAM_NAMES, GpsReading, SensorSuite
from simulator.sensors.baro import isa_pressure_hpa
from simulator.sim_params import (
    BATTERY_NAMES,
    BATTERY_REPORT_HZ,
    FAILURE_EVENT,
    GUST_EVENT,
    SIM_PARAM_NAMES,
    ParamError,
    apply_to_plant,
    initial_values,
    make_store,
    scheduled_changes,
    speed_factor,
)
from sitl_common import failures
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane
from sitl_common.hil import LAYOUT_IDEAL_WRENCH, LAYOUT_ROTOR_SPEEDS

ACTUATOR_KINDS = ("motors", "ideal-wrench")
# Pending scheduled changes (scenario events + MAV_CMD_USER_1) at most: the schedule is fed from
# the network, so it is bounded; beyond it a change is refused (ParamError) and nothing is queued.
MAX_PENDING_CHANGES = 256
_S_POS, _S_VEL, _S_QUAT, _S_OMEGA = L.S_POS, L.S_VEL, L.S_QUAT, L.S_OMEGA
_O_SF = L.O_SPECIFIC_FORCE
# Truth published for plots (NAMED_VALUE_FLOAT names, <= 10 characters).
TRUTH_NAMES = ("TRUE_MASS", "TETHER_N", "TETHER_ON", "TETH_TAUT", "ON_GROUND", "THRUST_N")


@dataclass(slots=True)
class Measurement:
    """What one exchange publishes. Plain floats; units and frames in the names.

    lat/lon [deg] and alt_m (AMSL) come from the home origin on a local tangent plane
    (``sitl_common.geodesy``).
    """

    time_usec: int
    position_ned_m: list
    velocity_ned_m_s: list
    q_wxyz: list
    omega_frd_rad_s: list
    accel_frd_m_s2: tuple
    gyro_frd_rad_s: tuple
    mag_frd_gauss: tuple
    abs_pressure_hpa: float
    pressure_alt_m: float
    temperature_c: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    airspeed_m_s: float
    tether_tension_n: float  # truth for plots (published as TETHER_N)
    mass_kg: float  # truth for plots (TRUE_MASS)
    fields_updated: int = 0  # HIL_SENSOR bits of the fresh readings (simulator.sensors.suite)
    gps: GpsReading | None = None  # a GPS fix due at this exchange (geodetic), else None


class Session:
    """Plant + SIM_* parameters + scheduled changes + pause, advanced one exchange at a time.

    Args:
        plant: a ``simulator.physics.plant.Plant`` (reset and configured by the caller).
        params: ``ParamStore`` over ``SIM_PARAMS`` (see :func:`simulator.sim_params.make_store`).
        steps_per_exchange: physics steps per exchange (physics rate / exchange rate, integer).
        physics_rate_hz: 1 / plant.dt_s.
        actuator: 'motors' or 'ideal-wrench': which HIL_ACTUATOR_CONTROLS layout is accepted.
        n_motors, max_speed_rad_s: motors layout scaling (controls[i] * max speed).
        changes: initial schedule of (t_s, SIM_* name, value), e.g. the scenario's events.
        home: (lat deg, lon deg, alt m AMSL) of the NED origin.
        hold_s: the pre-roll [s]: the plant is held at rest at its state (no physics step, no
            wind, no battery drain) while time and the sensors run, up to the first exchange at or
            after ``hold_s``; there the session pauses itself (the ground station arms and
            continues). The scenario's t = 0 is then simulated time :attr:`hold_end_s`.

    The sensors read the SIM_GYR_* .. SIM_SENS_SEED parameters of ``params``
    (:mod:`simulator.sensors`); ``session.sensors`` takes failures.
    """

    def __init__(
        self,
        plant,
        params,
        *,
        steps_per_exchange: int,
        physics_rate_hz: float,
        actuator: str = "motors",
        n_motors: int = 4,
        max_speed_rad_s: float = 1.0,
        changes: Iterable[tuple[float, str, object]] = (),  # value: a number, or a failure / gust event
        home=DEFAULT_HOME,
        hold_s: float = 0.0,
    ):
        if actuator not in ACTUATOR_KINDS:
            raise ValueError(f"actuator must be one of {ACTUATOR_KINDS}, got {actuator!r}")
        if steps_per_exchange < 1:
            raise ValueError("steps_per_exchange must be >= 1")
        self.plant = plant
        self.params = params
        self.steps_per_exchange = int(steps_per_exchange)
        self.physics_rate_hz = float(physics_rate_hz)
        self.actuator = actuator
        self.n_motors = int(n_motors)
        self.max_speed_rad_s = float(max_speed_rad_s)
        self.home = tuple(float(h) for h in home)
        self._ltp = LocalTangentPlane.at(self.home)
        self.sensors = SensorSuite(params, self.physics_rate_hz, self.steps_per_exchange, self.home)
        self.step_index = 0
        self.paused = False
        # the pre-roll ends on the exchange grid: a whole number of exchanges
        self._hold_end = hold_end_step(hold_s, physics_rate_hz, steps_per_exchange)
        self.speed = speed_factor(params)
        self._schedule: list = []  # heap of (step, seq, name, value)
        self._seq = itertools.count()
        self._layout_warned = False
        self.messages: list[str] = []  # for the operator (STATUSTEXT); the loop drains it
        airframe = plant.vehicle.airframe
        self._c_t, self._c_m = float(airframe.thrust_coefficient), float(airframe.moment_coefficient)
        self._g = float(plant.vehicle.gravity_m_s2)
        self.battery = Battery(float(params["SIM_BAT_CAP_AH"]), int(params["SIM_BAT_CELLS"]), params["SIM_BAT_START"])
        self.battery_on = bool(params["SIM_BAT_ENABLE"])
        self._battery_steps = max(1, int(round(self.physics_rate_hz / BATTERY_REPORT_HZ)))
        self._next_battery_step = 0
        self._shaft_j = 0.0  # rotor shaft energy since the battery was last drained [J]
        self._battery_step = 0  # the physics step it was last drained at
        apply_to_plant(plant, params)
        self.disturbances = Disturbances(plant, params, actuator)
        self._refresh_wind()
        for t_s, name, value in changes:
            self.schedule(name, value, t_s)
        self._apply_due()
        self.zero_actuators()

    # --- time ----------------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        return self.step_index / self.physics_rate_hz

    @property
    def time_usec(self) -> int:
        return int(round(self.step_index * 1e6 / self.physics_rate_hz))

    @property
    def exchange_period_s(self) -> float:
        return self.steps_per_exchange / self.physics_rate_hz

    @property
    def hold_end_s(self) -> float:
        """Simulated time at which the pre-roll ends (0: none): the scenario's t = 0."""
        return self._hold_end / self.physics_rate_hz

    @property
    def holding(self) -> bool:
        return self.step_index < self._hold_end

    def set_paused(self, paused: bool) -> None:
        self.paused = bool(paused)

    def advance(self) -> bool:
        """Run one exchange of physics unless paused; due changes land between steps."""
        if self.paused:
            return False
        if self.step_index < self._hold_end:  # pre-roll: time runs, the vehicle is held
            self.step_index += self.steps_per_exchange
            self._apply_due()
            if self.step_index >= self._hold_end:
                self.paused = True
                self.messages.append(f"pre-roll done at t = {self.t_s:g} s: paused, waiting to continue")
            return True
        target = self.step_index + self.steps_per_exchange
        dist = self.disturbances
        if dist.active:
            dist.exchange(self.t_s, self.exchange_period_s, self.plant.velocity_ned_m_s())
            self._wind = dist.wind
        while self.step_index < target:
            next_change = self._schedule[0][0] if self._schedule else target
            n = min(target, next_change) - self.step_index
            if n > 0:
                try:
                    self.plant.step(n)
                except FloatingPointError as exc:
                    # Dead physics cannot go on; freeze time and say why, keep the process up.
                    self.paused = True
                    self.messages.append(f"physics diverged, simulation paused: {exc}"[:200])
                    return False
                self.step_index += n
                if self.battery_on:
                    self._shaft_j += self._shaft_power_w() * (n / self.physics_rate_hz)
            self._apply_due()
        return True

    # --- parameters ----------------------------------------------------------------------
    def set_param(self, name: str, value) -> float:
        """Validate, store and apply one SIM_* value now; ParamError (unchanged) if rejected."""
        old = self.params[name]
        v = self.params.set(name, value)
        try:
            self._on_changed(name)
        except ValueError as exc:  # the Plant refused it (e.g. a constraint tether shorter than |x|)
            self.params.set(name, old)
            raise ParamError(f"{name} = {v:g} refused by the physics: {exc}") from None
        return v

    def schedule(self, name: str, value, t_s: float) -> int:
        """Apply ``name = value`` at the first physics step boundary with t >= t_s.

        Validated now (ParamError names what is wrong, nothing is scheduled). NaN t_s = now.
        At most MAX_PENDING_CHANGES changes wait at a time (ParamError beyond).
        ``name`` may also be FAILURE_EVENT (value (unit, type, instance), by number) or
        GUST_EVENT (value a Gust; its t0_s becomes the step's time).
        Returns the physics step index at which it applies.
        """
        if name == FAILURE_EVENT:
            failures.parse_request(*value)
        elif name == GUST_EVENT:
            if not isinstance(value, Gust):
                raise ParamError(f"a gust must be a Gust, got {value!r}")
        else:
            self.params.spec(name).validate(value)
        t_s = float(t_s)
        if math.isnan(t_s):
            self._apply_change(name, value)
            return self.step_index
        if not math.isfinite(t_s) or t_s < 0.0:
            raise ParamError(f"{name}: time {t_s} s is not a finite time >= 0")
        # Snap to the grid within float32 precision: T arrives as a float32 COMMAND_LONG param
        # (0.1 s is 0.10000000149 s), and 5.0 s * 1 kHz must not become step 5001.
        x = t_s * self.physics_rate_hz
        step = math.ceil(x - (1e-6 + 1e-7 * abs(x)))
        if step < self.step_index:
            raise ParamError(f"{name}: time {t_s:g} s is in the past (now {self.t_s:g} s)")
        if len(self._schedule) >= MAX_PENDING_CHANGES:
            raise ParamError(f"{name}: {MAX_PENDING_CHANGES} changes already pending, no more until some apply")
        heapq.heappush(self._schedule, (step, next(self._seq), name, value))
        if step == self.step_index:
            self._apply_due()
        return step

    def _apply_due(self) -> None:
        while self._schedule and self._schedule[0][0] <= self.step_index:
            _, _, name, value = heapq.heappop(self._schedule)
            try:
                self._apply_change(name, value)
            except ParamError as exc:  # valid when scheduled, refused by the physics now
                self.messages.append(f"scheduled change at t = {self.t_s:g} s failed: {exc}")

    def _apply_change(self, name: str, value) -> None:
        if name == FAILURE_EVENT:
            res = self.inject_failure(*failures.parse_request(*value))
            if not res.accepted:
                raise ParamError(res.text)
        elif name == GUST_EVENT:
            g = Gust(self.t_s, value.duration_s, value.amplitude_ned_m_s)
            try:
                self.disturbances.add_gust(g, self.t_s)
            except ValueError as exc:
                raise ParamError(f"gust refused: {exc}") from None
            self._wind = self.disturbances.wind
            self.messages.append(f"gust at t = {self.t_s:g} s for {g.duration_s:g} s")
        else:
            self.set_param(name, value)

    def inject_failure(self, unit: int, ftype: int, instance: int) -> FailureResult:
        """Apply one MAV_CMD_INJECT_FAILURE (integers, ``sitl_common.failures.parse_request``)
        now: motors here, sensor units in ``self.sensors`` when the session has a sensor suite.
        An applied one is recorded in ``disturbances.injections`` and told to the operator."""
        res = self.disturbances.inject(unit, ftype, instance, self.t_s, self.sensors)
        if res.accepted:
            self.messages.append(res.text)
        return res

    def _on_changed(self, name: str) -> None:
        if name == "SIM_SPEED":
            self.speed = speed_factor(self.params)
        elif name in BATTERY_NAMES:
            self._settle_battery()  # what was drawn so far, from the battery as it was
            p = self.params
            if name == "SIM_BAT_START":
                self.battery.set_charge(float(p[name]))
            elif name != "SIM_BAT_ENABLE":
                self.battery.configure(float(p["SIM_BAT_CAP_AH"]), int(p["SIM_BAT_CELLS"]))
            self.battery_on = bool(p["SIM_BAT_ENABLE"])
        elif name in SENSOR_PARAM_NAMES:
            self.sensors.configure(self.params)
        elif name in DISTURBANCE_NAMES:
            self.disturbances.on_param(name, self.t_s)
            self._wind = self.disturbances.wind
            if name in ENGINE_NAMES:  # a failure by parameter: on record as the injected ones
                p = self.params
                what = f"SIM_ENGINE_FAIL {int(p['SIM_ENGINE_FAIL'])} x{float(p['SIM_ENGINE_MUL']):g}"  # < 50 chars
                self.disturbances.injections.append((self.t_s, what))
                self.messages.append(f"failure injected: {what}")
        else:
            apply_to_plant(self.plant, self.params, (name,))
            if name.startswith("SIM_WIND_"):
                self._refresh_wind()

    def _refresh_wind(self) -> None:
        # measure() runs every exchange: the airspeed's wind is cached, not read from the store
        self._wind = self.disturbances.push_wind(self.t_s)

    # --- battery -------------------------------------------------------------------------
    def _shaft_power_w(self) -> float:
        plant = self.plant
        if self.actuator == "motors":
            return rotor_shaft_power_w(plant.rotor_speeds(), self._c_m)
        return wrench_shaft_power_w(plant.commanded_thrust_n(), self.n_motors, self._c_t, self._c_m)

    def _settle_battery(self) -> None:
        """Drain the battery by the mean electrical power since it was last drained."""
        dt_s = (self.step_index - self._battery_step) / self.physics_rate_hz
        self._battery_step = self.step_index
        if dt_s > 0.0 and self.battery_on:
            self.battery.drain(electrical_power_w(self._shaft_j / dt_s), dt_s)
        self._shaft_j = 0.0

    def battery_reading(self):
        """The battery now (:class:`simulator.physics.battery.BatteryReading`)."""
        self._settle_battery()
        return self.battery.reading()

    def battery_due(self) -> bool:
        """A battery report is due now (on the BATTERY_REPORT_HZ grid of simulated time, the
        battery on); the grid moves on."""
        if not self.battery_on or self.step_index < self._next_battery_step:
            return False
        steps = self._battery_steps
        self._next_battery_step = (self.step_index // steps + 1) * steps
        return True

    @property
    def pending_changes(self) -> int:
        return len(self._schedule)

    # --- actuators -----------------------------------------------------------------------
    def zero_actuators(self) -> None:
        """Motors stopped / zero wrench."""
        if self.actuator == "motors":
            self.plant.command_motors([0.0] * self.n_motors)
        else:
            self.plant.command_wrench(0.0, [0.0, 0.0, 0.0])

    def apply_actuators(self, controls: Sequence[float], layout: str) -> str | None:
        """Apply one HIL_ACTUATOR_CONTROLS ``controls`` array in the given layout
        (``sitl_common.hil.layout_of`` its flags):

        rotor speeds: speed_i = controls[i] [rad/s]; normalised (PX4): speed_i = controls[i] *
        this vehicle's maximum speed; both clipped to the rotor limits by the Plant; ideal
        wrench: controls[0] = thrust [N] along -z body, controls[1:4] = torque FRD [N m].
        A layout that does not match the configured actuator, or a non-finite value, applies zero
        thrust; the first such command of an episode returns a message saying why (else None).
        """
        wrench = self.actuator == "ideal-wrench"
        problem = None
        if (layout == LAYOUT_IDEAL_WRENCH) != wrench:
            problem = f"{layout} layout, {self.actuator} actuator: zero thrust"
        else:
            n = 4 if wrench else self.n_motors
            used = controls[:n]
            total = sum(used) if len(used) == n else math.nan
            # one finiteness check per exchange; only a failed sum looks at each value
            if total - total != 0.0 and (len(used) < n or not all(math.isfinite(c) for c in used)):
                problem = "non-finite actuator controls: zero thrust"
        if problem is not None:
            self.zero_actuators()
            if self._layout_warned:
                return None
            self._layout_warned = True
            return problem
        self._layout_warned = False
        if wrench:
            self.plant.command_wrench(float(controls[0]), [float(controls[1]), float(controls[2]), float(controls[3])])
        elif layout == LAYOUT_ROTOR_SPEEDS:
            self.plant.command_motors(used)
        else:
            m = self.max_speed_rad_s
            self.plant.command_motors([float(c) * m for c in used])
        return None

    # --- publishing ----------------------------------------------------------------------
    def measure(self) -> Measurement:
        s, o = self.plant.values()  # plain floats: no snapshot of read-only arrays per exchange
        p = s[_S_POS : _S_POS + 3]
        v = s[_S_VEL : _S_VEL + 3]
        q = s[_S_QUAT : _S_QUAT + 4]
        w = s[_S_OMEGA : _S_OMEGA + 3]
        f = o[_O_SF : _O_SF + 3]
        if self._hold_end and self.step_index <= self._hold_end:
            # held (by a hand, a stand) up to its release at the scenario's t = 0: what the IMU feels
            f = _at_rest_specific_force(q, self._g)
        alt = self.home[2] - p[2]
        sens = self.sensors
        sens.sample(self.step_index, self.t_s, f, w, q, alt, p, v)
        pressure, pressure_alt, temperature = sens.baro
        wn, we, wd = self._wind
        airspeed = math.sqrt((v[0] - wn) ** 2 + (v[1] - we) ** 2 + (v[2] - wd) ** 2)
        lat, lon, _ = self._ltp.to_geodetic(p[0], p[1], p[2])
        return Measurement(
            self.time_usec, p, v, q, w, sens.accel, sens.gyro, sens.mag, pressure, pressure_alt, temperature, lat,
            lon, alt, airspeed, o[L.O_TENSION], self.plant.mass_kg, sens.fields_updated, sens.gps,
        )  # fmt: skip

    def truth(self) -> tuple[tuple[str, float], ...]:
        """(name, value) pairs of TRUTH_NAMES for plots: true mass [kg], tether tension [N],
        tether attached (0/1), tether taut (0/1), resting on the ground (0/1), total thrust [N]."""
        st = self.plant.state
        return (
            ("TRUE_MASS", float(st.mass_kg)),
            ("TETHER_N", float(st.tether_tension_n)),
            ("TETHER_ON", 0.0 if int(self.params["SIM_TETHER"]) == 0 else 1.0),
            ("TETH_TAUT", 1.0 if st.tether_taut else 0.0),
            ("ON_GROUND", 1.0 if st.on_ground else 0.0),
            ("THRUST_N", float(st.thrust_n)),
        )


def hold_end_step(hold_s: float, physics_rate_hz: float, steps_per_exchange: int) -> int:
    """The physics step at which a pre-roll of ``hold_s`` ends: the first exchange at or after it."""
    return steps_per_exchange * math.ceil(round(hold_s * physics_rate_hz, 6) / steps_per_exchange)


def _at_rest_specific_force(q, g: float) -> tuple[float, float, float]:
    """R^T (0, 0, -g): the specific force [m/s^2, FRD] of a body at rest with attitude q [w,x,y,z]."""
    w, x, y, z = q
    # the third row of R (body -> NED), times -g
    return (-g * 2.0 * (x * z - w * y), -g * 2.0 * (y * z + w * x), -g * (1.0 - 2.0 * (x * x + y * y)))


def create_session(
    vehicle,
    scenario=None,
    *,
    rate_hz: float = 250.0,
    physics_rate_hz: float = 1000.0,
    speed: float = 0.0,
    home=DEFAULT_HOME,
    sensors: dict[str, float] | None = None,
) -> Session:
    """Build the Plant and the Session for a vehicle and an optional scenario.

    Without a scenario: landed at the NED origin, ground on, motors stopped, no drag/tether/wind.
    ``sensors``: SIM_* sensor values over the scenario's (e.g. ``sitl-sim --sensors realistic``).
    A scenario's ``preroll_s`` becomes the session's hold; its events move by it (scenario time
    t is simulated time ``session.hold_end_s + t``).
    Raises ValueError when physics_rate_hz / rate_hz is not a positive integer.
    """
    from simulator.physics.plant import Plant

    ratio = physics_rate_hz / rate_hz
    steps = int(round(ratio))
    if rate_hz <= 0 or physics_rate_hz <= 0 or steps < 1 or abs(ratio - steps) > 1e-9 * ratio:
        raise ValueError(
            f"physics rate {physics_rate_hz:g} Hz must be an integer multiple of the exchange rate {rate_hz:g} Hz"
        )
    plant = Plant(vehicle, rate_hz=physics_rate_hz)
    actuator = "motors"
    hold_s = 0.0
    if scenario is None:
        plant.reset(position_ned_m=(0.0, 0.0, 0.0))
        changes = []
    else:
        init = scenario.initial
        plant.reset(
            position_ned_m=init.position_ned_m,
            velocity_ned_m_s=init.velocity_ned_m_s,
            q_wxyz=init.q_wxyz,
            omega_frd_rad_s=init.omega_frd_rad_s,
        )
        actuator = scenario.actuator
        # the scenario's clock starts after the pre-roll: its events move with it
        hold_s = hold_end_step(scenario.preroll_s, physics_rate_hz, steps) / physics_rate_hz
        changes = scheduled_changes(scenario, hold_s)
    plant.set_actuator(actuator)
    values = initial_values(vehicle, scenario, speed)
    values.update(sensors or {})
    store = make_store(values)
    return Session(
        plant,
        store,
        steps_per_exchange=steps,
        physics_rate_hz=physics_rate_hz,
        actuator=actuator,
        n_motors=vehicle.airframe.n_motors,
        max_speed_rad_s=vehicle.motor.max_speed_rad_s,
        changes=changes,
        home=home,
        hold_s=hold_s,
    )


__all__ = [
    "Session",
    "Measurement",
    "create_session",
    "isa_pressure_hpa",
    "TRUTH_NAMES",
    "SIM_PARAM_NAMES",
    "MAX_PENDING_CHANGES",
]
