"""Scenarios: initial state, desired trajectory, environment, actuator and timed events of a run.

Files live in ``config/scenarios/<name>.yaml``; :func:`load_scenario` validates one and returns a
frozen :class:`Scenario` (lengths in m, angles in rad, frames NED / body FRD). The format, every
key with its type, unit, default and limits, is the table :data:`simulator.scenario_schema.FIELDS`,
which this loader takes its keys and limits from and ``docs/scenarios.md`` shows.

A 3x3 attitude must be orthonormal within 2e-3 (eq. (32) is printed to 4 digits): it is
re-orthonormalised (nearest rotation) and stored as a unit quaternion, scalar first, w >= 0.
Every rejection is a :class:`ScenarioError` (a ``ValueError``) reading ``FILE: key: reason``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, cast

import numpy as np

from simulator import scenario_schema as schema
from simulator.physics.turbulence import Gust
from simulator.sensors.params import PRESETS, SCENARIO_KEYS, SENSOR_PARAMS
from simulator.sim_params import SIM_PARAMS
from sitl_common import file_limits
from sitl_common.failures import TYPE_NAMES, UNIT_NAMES
from sitl_common.params import ParamError
from sitl_common.vehicle_config import (
    CONFIG_DIR,
    ConfigError,
    ConfigSection,
    display_name,
    read_config_file,
    readonly,
)

SCENARIO_DIR = CONFIG_DIR / "scenarios"
PAPER_SCENARIOS = ("paper-1", "paper-2a", "paper-2b", "paper-2c", "paper-3")

TRAJECTORY_TYPES = tuple(s.split(":", 1)[1] for s in schema.SECTIONS if s.startswith("trajectory:"))
TETHER_MODELS = schema.field("tether", "model").choices
ACTUATORS = schema.field("", "actuator").choices
ESTIMATORS = schema.field("", "estimator").choices
TetherModel = Literal["constraint", "paper"]  # the TETHER_MODELS (the loader checks a value against them)
Actuator = Literal["motors", "ideal-wrench"]  # the ACTUATORS
Estimator = Literal["truth", "ekf"]  # the ESTIMATORS
EST_TYPES = {"truth": 0, "ekf": 1}  # the autopilot's EST_TYPE of each
TETHER_START_REL_TOL = 1e-6  # as simulator.physics.plant, which rescales a start this close onto the rope
ORTHONORMAL_TOL = 2e-3  # eq. (32)'s matrix is printed to 4 digits: |R^T R - I| ~ 1.4e-5
UNIT_QUATERNION_TOL = 2e-3


class ScenarioError(ConfigError):
    """A scenario was rejected; the message reads ``FILE: key: reason`` (a ConfigError, so a ValueError)."""


_NO_DEFAULT = object()


def _check_keys(sec: ConfigSection, section: str) -> None:
    required, optional = schema.keys(section)
    sec.check_keys(required=required, optional=optional)


DEFAULT_PREROLL_S = 5.0  # with `estimator: ekf`: the EKF converges in ~2-3 s at rest (docs/estimation.md)


def _preroll(top: ConfigSection) -> float:
    """`preroll_s`: DEFAULT_PREROLL_S for an estimator run, 0 for a truth run, unless given."""
    default = DEFAULT_PREROLL_S if top.string("estimator", ESTIMATORS, default="truth") == "ekf" else 0.0
    return _number(top, "", "preroll_s", default)


def _number(sec: ConfigSection, section: str, key: str, default=_NO_DEFAULT) -> float:
    """A number with the table's limits."""
    f = schema.field(section, key)
    defaults = () if default is _NO_DEFAULT else (default,)
    return sec.number(key, *defaults, gt=f.gt, ge=f.ge, le=f.le)


def _vector(sec: ConfigSection, section: str, key: str, default=_NO_DEFAULT) -> np.ndarray:
    """3 numbers, each within the table's limits."""
    f = schema.field(section, key)
    if default is not _NO_DEFAULT and not sec.has(key):
        return default
    v = sec.numbers(key, 3)
    unit = f" {f.unit}" if f.unit else ""
    for i, x in enumerate(v):
        for bad, rule in (
            (f.ge is not None and x < f.ge, f">= {f.ge if f.ge is None else format(f.ge, 'g')}"),
            (f.le is not None and x > f.le, f"<= {f.le if f.le is None else format(f.le, 'g')}"),
        ):  # a limit may be None (only one side given)
            if bad:
                raise ConfigError(f"{sec.file}: {sec.key_path(key)}[{i}]: must be {rule}{unit}, got {x:g}{unit}")
    return v


