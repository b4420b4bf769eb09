"""``Plant``: the simulated quadrotor (eq. 1, 4, 5-7) behind a small Python API.

The class is thin: it validates inputs, writes them into the flat parameter array of
``simulator.physics.layout`` and calls the compiled kernels of ``simulator.physics.integrator``
(one call per :meth:`Plant.step`, however many steps). Pure code: no sockets, no clocks; time
is the step count times ``dt_s``.

Defaults after construction: at rest at the NED origin, level, rotors stopped, actuator
'motors', drag off, wind zero, tether off, ground off (scenarios start airborne and opt into
each effect; the simulator process turns the ground on for normal sessions). Every ``set_*``
may be called at any time between steps and takes effect at the next step.

Actuators:
- 'motors': per-rotor speed commands, clipped to [min, max], first-order lag, eq. (7)
  (``simulator.physics.motors``). Thrust is never negative.
- 'ideal-wrench': IDEALISED. The commanded (f, tau) is applied directly, negative f allowed
  (a push along +z body that real rotors cannot make). It exists to reproduce the paper's flip
  figure; results obtained with it are not achievable by the rotor model.

Modelling choices (details in each module's docstring):
- attitude: unit quaternion integrated inside RK4 and renormalised after every step
  (``rigid_body``);
- rotors: exact exponential solution of the first-order lag at every RK4 stage (``motors``);
- tether 'constraint': exact unilateral constraint force with Baumgarte stabilisation, engaged
  per step from the geometry, plus a projection and inelastic catch after each step; 'paper':
  eq. (6) verbatim (``tether``);
- ground: sticky, perfectly inelastic point contact; the vehicle is held while the net force
  presses it into the plane (``ground``).

Every input error raises ``ValueError`` naming what was wrong, before anything changes.
A state that stops being finite during :meth:`Plant.step` raises ``FloatingPointError``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from simulator.physics import layout as L
from simulator.physics.integrator import evaluate_outputs
from simulator.physics.integrator import step as _step_kernel
from simulator.physics.motors import clip_speed_commands
from sitl_common.vehicle_config import VehicleConfig

# Baumgarte rate of the tether constraint as a fraction of the step rate: k = 0.1 / dt is well
# inside RK4's stability region (k dt = 0.1) and removes constraint drift within ~10 steps.
TETHER_STAB_TIMES_DT = 0.1
# How far (relative) outside the tether sphere a reset / set_tether may place the vehicle and
# still be projected onto it rather than rejected.
TETHER_START_REL_TOL = 1e-6
# How far below the ground plane [m] a reset may place the vehicle and still be set on it.
GROUND_START_TOL_M = 1e-6
# A reset quaternion may be off unit norm by this much (float32 sources); it is renormalised.
QUATERNION_NORM_TOL = 1e-3


@dataclass(frozen=True)
class PlantState:
    """A frozen snapshot of the plant at ``t_s``. Arrays are read-only copies.

    Attributes:
        t_s: simulated time [s].
        position_ned_m, velocity_ned_m_s: x, v of the centre of mass, NED, (3,).
        q_wxyz: attitude body FRD -> NED, scalar first, unit, (4,).
        omega_frd_rad_s: angular velocity, body FRD [rad/s], (3,).
        motor_speeds_rad_s: rotor speeds, paper numbering, (n,) (evolve with the lag even
            when the ideal-wrench actuator is selected, but do not act then).
        specific_force_frd_m_s2: what an accelerometer measures, R^T (a - g e3), body FRD (3,).
        acceleration_ned_m_s2: a = v', NED (3,) (zero while resting on the ground).
        thrust_n: f actually applied [N] (along -z body); torque_frd_nm: tau applied (3,).
        tether_tension_n: tether force along -x/|x| [N] (>= 0 for 'constraint'; any sign for
            'paper'; 0 when off or slack); tether_taut: the tether applies a force.
        on_ground: resting on the ground plane. mass_kg: current simulated mass.
    """

    t_s: float
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    q_wxyz: np.ndarray
    omega_frd_rad_s: np.ndarray
    motor_speeds_rad_s: np.ndarray
    specific_force_frd_m_s2: np.ndarray
    acceleration_ned_m_s2: np.ndarray
    thrust_n: float
    torque_frd_nm: np.ndarray
    tether_tension_n: float
    tether_taut: bool
    on_ground: bool
    mass_kg: float


def _vector(value, n: int, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers, got {value!r}") from None
    if arr.shape[0] != n:
        raise ValueError(f"{name} must have {n} entries, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _scalar(value, name: str, minimum: float | None = None, strict: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if minimum is not None and (x <= minimum if strict else x < minimum):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum}, got {x}")
    return x


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


class Plant:
    """The simulated vehicle. See the module docstring for defaults and actuators."""

    def __init__(self, vehicle: VehicleConfig, rate_hz: float = 1000.0):
        rate = _scalar(rate_hz, "rate_hz", 0.0, strict=True)
        self.vehicle = vehicle
        self.rate_hz = rate
        self.dt_s = 1.0 / rate
        self._effectiveness = np.ascontiguousarray(vehicle.airframe.effectiveness(), dtype=np.float64)
        self.n_motors = int(self._effectiveness.shape[1])
        if self.n_motors > L.MAX_ROTORS:
            raise ValueError(f"at most {L.MAX_ROTORS} rotors, the airframe has {self.n_motors}")
        self._min_speed = _scalar(vehicle.motor.min_speed_rad_s, "motor.min_speed_rad_s", 0.0)
        self._max_speed = _scalar(vehicle.motor.max_speed_rad_s, "motor.max_speed_rad_s", self._min_speed)
        self._state = np.zeros(L.state_size(self.n_motors))
        self._params = np.zeros(L.param_size(self.n_motors))
        self._out = np.zeros(L.N_OUTPUTS)
        self._snapshot: PlantState | None = None
        self._t0_s = 0.0

        p = self._params
        p[L.P_DT] = self.dt_s
        p[L.P_GRAVITY] = _scalar(vehicle.gravity_m_s2, "gravity_m_s2", 0.0)
        p[L.P_MOTOR_TAU] = _scalar(vehicle.motor.time_constant_s, "motor.time_constant_s", 0.0)
        p[L.P_TETHER_STAB] = TETHER_STAB_TIMES_DT / self.dt_s
        p[L.P_TETHER_MODEL] = L.TETHER_OFF
        p[L.P_TETHER_LENGTH] = _scalar(vehicle.tether_length_m, "tether_length_m", 0.0, strict=True)
        p[L.P_ACTUATOR] = L.ACTUATOR_MOTORS
        self._mul = L.P_MOTOR_MUL
        p[self._mul : self._mul + L.MAX_ROTORS] = 1.0
        self.set_mass(vehicle.mass_kg, vehicle.inertia_kg_m2)
        self.reset((0.0, 0.0, 0.0))

    # --- time and state ----------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        return self._t0_s + self._state[L.S_STEPS] * self.dt_s

    @property
    def state(self) -> PlantState:
        if self._snapshot is None:
            self._snapshot = self._make_snapshot()
        return self._snapshot

    def values(self) -> tuple[list, list]:
        """The current state as plain floats, for a per-step publisher: (state vector, outputs),
        lists indexed by ``simulator.physics.layout`` (``S_*`` and ``O_*``). The same numbers as
        :attr:`state` (one outputs kernel call, no snapshot of read-only arrays); fresh lists."""
        if self._snapshot is None:  # else the outputs of the snapshot are still in self._out
            evaluate_outputs(self._state, self._params, self._effectiveness, self._out)
        return self._state.tolist(), self._out.tolist()

    def velocity_ned_m_s(self) -> list:
        """v now, NED [m/s], plain floats (the turbulence's convection speed)."""
        return self._state[L.S_VEL : L.S_VEL + 3].tolist()

    def rotor_speeds(self) -> list:
        """The rotor speeds now [rad/s], paper numbering, plain floats (the battery's drain)."""
        return self._state[L.S_MOTOR :].tolist()

    def commanded_thrust_n(self) -> float:
        """The ideal actuator's thrust command [N] (held over the step)."""
        return float(self._params[L.P_WRENCH_CMD])

    def _make_snapshot(self) -> PlantState:
        evaluate_outputs(self._state, self._params, self._effectiveness, self._out)
        # two read-only copies; the fields are views of them (views of read-only arrays stay read-only)
        s = _readonly(self._state)
        o = _readonly(self._out)
        return PlantState(
            t_s=self.t_s,
            position_ned_m=s[L.S_POS : L.S_POS + 3],
            velocity_ned_m_s=s[L.S_VEL : L.S_VEL + 3],
            q_wxyz=s[L.S_QUAT : L.S_QUAT + 4],
            omega_frd_rad_s=s[L.S_OMEGA : L.S_OMEGA + 3],
            motor_speeds_rad_s=s[L.S_MOTOR :],
            specific_force_frd_m_s2=o[L.O_SPECIFIC_FORCE : L.O_SPECIFIC_FORCE + 3],
            acceleration_ned_m_s2=o[L.O_ACCEL : L.O_ACCEL + 3],
            thrust_n=float(o[L.O_THRUST]),
            torque_frd_nm=o[L.O_TORQUE : L.O_TORQUE + 3],
            tether_tension_n=float(o[L.O_TENSION]),
            tether_taut=bool(o[L.O_TAUT] != 0.0),
            on_ground=bool(s[L.S_ON_GROUND] != 0.0),
            mass_kg=float(self._params[L.P_MASS]),
        )

    def reset(
        self,
        position_ned_m: Sequence[float],
        velocity_ned_m_s: Sequence[float] = (0.0, 0.0, 0.0),
        q_wxyz: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        omega_frd_rad_s: Sequence[float] = (0.0, 0.0, 0.0),
        motor_speeds_rad_s: Sequence[float] | None = None,
        t_s: float = 0.0,
    ) -> None:
        """Place the vehicle. Rotor commands are set equal to the (clipped) rotor speeds.

        With the constraint tether on, a start outside the sphere is rejected (within a 1e-6
        relative tolerance it is projected onto it). With the ground on, a start below the plane
        is rejected, and a start on it (not moving up) is resting on the ground (v = omega = 0).
        """
        x = _vector(position_ned_m, 3, "position_ned_m")
        v = _vector(velocity_ned_m_s, 3, "velocity_ned_m_s")
        q = _vector(q_wxyz, 4, "q_wxyz")
        w = _vector(omega_frd_rad_s, 3, "omega_frd_rad_s")
        t0 = _scalar(t_s, "t_s")
        qn = float(np.linalg.norm(q))
        if abs(qn - 1.0) > QUATERNION_NORM_TOL:
            raise ValueError(f"q_wxyz must be a unit quaternion, got norm {qn}")
        if motor_speeds_rad_s is None:
            speeds: np.ndarray | list = np.full(self.n_motors, self._min_speed)
        else:
            speeds = clip_speed_commands(motor_speeds_rad_s, self.n_motors, self._min_speed, self._max_speed)
        p = self._params
        if p[L.P_GROUND_ENABLED] != 0.0 and x[2] > p[L.P_GROUND_Z] + GROUND_START_TOL_M:
            raise ValueError(
                f"position_ned_m z = {x[2]} is below the ground plane z = {p[L.P_GROUND_Z]} (NED, down positive)"
            )
        x = self._checked_tether_start(x, p[L.P_TETHER_MODEL], p[L.P_TETHER_LENGTH], "position_ned_m")

        s = np.zeros_like(self._state)
        s[L.S_POS : L.S_POS + 3] = x
        s[L.S_VEL : L.S_VEL + 3] = v
        s[L.S_QUAT : L.S_QUAT + 4] = q / qn
        s[L.S_OMEGA : L.S_OMEGA + 3] = w
        s[L.S_MOTOR :] = speeds
        self._state[:] = s
        self._t0_s = t0
        p[L.P_MOTOR_CMD :] = speeds
        self._settle_on_ground()
        self._snapshot = None

    def _checked_tether_start(self, x: np.ndarray, model: float, length: float, name: str) -> np.ndarray:
        if model != L.TETHER_CONSTRAINT:
            return x
        r = float(np.linalg.norm(x))
        if r > length * (1.0 + TETHER_START_REL_TOL):
            raise ValueError(f"{name} is {r} m from the tether anchor, outside the tether length {length} m")
        return x * (length / r) if r > length else x

    def _settle_on_ground(self) -> None:
        s, p = self._state, self._params
        if p[L.P_GROUND_ENABLED] == 0.0:
            s[L.S_ON_GROUND] = 0.0
            return
        z_g = p[L.P_GROUND_Z]
        if s[L.S_POS + 2] >= z_g - GROUND_START_TOL_M and s[L.S_VEL + 2] >= 0.0:
            s[L.S_POS + 2] = z_g
            s[L.S_VEL : L.S_VEL + 3] = 0.0
            s[L.S_OMEGA : L.S_OMEGA + 3] = 0.0
            s[L.S_ON_GROUND] = 1.0
        else:
            s[L.S_ON_GROUND] = 0.0

    # --- actuators ---------------------------------------------------------------------------
    @property
    def actuator(self) -> str:
        return "motors" if self._params[L.P_ACTUATOR] == L.ACTUATOR_MOTORS else "ideal-wrench"

    def set_actuator(self, kind: str) -> None:
        """'motors' (eq. 7 rotors) or 'ideal-wrench' (IDEALISED: (f, tau) applied directly)."""
        if kind not in L.ACTUATORS:
            raise ValueError(f"actuator must be one of {sorted(L.ACTUATORS)}, got {kind!r}")
        self._params[L.P_ACTUATOR] = L.ACTUATORS[kind]
        self._snapshot = None

    def command_motors(self, speeds_rad_s: Sequence[float]) -> None:
        """Rotor speed commands [rad/s], paper numbering; clipped to [min, max].

        Held until the next command; act only while the 'motors' actuator is selected.
        """
        self._params[L.P_MOTOR_CMD :] = clip_speed_commands(
            speeds_rad_s, self.n_motors, self._min_speed, self._max_speed
        )

    def command_wrench(self, thrust_n: float, torque_frd_nm: Sequence[float]) -> None:
        """Ideal actuator command: thrust f [N] along -z body (negative allowed), torque FRD [N m].

        IDEALISED (see the module docstring). Held until the next command; acts only while the
        'ideal-wrench' actuator is selected.
        """
        f = _scalar(thrust_n, "thrust_n")
        tau = _vector(torque_frd_nm, 3, "torque_frd_nm")
        p = self._params
        p[L.P_WRENCH_CMD] = f
        p[L.P_WRENCH_CMD + 1 : L.P_WRENCH_CMD + 4] = tau
        if p[L.P_ACTUATOR] != L.ACTUATOR_MOTORS:
            self._snapshot = None

    @property
    def thrust_multipliers(self) -> np.ndarray:
        """Each rotor's thrust (and drag torque) multiplier, paper numbering; 1 = healthy."""
        return self._params[self._mul : self._mul + self.n_motors].copy()

    def set_thrust_multipliers(self, multipliers: Sequence[float]) -> None:
        """Rotor thrust multipliers in [0, 1] (0: no thrust, a stopped or lost propeller; the
        rotor speed still follows its command, so only the wrench changes). Motors actuator only:
        the ideal wrench has no rotors to fail."""
        k = _vector(multipliers, self.n_motors, "thrust multipliers")
        if np.any(k < 0.0) or np.any(k > 1.0):
            raise ValueError(f"thrust multipliers must lie in [0, 1], got {k.tolist()}")
        self._params[self._mul : self._mul + self.n_motors] = k
        self._snapshot = None

    @property
    def com_offset_frd_m(self) -> np.ndarray:
        """Centre of mass relative to the rotors' geometric centre, body FRD [m]."""
        return self._params[L.P_COM_OFS : L.P_COM_OFS + 3].copy()

    def set_com_offset(self, offset_frd_m: Sequence[float]) -> None:
        """Place the centre of mass ``offset_frd_m`` [m] (body FRD) from the rotors' geometric
        centre: the rotor thrust then makes the extra torque ``f [r_y, -r_x, 0]`` about it
        (``simulator.physics.motors``). Motors actuator only: an ideal wrench is applied about the
        centre of mass as commanded. The state stays the centre of mass's; the inertia is unchanged."""
        self._params[L.P_COM_OFS : L.P_COM_OFS + 3] = _vector(offset_frd_m, 3, "offset_frd_m")
        self._snapshot = None

    @property
    def rotational_damping_nm_s_per_rad(self) -> np.ndarray:
        """c of the rotational damping tau_d = -diag(c) omega, body FRD [N m s/rad]."""
        return self._params[L.P_ROT_DAMP : L.P_ROT_DAMP + 3].copy()

    def set_rotational_damping(self, c_frd_nm_s_per_rad: Sequence[float]) -> None:
        """Rotational aerodynamic damping tau_d = -diag(c) omega, c >= 0 per body FRD axis [N m s/rad]
        (``simulator.physics.aerodynamics``; 0 = off, the default)."""
        c = _vector(c_frd_nm_s_per_rad, 3, "rotational damping")
        if np.any(c < 0.0):
            raise ValueError(f"rotational damping must be >= 0, got {c.tolist()}")
        self._params[L.P_ROT_DAMP : L.P_ROT_DAMP + 3] = c
        self._snapshot = None

    @property
    def rotor_inertia_kg_m2(self) -> float:
        return float(self._params[L.P_ROTOR_INERTIA])

    def set_rotor_inertia(self, inertia_kg_m2: float) -> None:
        """Each rotor's inertia about its axis I_P [kg m^2]: gyroscopic and reaction torques
        (``simulator.physics.motors``; 0 = off, the default)."""
        self._params[L.P_ROTOR_INERTIA] = _scalar(inertia_kg_m2, "rotor inertia", 0.0)
        self._snapshot = None

    @property
    def motor_time_constant_s(self) -> float:
        return float(self._params[L.P_MOTOR_TAU])

    def set_motor_time_constant(self, time_constant_s: float) -> None:
        """First-order rotor lag tau [s] (0 = ideal rotors); initially the vehicle file's."""
        self._params[L.P_MOTOR_TAU] = _scalar(time_constant_s, "motor time constant", 0.0)
        self._snapshot = None

    def rotor_thrusts_n(self) -> list:
        """Each rotor's thrust now [N] (c_T k_i w_i^2 at the stored speeds), plain floats: the
        truth a failure test reads."""
        c_t = float(self.vehicle.airframe.thrust_coefficient)
        s, p, n = self._state, self._params, self.n_motors
        if p[L.P_ACTUATOR] != L.ACTUATOR_MOTORS:
            return [math.nan] * n
        return [c_t * float(s[L.S_MOTOR + i]) ** 2 * float(p[self._mul + i]) for i in range(n)]

    # --- vehicle and environment -------------------------------------------------------------
    @property
    def mass_kg(self) -> float:
        return float(self._params[L.P_MASS])

    @property
    def inertia_kg_m2(self) -> np.ndarray:
        return self._params[L.P_INERTIA : L.P_INERTIA + 9].reshape(3, 3).copy()

    def set_mass(self, mass_kg: float, inertia_kg_m2=None) -> None:
        """Simulated mass [kg] (and optionally inertia, body FRD [kg m^2], symmetric positive definite)."""
        m = _scalar(mass_kg, "mass_kg", 0.0, strict=True)
        if inertia_kg_m2 is not None:
            if np.shape(inertia_kg_m2) != (3, 3):
                raise ValueError(f"inertia_kg_m2 must be a 3x3 matrix, got shape {np.shape(inertia_kg_m2)}")
            j = _vector(inertia_kg_m2, 9, "inertia_kg_m2").reshape(3, 3)
            if not np.allclose(j, j.T, rtol=1e-9, atol=1e-12):
                raise ValueError(f"inertia_kg_m2 must be symmetric, got {j.tolist()}")
            if np.min(np.linalg.eigvalsh(j)) <= 0.0:
                raise ValueError(f"inertia_kg_m2 must be positive definite, got {j.tolist()}")
            p = self._params
            p[L.P_INERTIA : L.P_INERTIA + 9] = j.reshape(-1)
            p[L.P_INERTIA_INV : L.P_INERTIA_INV + 9] = np.linalg.inv(j).reshape(-1)
        self._params[L.P_MASS] = m
        self._snapshot = None

    @property
    def drag(self) -> tuple[float, float]:
        return float(self._params[L.P_DRAG_MU1]), float(self._params[L.P_DRAG_MU2])

    def set_drag(self, mu1: float, mu2: float) -> None:
        """Eq. (4) coefficients mu1 [N s/m], mu2 [N s^2/m^2] (0, 0 = no drag)."""
        a = _scalar(mu1, "mu1", 0.0)
        b = _scalar(mu2, "mu2", 0.0)
        self._params[L.P_DRAG_MU1] = a
        self._params[L.P_DRAG_MU2] = b
        self._snapshot = None

    @property
    def wind_ned_m_s(self) -> np.ndarray:
        return self._params[L.P_WIND : L.P_WIND + 3].copy()

    def set_wind(self, wind_ned_m_s: Sequence[float]) -> None:
        """Constant wind velocity, NED [m/s]; drag acts on the airspeed v - wind."""
        self._params[L.P_WIND : L.P_WIND + 3] = _vector(wind_ned_m_s, 3, "wind_ned_m_s")
        self._snapshot = None

    @property
    def tether_model(self) -> str:
        code = self._params[L.P_TETHER_MODEL]
        return next(k for k, c in L.TETHER_MODELS.items() if c == code)

    @property
    def tether_length_m(self) -> float:
        return float(self._params[L.P_TETHER_LENGTH])

    def set_tether(self, model: str, length_m: float | None = None) -> None:
        """Tether anchored at the NED origin: 'off', 'constraint' (physical) or 'paper' (eq. 6).

        ``length_m`` None keeps the current length (initially ``vehicle.tether_length_m``).
        Switching to 'constraint' while the vehicle is outside the sphere is rejected.
        """
        if model not in L.TETHER_MODELS:
            raise ValueError(f"tether model must be one of {sorted(L.TETHER_MODELS)}, got {model!r}")
        p = self._params
        length = p[L.P_TETHER_LENGTH] if length_m is None else _scalar(length_m, "length_m", 0.0, strict=True)
        code = L.TETHER_MODELS[model]
        x = self._state[L.S_POS : L.S_POS + 3].copy()
        x = self._checked_tether_start(x, code, length, "the vehicle")
        self._state[L.S_POS : L.S_POS + 3] = x
        p[L.P_TETHER_MODEL] = code
        p[L.P_TETHER_LENGTH] = length
        self._snapshot = None

    @property
    def ground_enabled(self) -> bool:
        return bool(self._params[L.P_GROUND_ENABLED] != 0.0)

    @property
    def ground_z_ned_m(self) -> float:
        return float(self._params[L.P_GROUND_Z])

    def set_ground(self, enabled: bool, z_ned_m: float = 0.0) -> None:
        """Ground plane at z_ned = z_ned_m (above ground is z < z_ned_m).

        Enabling it while the vehicle is at or below the plane (and not climbing) sets it
        resting on the plane (z clamped, v = omega = 0).
        """
        z = _scalar(z_ned_m, "z_ned_m")
        self._params[L.P_GROUND_ENABLED] = 1.0 if enabled else 0.0
        self._params[L.P_GROUND_Z] = z
        self._settle_on_ground()
        self._snapshot = None

    # --- integration -------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance ``n`` fixed RK4 steps of ``dt_s`` with the commands currently held."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        status = _step_kernel(self._state, self._params, self._effectiveness, int(n))
        self._snapshot = None
        if status != L.STATUS_OK:
            raise FloatingPointError(
                f"plant state became non-finite by t = {self.t_s:.6f} s: {self._state[: L.N_RIGID].tolist()}"
            )
