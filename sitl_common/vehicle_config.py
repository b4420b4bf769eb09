"""Vehicle configuration: the paper's eq. (27) values and every value the paper leaves out.

The YAML lives in ``config/vehicles/``; :func:`load_vehicle` validates it. Every rejection is a
:class:`ConfigError` whose message reads ``<file>: <key>: <what is wrong>``.

:func:`read_config_file` and :class:`ConfigSection` are the validating reader that
``simulator.scenario`` shares; they know nothing about vehicles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml

from sitl_common.airframe import SPIN_CCW, SPIN_CW, Airframe
from sitl_common.file_limits import VEHICLE_LIMITS, FileTooLarge, check_size, check_table

REPO_ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO_ROOT / "config"
DEFAULT_VEHICLE = CONFIG_DIR / "vehicles" / "paper_quad.yaml"


class ConfigError(ValueError):
    """A configuration file was rejected; the message names the file and the key."""


@dataclass(frozen=True)
class MotorConfig:
    """Rotor speed limits [rad/s] and first-order lag time constant [s] (0 = ideal)."""

    max_speed_rad_s: float
    min_speed_rad_s: float
    time_constant_s: float


@dataclass(frozen=True)
class VehicleConfig:
    """One vehicle.

    Attributes:
        mass_kg: m [kg]; inertia_kg_m2: J in body FRD [kg m^2], (3, 3); gravity_m_s2: g.
        airframe: rotor geometry and coefficients (eq. 7); motor: speed limits and lag.
        drag_mu1 [N s/m], drag_mu2 [N s^2/m^2]: eq. (4) coefficients (eq. 31 values).
        tether_length_m: l_t [m]. source: the file it was loaded from.
    """

    name: str
    mass_kg: float
    inertia_kg_m2: np.ndarray
    gravity_m_s2: float
    airframe: Airframe
    motor: MotorConfig
    drag_mu1: float
    drag_mu2: float
    tether_length_m: float
    source: str = "<memory>"


# ---------------------------------------------------------------------------------------------
# The validating reader (shared with simulator.scenario)
# ---------------------------------------------------------------------------------------------

_MISSING = object()


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys (plain PyYAML silently keeps the last one)."""


def _construct_unique_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def display_name(path: Path) -> str:
    """How error messages name a file: relative to the repository when inside it."""
    try:
        return str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def read_config_file(path: str | Path) -> ConfigSection:
    """Parse a YAML file whose top level is a mapping; ConfigError names the file otherwise
    (also for a file above ``sitl_common.file_limits.MAX_FILE_BYTES``, refused unread)."""
    path = Path(path)
    shown = display_name(path)
    try:
        check_size(path, shown)
    except FileTooLarge as exc:
        raise ConfigError(str(exc)) from None
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{shown}: cannot read file: {exc}") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"{shown}: invalid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{shown}: (top level): must be a mapping of keys, got {_describe(data)}")
    return ConfigSection(shown, "", data)


def _describe(value: Any) -> str:
    return "nothing (null)" if value is None else f"{type(value).__name__} {value!r}"