@dataclass(frozen=True)
class InitialState:
    """State at t = 0: NED position [m] and velocity [m/s], q body -> NED [w,x,y,z], FRD rates."""

    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    q_wxyz: np.ndarray
    omega_frd_rad_s: np.ndarray


@dataclass(frozen=True)
class TrajectorySpec:
    """Desired trajectory.

    ``circle``: x_d(t) = center_ned_m + radius_m [cos(w t), sin(w t), 0], w = omega_rad_s
    (eq. (29)/(30)); ``position_ned_m`` is None. ``hold``: x_d = position_ned_m (eq. (32));
    radius_m, omega_rad_s, center_ned_m are None. ``figure8``, ``lissajous``, ``min_snap``: the
    curves of :mod:`autopilot.laws.trajectory_shapes` from the fields named for them (the others
    None). yaw_rad: heading of b_1d from north (0: b_1d = [1, 0, 0]).
    """

    type: Literal["circle", "hold", "figure8", "lissajous", "min_snap"]
    radius_m: float | None
    omega_rad_s: float | None
    center_ned_m: np.ndarray | None
    position_ned_m: np.ndarray | None
    yaw_rad: float = 0.0
    amplitude_m: float | None = None  # figure8 (omega_rad_s, center_ned_m too)
    amplitude_ned_m: np.ndarray | None = None  # lissajous (center_ned_m too)
    omega_ned_rad_s: np.ndarray | None = None
    phase_ned_rad: np.ndarray | None = None
    waypoints_ned_m: np.ndarray | None = None  # min_snap: (m, 3) [m] at waypoint_t_s (m,) [s]
    waypoint_t_s: np.ndarray | None = None


@dataclass(frozen=True)
class TetherSpec:
    """Tether of length_m [m]; model 'constraint' (physical, slack allowed) or 'paper' (eq. 6)."""

    length_m: float
    model: TetherModel


@dataclass(frozen=True)
class TurbulenceSpec:
    """Dryden turbulence: intensity sigma [m/s], length scale L [m], seed."""

    intensity_m_s: float
    length_scale_m: float
    seed: int


@dataclass(frozen=True)
class Environment:
    """drag: (mu1 [N s/m], mu2 [N s^2/m^2]) of eq. (4), or None; tether or None; wind [m/s];
    turbulence or None."""

    drag: tuple[float, float] | None
    tether: TetherSpec | None
    wind_ned_m_s: np.ndarray
    ground: bool
    turbulence: TurbulenceSpec | None = None
    com_offset_frd_m: np.ndarray | None = None  # centre of mass from the rotors' centre, body FRD [m]


@dataclass(frozen=True)
class Event:
    """Changes applied at t_s [s]; None = unchanged. tether 'off' removes the tether;
    ``drag: off`` in a file gives drag (0, 0)."""

    t_s: float
    mass_kg: float | None = None
    drag: tuple[float, float] | None = None
    wind_ned_m_s: np.ndarray | None = None
    tether: TetherSpec | None | Literal["off"] = None
    set: tuple[tuple[str, float], ...] | None = None  # SIM_* (name, value) pairs, validated
    failure: tuple[int, int, int] | None = None  # (unit, type, instance) as MAV_CMD_INJECT_FAILURE
    gust: Gust | None = None  # its t0_s is the event's t_s


@dataclass(frozen=True)
class Scenario:
    """One run. events are sorted by t_s (stable); source is the absolute path of the file."""

    name: str
    duration_s: float
    initial: InitialState
    trajectory: TrajectorySpec
    environment: Environment
    actuator: Actuator
    events: tuple[Event, ...]
    source: str
    sensors: tuple[tuple[str, float], ...] = ()  # (SIM_* sensor name, value) of `sensors:`; () = ideal
    estimator: Estimator = "truth"  # the autopilot's EST_TYPE: EST_TYPES[estimator]
    preroll_s: float = 0.0  # held at `initial` this long before t = 0 (simulator.session.Session.hold)


# ---------------------------------------------------------------------------------------------
# Attitude conversions (pure; scalar-first quaternions, body -> NED)
# ---------------------------------------------------------------------------------------------


def nearest_rotation(matrix: np.ndarray) -> np.ndarray:
    """The rotation matrix closest (Frobenius) to ``matrix``, via SVD; det(matrix) must be > 0."""
    u, _, vt = np.linalg.svd(np.asarray(matrix, dtype=float))
    return u @ vt


def rotation_to_quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion [w, x, y, z] (w >= 0) of a rotation matrix (Shepperd's method)."""
    r = np.asarray(rotation, dtype=float)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    # Pivot on the largest of w, x, y, z so the square root never takes a small argument.
    pivot = int(np.argmax([trace, r[0, 0], r[1, 1], r[2, 2]]))
    if pivot == 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif pivot == 1:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif pivot == 2:
        s = 2.0 * math.sqrt(1.0 - r[0, 0] + r[1, 1] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 - r[0, 0] - r[1, 1] + r[2, 2])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q_arr = np.array(q)
    q_arr /= np.linalg.norm(q_arr)
    return -q_arr if q_arr[0] < 0.0 else q_arr


def _attitude(sec: ConfigSection, key: str) -> np.ndarray:
    """'identity', 3x3 rows of R (body -> NED) or [w, x, y, z] -> unit quaternion, w >= 0."""
    value = sec.raw(key, "identity")
    if value == "identity":
        return np.array([1.0, 0.0, 0.0, 0.0])
    if isinstance(value, list) and len(value) == 4:
        q = sec.numbers(key, 4)
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > UNIT_QUATERNION_TOL:
            sec.fail(
                key,
                f"quaternion [w, x, y, z] must have unit norm (within {UNIT_QUATERNION_TOL:g}), got norm {norm:.6g}",
            )
        q = q / norm
        return -q if q[0] < 0.0 else q
    if isinstance(value, list) and len(value) == 3:
        r = sec.matrix(key, (3, 3))
        err = float(np.max(np.abs(r.T @ r - np.eye(3))))
        if err > ORTHONORMAL_TOL:
            sec.fail(
                key, f"rotation matrix must be orthonormal within {ORTHONORMAL_TOL:g} (max |R^T R - I| = {err:.3g})"
            )
        if np.linalg.det(r) <= 0.0:
            sec.fail(key, "rotation matrix must have determinant +1 (got a reflection)")
        return rotation_to_quat(nearest_rotation(r))
    sec.fail(
        key, f"must be 'identity', 3 rows of 3 numbers (R body -> NED) or a quaternion [w, x, y, z], got {value!r}"
    )


# ---------------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------------


def _initial(sec: ConfigSection) -> InitialState:
    _check_keys(sec, "initial")
    zero = np.zeros(3)
    return InitialState(
        position_ned_m=readonly(sec.numbers("position_ned", 3)),
        velocity_ned_m_s=readonly(sec.numbers("velocity_ned", 3, default=zero)),
        q_wxyz=readonly(_attitude(sec, "attitude")),
        omega_frd_rad_s=readonly(sec.numbers("omega_frd", 3, default=zero)),
    )


# min_snap: the polynomial is one dense (8 (m - 1))^2 linear system; 100 points solve in milliseconds
MAX_WAYPOINTS = 100


def _trajectory(sec: ConfigSection) -> TrajectorySpec:
    kind = sec.string("type", TRAJECTORY_TYPES)
    _check_keys(sec, f"trajectory:{kind}")
    if kind == "circle":
        omega = _number(sec, "trajectory:circle", "omega_rad_s")
        if omega == 0.0:
            sec.fail("omega_rad_s", "must be non-zero (use type: hold for a fixed point)")
        return TrajectorySpec(
            type="circle",
            radius_m=_number(sec, "trajectory:circle", "radius_m"),
            omega_rad_s=omega,
            center_ned_m=readonly(sec.numbers("center_ned", 3, default=np.zeros(3))),
            position_ned_m=None,
            yaw_rad=sec.number("yaw_rad", 0.0),
        )
    if kind == "figure8":
        omega = _number(sec, "trajectory:figure8", "omega_rad_s")
        if omega == 0.0:
            sec.fail("omega_rad_s", "must be non-zero")
        return TrajectorySpec(
            type="figure8", radius_m=None, omega_rad_s=omega, position_ned_m=None, yaw_rad=sec.number("yaw_rad", 0.0),
            center_ned_m=readonly(sec.numbers("center_ned", 3, default=np.zeros(3))),
            amplitude_m=_number(sec, "trajectory:figure8", "amplitude_m"),
        )  # fmt: skip
    if kind == "lissajous":
        return TrajectorySpec(
            type="lissajous", radius_m=None, omega_rad_s=None, position_ned_m=None, yaw_rad=sec.number("yaw_rad", 0.0),
            center_ned_m=readonly(sec.numbers("center_ned", 3, default=np.zeros(3))),
            amplitude_ned_m=readonly(_vector(sec, "trajectory:lissajous", "amplitude_ned")),
            omega_ned_rad_s=readonly(sec.numbers("omega_ned", 3)),
            phase_ned_rad=readonly(sec.numbers("phase_ned", 3, default=np.zeros(3))),
        )  # fmt: skip
    if kind == "min_snap":
        raw = sec.raw("waypoints_ned")
        if not isinstance(raw, list) or not 2 <= len(raw) <= MAX_WAYPOINTS:
            sec.fail("waypoints_ned", f"must be a list of 2 to {MAX_WAYPOINTS} points [n, e, d], got {raw!r}"[:200])
        points = sec.matrix("waypoints_ned", (len(raw), 3))
        times = sec.numbers("waypoint_t_s", len(raw))
        if not np.all(np.diff(times) > 0.0):
            sec.fail("waypoint_t_s", f"must be strictly increasing, got {times.tolist()}")
        return TrajectorySpec(
            type="min_snap", radius_m=None, omega_rad_s=None, center_ned_m=None, position_ned_m=None,
            yaw_rad=sec.number("yaw_rad", 0.0), waypoints_ned_m=readonly(points), waypoint_t_s=readonly(times),
        )  # fmt: skip
    return TrajectorySpec(
        type="hold",
        radius_m=None,
        omega_rad_s=None,
        center_ned_m=None,
        position_ned_m=readonly(sec.numbers("position_ned", 3)),
        yaw_rad=sec.number("yaw_rad", 0.0),
    )


def _is_off(value) -> bool:
    # YAML 1.1 reads a bare `off` as false; 0 must not count as off.
    return value is False or value == "off"


def _drag(sec: ConfigSection, key: str) -> tuple[float, float] | Literal["off"]:
    """{mu1, mu2} of eq. (4) [N s/m], [N s^2/m^2], or 'off'."""
    if _is_off(sec.raw(key)):
        return "off"
    if not isinstance(sec.raw(key), dict):
        sec.fail(key, f"must be off or a mapping {{mu1, mu2}}, got {sec.raw(key)!r}")
    drag = sec.section(key)
    _check_keys(drag, "drag")
    return (_number(drag, "drag", "mu1"), _number(drag, "drag", "mu2"))


def _tether(sec: ConfigSection, key: str) -> TetherSpec | Literal["off"]:
    """{length_m, model} (model default 'constraint'), or 'off'."""
    if _is_off(sec.raw(key)):
        return "off"
    if not isinstance(sec.raw(key), dict):
        sec.fail(key, f"must be off or a mapping {{length_m, model}}, got {sec.raw(key)!r}")
    tether = sec.section(key)
    _check_keys(tether, "tether")
    return TetherSpec(
        length_m=_number(tether, "tether", "length_m"),
        model=cast(TetherModel, tether.string("model", TETHER_MODELS, default="constraint")),
    )


_SIM_SPECS = {spec.name: spec for spec in SIM_PARAMS}


def _turbulence(sec: ConfigSection, key: str) -> TurbulenceSpec | None:
    if _is_off(sec.raw(key)):
        return None
    turb = sec.section(key)
    _check_keys(turb, "turbulence")
    seed = _number(turb, "turbulence", "seed", 0)
    if seed != int(seed):
        turb.fail("seed", f"must be an integer, got {seed:g}")
    return TurbulenceSpec(
        intensity_m_s=_number(turb, "turbulence", "intensity_m_s"),
        length_scale_m=_number(turb, "turbulence", "length_scale_m", 10.0),
        seed=int(seed),
    )


def _set(sec: ConfigSection) -> tuple[tuple[str, float], ...]:
    """{SIM_NAME: value}: every name a simulator parameter, every value within its range."""
    values = sec.section("set")
    if not values.data:
        sec.fail("set", "must name at least one SIM_* parameter")
    out = []
    for name in values.data:
        spec = _SIM_SPECS.get(name)
        if spec is None:
            values.fail(name, f"not a simulator parameter (known: {', '.join(_SIM_SPECS)})")
        raw = values.number(name)
        try:
            out.append((name, float(spec.validate(raw))))
        except ParamError as exc:
            values.fail(name, str(exc))
    return tuple(out)


def _failure(sec: ConfigSection) -> tuple[int, int, int]:
    f = sec.section("failure")
    _check_keys(f, "failure")
    instance = _number(f, "failure", "instance", 0)
    if instance != int(instance):
        f.fail("instance", f"must be an integer, got {instance:g}")
    unit = f.string("unit", tuple(UNIT_NAMES))
    # YAML 1.1 reads a bare `off` as false (the issue's own `type: off`): it means the type off
    ftype = "off" if f.raw("type", None) is False else f.string("type", tuple(TYPE_NAMES))
    return UNIT_NAMES[unit], TYPE_NAMES[ftype], int(instance)


def _gust(sec: ConfigSection, t_s: float) -> Gust:
    g = sec.section("gust")
    _check_keys(g, "gust")
    amp = _vector(g, "gust", "amplitude_ned")
    return Gust(t_s, _number(g, "gust", "duration_s"), (float(amp[0]), float(amp[1]), float(amp[2])))


def _environment(sec: ConfigSection | None) -> Environment:
    """Omitted keys (or `off`) mean: no drag, no tether, no wind, no ground, no turbulence."""
    if sec is None:
        return Environment(drag=None, tether=None, wind_ned_m_s=readonly(np.zeros(3)), ground=False)
    _check_keys(sec, "environment")
    drag = _drag(sec, "drag") if sec.has("drag") else "off"
    tether = _tether(sec, "tether") if sec.has("tether") else "off"
    return Environment(
        drag=None if drag == "off" else drag,
        tether=None if tether == "off" else tether,
        wind_ned_m_s=readonly(_vector(sec, "environment", "wind_ned", default=np.zeros(3))),
        ground=sec.boolean("ground", default=False),
        turbulence=_turbulence(sec, "turbulence") if sec.has("turbulence") else None,
        com_offset_frd_m=readonly(_vector(sec, "environment", "com_offset_frd")) if sec.has("com_offset_frd") else None,
    )


def _event(sec: ConfigSection, duration_s: float) -> Event:
    _check_keys(sec, "events[]")
    changes = schema.keys("events[]")[1]
    if not any(sec.has(k) for k in changes):
        sec.fail(None, f"an event must change at least one of {', '.join(changes)}")
    t_s = sec.number("t_s")
    if not 0.0 <= t_s <= duration_s:
        sec.fail("t_s", f"must be within [0, duration_s] = [0, {duration_s:g}], got {t_s:g}")
    wind = _vector(sec, "events[]", "wind_ned") if sec.has("wind_ned") else None
    drag = _drag(sec, "drag") if sec.has("drag") else None
    return Event(
        t_s=t_s,
        mass_kg=_number(sec, "events[]", "mass_kg") if sec.has("mass_kg") else None,
        drag=(0.0, 0.0) if drag == "off" else drag,
        wind_ned_m_s=None if wind is None else readonly(wind),
        tether=_tether(sec, "tether") if sec.has("tether") else None,
        set=_set(sec) if sec.has("set") else None,
        failure=_failure(sec) if sec.has("failure") else None,
        gust=_gust(sec, t_s) if sec.has("gust") else None,
    )


_SENSOR_SPECS = {s.name: s for s in SENSOR_PARAMS}


def _sensors(top: ConfigSection) -> tuple[tuple[str, float], ...]:
    """`sensors:` as (SIM_* name, value) pairs of every sensor parameter; () when omitted."""
    if not top.has("sensors"):
        return ()
    raw = top.raw("sensors")
    if isinstance(raw, str) and raw in PRESETS:
        return tuple(PRESETS[raw].items())
    if not isinstance(raw, dict):
        top.fail("sensors", f"must be {', '.join(PRESETS)} or a mapping of sensor keys, got {raw!r}")
    sec = top.section("sensors")
    _check_keys(sec, "sensors")
    values = dict(PRESETS[sec.string("base", tuple(PRESETS), default="ideal")])
    for key, name in SCENARIO_KEYS.items():
        if not sec.has(key):
            continue
        if key == "gps":
            values[name] = 1 if sec.boolean(key) else 0
            continue
        v = _number(sec, "sensors", key)
        if _SENSOR_SPECS[name].type == "int" and v != int(v):
            sec.fail(key, f"must be an integer, got {v:g}")
        values[name] = int(v) if _SENSOR_SPECS[name].type == "int" else v
    return tuple(values.items())


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------


def list_scenarios() -> list[str]:
    """Names (file names without .yaml) of the scenarios in config/scenarios, sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """A path (has a separator or ends in .yaml/.yml) as is; a bare name in config/scenarios."""
    text = str(name_or_path)
    is_path = "/" in text or "\\" in text or text.endswith((".yaml", ".yml"))
    if isinstance(name_or_path, Path) or is_path:
        return Path(name_or_path)
    path = SCENARIO_DIR / f"{text}.yaml"
    if not path.is_file():
        raise ScenarioError(
            f"{display_name(path)}: no scenario named {text!r} (known: {', '.join(list_scenarios()) or 'none'})"
        )
    return path


def _check_tether_start(top: ConfigSection, scenario: Scenario) -> None:
    """A constraint tether (anchored at the NED origin) must reach the start: the physics refuses
    it otherwise, later and without naming the file."""
    tether = scenario.environment.tether
    if tether is None or tether.model != "constraint":
        return
    r = float(np.linalg.norm(scenario.initial.position_ned_m))
    if r > tether.length_m * (1.0 + TETHER_START_REL_TOL):
        raise ScenarioError(
            f"{top.file}: environment.tether.length_m: {tether.length_m:g} m is shorter than the start's "
            f"distance from the anchor (the NED origin), |initial.position_ned| = {r:.6g} m"
        )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by name (``'paper-2a'``) or by path.

    Raises:
        ScenarioError: unknown name, unreadable file, bad YAML, unknown/missing keys, wrong types,
            non-finite numbers, out-of-range values, a tether that does not reach the start; the
            message reads ``FILE: key: reason``.
    """
    try:
        path = scenario_path(name_or_path)
        return _build(read_config_file(path), str(path.resolve()), path.stem)
    except ScenarioError:
        raise
    except ConfigError as exc:  # the shared reader's errors, already "FILE: key: reason"
        raise ScenarioError(str(exc)) from None


def scenario_from_mapping(data: dict, shown: str) -> Scenario:
    """A scenario from already parsed file contents (a mapping as YAML gives it), checked as
    :func:`load_scenario` checks a file; messages read ``SHOWN: key: reason``. No file is read
    (the Gymnasium environment builds one per reset)."""
    return _build(ConfigSection(shown, "", data), f"{shown} (in memory)", shown)


def _build(top: ConfigSection, source: str, stem: str) -> Scenario:
    try:
        _check_keys(top, "")
        file_limits.check_scenario(top)  # sizes and magnitudes, before anything is built
        duration_s = _number(top, "", "duration_s")
        events = [_event(e, duration_s) for e in top.sections("events", default=[])]
        scenario = Scenario(
            name=top.string("name", default=stem),
            duration_s=duration_s,
            initial=_initial(top.section("initial")),
            trajectory=_trajectory(top.section("trajectory")),
            environment=_environment(top.section("environment") if top.has("environment") else None),
            actuator=cast(Actuator, top.string("actuator", ACTUATORS, default="motors")),
            events=tuple(sorted(events, key=lambda e: e.t_s)),
            source=source,
            sensors=_sensors(top),
            estimator=cast(Estimator, top.string("estimator", ESTIMATORS, default="truth")),
            preroll_s=_preroll(top),
        )
        _check_tether_start(top, scenario)
        init = scenario.initial
        if scenario.preroll_s > 0.0 and (np.any(init.velocity_ned_m_s) or np.any(init.omega_frd_rad_s)):
            top.fail("preroll_s", "a pre-roll holds the vehicle at rest: the initial velocity and omega must be 0")
    except ScenarioError:
        raise
    except ConfigError as exc:  # the shared reader's errors, already "FILE: key: reason"
        raise ScenarioError(str(exc)) from None
    return scenario