class ConfigSection:
    """One mapping of a config file; remembers the file and key path so errors can name both.

    Readers (``number``, ``numbers``, ``matrix``, ...) take a key of this mapping, validate its value and
    return it converted (floats, float64 arrays); a missing key returns ``default`` when one
    is given and is an error otherwise.
    """

    def __init__(self, file: str, prefix: str, data: dict):
        self.file = file
        self.prefix = prefix
        self.data = data

    # -- errors and key paths ------------------------------------------------------------------
    def key_path(self, key: str | int | None = None) -> str:
        if key is None:
            return self.prefix or "(top level)"
        if isinstance(key, int):
            return f"{self.prefix}[{key}]"
        return f"{self.prefix}.{key}" if self.prefix else str(key)

    def fail(self, key: str | int | None, message: str) -> NoReturn:
        raise ConfigError(f"{self.file}: {self.key_path(key)}: {message}")

    def check_keys(self, required: Sequence[str], optional: Sequence[str] = ()) -> None:
        """Reject unknown keys and missing required ones."""
        allowed = list(required) + list(optional)
        for key in self.data:
            if key not in allowed:
                self.fail(key, f"unknown key (allowed: {', '.join(allowed)})")
        for key in required:
            if key not in self.data:
                self.fail(key, "missing required key")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = _MISSING) -> Any:
        if key not in self.data:
            if default is _MISSING:
                self.fail(key, "missing required key")
            return default
        return self.data[key]

    # -- typed readers -------------------------------------------------------------------------
    def section(self, key: str) -> ConfigSection:
        value = self.raw(key)
        if not isinstance(value, dict):
            self.fail(key, f"must be a mapping of keys, got {_describe(value)}")
        return ConfigSection(self.file, self.key_path(key), value)

    def sections(self, key: str, default: Any = _MISSING) -> list[ConfigSection]:
        """A list of mappings (e.g. events)."""
        if key not in self.data and default is not _MISSING:
            return default
        value = self.raw(key)
        if not isinstance(value, list):
            self.fail(key, f"must be a list, got {_describe(value)}")
        out = []
        base = self.key_path(key)
        for i, item in enumerate(value):
            if not isinstance(item, dict):
                raise ConfigError(f"{self.file}: {base}[{i}]: must be a mapping of keys, got {_describe(item)}")
            out.append(ConfigSection(self.file, f"{base}[{i}]", item))
        return out

    def string(self, key: str, choices: Sequence[str] | None = None, default: Any = _MISSING) -> str:
        if key not in self.data and default is not _MISSING:
            return default
        value = self.raw(key)
        return _check_string(value, choices, lambda m: self.fail(key, m))

    def boolean(self, key: str, default: Any = _MISSING) -> bool:
        if key not in self.data and default is not _MISSING:
            return default
        value = self.raw(key)
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, got {_describe(value)}")
        return value

    def number(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
    ) -> float:
        """A finite real number (YAML int or float; bools and strings are rejected)."""
        if key not in self.data and default is not _MISSING:
            return default
        value = self.raw(key)
        v = _check_number(value, lambda m: self.fail(key, m))
        if gt is not None and not v > gt:
            self.fail(key, f"must be > {gt:g}, got {v:g}")
        if ge is not None and not v >= ge:
            self.fail(key, f"must be >= {ge:g}, got {v:g}")
        if le is not None and not v <= le:
            self.fail(key, f"must be <= {le:g}, got {v:g}")
        return v

    def numbers(self, key: str, length: int | None = None, default: Any = _MISSING) -> np.ndarray:
        """A list of finite numbers as a float64 array; ``length`` None means any length >= 1."""
        if key not in self.data and default is not _MISSING:
            return default
        value = self.raw(key)
        return _check_numbers(value, length, self.file, self.key_path(key))

    def matrix(self, key: str, shape: tuple[int, int]) -> np.ndarray:
        """A list of rows of finite numbers, as a float64 array of ``shape``."""
        value = self.raw(key)
        rows, cols = shape
        base = self.key_path(key)
        if (
            not isinstance(value, (list, tuple))
            or len(value) != rows
            or not all(isinstance(row, (list, tuple)) for row in value)
        ):
            self.fail(key, f"must be a list of {rows} rows of {cols} numbers, got {value!r}")
        return np.stack([_check_numbers(row, cols, self.file, f"{base}[{i}]") for i, row in enumerate(value)])


def _check_string(value: Any, choices: Sequence[str] | None, fail) -> str:
    if not isinstance(value, str) or not value:
        fail(f"must be a non-empty string, got {_describe(value)}")
    if choices is not None and value not in choices:
        fail(f"must be one of {', '.join(choices)}, got {value!r}")
    return value


def _check_number(value: Any, fail) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
            except ValueError:
                pass
            else:
                # PyYAML (YAML 1.1) reads 1e-5 as a string: it wants a dot and a signed exponent.
                hint = (
                    " (YAML 1.1 reads exponents without a dot or sign as text: write 1.0e-5)"
                    if "e" in value.lower()
                    else " (write numbers unquoted)"
                )
        fail(f"must be a number, got {_describe(value)}{hint}")
    v = float(value)
    if not math.isfinite(v):
        fail(f"must be finite, got {v}")
    return v


def _check_numbers(value: Any, length: int | None, file: str, key: str) -> np.ndarray:
    def fail(message, where=key):
        raise ConfigError(f"{file}: {where}: {message}")

    if not isinstance(value, (list, tuple)):
        want = f"{length} numbers" if length is not None else "numbers"
        fail(f"must be a list of {want}, got {_describe(value)}")
    if length is not None and len(value) != length:
        fail(f"must have {length} entries, got {len(value)}")
    if not value:
        fail("must not be empty")
    out = np.empty(len(value))
    for i, item in enumerate(value):
        out[i] = _check_number(item, lambda m, i=i: fail(m, f"{key}[{i}]"))
    return out


def readonly(array: np.ndarray) -> np.ndarray:
    """Freeze an array held by a frozen dataclass (a frozen record should not change in place)."""
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


# ---------------------------------------------------------------------------------------------
# Vehicle
# ---------------------------------------------------------------------------------------------

_SPIN = {"ccw": SPIN_CCW, "cw": SPIN_CW}  # seen from above, sitl_common.airframe's convention


def _inertia(top: ConfigSection, key: str) -> np.ndarray:
    """J [kg m^2]: symmetric, positive definite, principal moments obey the triangle inequality."""
    inertia = top.matrix(key, (3, 3))
    scale = float(np.max(np.abs(inertia)))
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-9 * max(scale, 1e-300)):
        top.fail(key, "must be symmetric")
    moments = np.linalg.eigvalsh(inertia)
    if not moments[0] > 0.0:
        top.fail(key, f"must be positive definite (principal moments {moments.tolist()})")
    # A rigid body's largest principal moment cannot exceed the sum of the other two.
    if moments[2] > (moments[0] + moments[1]) * (1.0 + 1e-9):
        top.fail(
            key,
            "principal moments violate the triangle inequality "
            f"({moments[2]:g} > {moments[0]:g} + {moments[1]:g}): not a rigid body",
        )
    return inertia


def load_vehicle(path: str | Path = DEFAULT_VEHICLE) -> VehicleConfig:
    """Read and validate a vehicle YAML file (see ``config/vehicles/paper_quad.yaml``).

    Raises:
        ConfigError: unreadable file, bad YAML, unknown/missing keys, wrong types or lengths,
            non-finite or non-physical values; the message names the file and the key.
    """
    path = Path(path)
    top = read_config_file(path)
    top.check_keys(
        required=(
            "name",
            "mass_kg",
            "inertia_kg_m2",
            "gravity_m_s2",
            "arm_length_m",
            "thrust_coefficient_n_per_rad2_s2",
            "moment_coefficient_nm_per_rad2_s2",
            "motors",
            "drag",
            "tether",
        )
    )
    check_table(top, VEHICLE_LIMITS)
    name = top.string("name")
    mass_kg = top.number("mass_kg", gt=0.0)
    inertia = _inertia(top, "inertia_kg_m2")
    gravity = top.number("gravity_m_s2", gt=0.0)
    arm = top.number("arm_length_m", gt=0.0)
    c_t = top.number("thrust_coefficient_n_per_rad2_s2", gt=0.0)
    c_m = top.number("moment_coefficient_nm_per_rad2_s2", gt=0.0)

    motors = top.section("motors")
    motors.check_keys(required=("azimuth_deg", "spin", "max_speed_rad_s", "min_speed_rad_s", "time_constant_s"))
    azimuth = motors.numbers("azimuth_deg")
    spin_raw = motors.raw("spin")
    if not isinstance(spin_raw, list):
        motors.fail("spin", f"must be a list of ccw/cw, got {_describe(spin_raw)}")
    spin = tuple(
        _SPIN[_check_string(s, tuple(_SPIN), lambda m, i=i: motors.fail(f"spin[{i}]", m))]
        for i, s in enumerate(spin_raw)
    )
    if len(spin) != len(azimuth):
        motors.fail("spin", f"has {len(spin)} entries but azimuth_deg has {len(azimuth)}")
    min_speed = motors.number("min_speed_rad_s", ge=0.0)
    max_speed = motors.number("max_speed_rad_s")
    if not max_speed > min_speed:
        motors.fail("max_speed_rad_s", f"must be > min_speed_rad_s ({min_speed:g}), got {max_speed:g}")
    time_constant = motors.number("time_constant_s", ge=0.0)

    drag = top.section("drag")
    drag.check_keys(required=("mu1_n_s_per_m", "mu2_n_s2_per_m2"))
    mu1 = drag.number("mu1_n_s_per_m", ge=0.0)
    mu2 = drag.number("mu2_n_s2_per_m2", ge=0.0)

    tether = top.section("tether")
    tether.check_keys(required=("length_m",))
    tether_length = tether.number("length_m", gt=0.0)

    airframe = Airframe(
        arm_length_m=arm,
        thrust_coefficient=c_t,
        moment_coefficient=c_m,
        motor_azimuth_deg=tuple(float(a) for a in azimuth),
        spin=spin,
    )
    # Eq. (8) needs the effectiveness matrix to have full row rank (rows scaled to unit norm
    # first: c_T and c_M differ by two orders of magnitude).
    b = airframe.effectiveness()
    b_unit = b / np.linalg.norm(b, axis=1, keepdims=True)
    if np.linalg.matrix_rank(b_unit, tol=1e-9) < 4:
        motors.fail(
            "azimuth_deg",
            "with this spin pattern the rotors cannot produce independent thrust, roll, pitch "
            "and yaw (eq. (7) effectiveness matrix has rank < 4)",
        )
    max_thrust = airframe.n_motors * c_t * max_speed**2
    if not max_thrust > mass_kg * gravity:
        motors.fail(
            "max_speed_rad_s",
            f"{max_speed:g} rad/s cannot lift the vehicle (max thrust {max_thrust:.3g} N <= "
            f"weight {mass_kg * gravity:.3g} N)",
        )

    return VehicleConfig(
        name=name,
        mass_kg=mass_kg,
        inertia_kg_m2=readonly(inertia),
        gravity_m_s2=gravity,
        airframe=airframe,
        motor=MotorConfig(max_speed_rad_s=max_speed, min_speed_rad_s=min_speed, time_constant_s=time_constant),
        drag_mu1=mu1,
        drag_mu2=mu2,
        tether_length_m=tether_length,
        source=str(path.resolve()),
    )
