"""The parameter schema both processes use: a parameter is declared once (name, unit, default,
min, max, description) as a :class:`ParamSpec`; a :class:`ParamStore` holds the current values of
one table of them and validates every change.

Each module that consumes parameters declares its own ``PARAMS`` tuple next to the code that reads
them; each process assembles its table from those (``autopilot.param_table``,
``simulator.sim_params``), which the MAVLink parameter protocol, ``--params FILE`` and the docs use.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import yaml

MAX_NAME_LEN = 16  # MAVLink param_id is char[16]


class ParamError(ValueError):
    """A parameter name or value was rejected; the store is unchanged."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter.

    Attributes:
        name: MAVLink param_id, at most 16 characters, upper case.
        default, min, max: in ``unit``; ``min <= default <= max``.
        unit: SI unit string ('1/s', 'kg', 's', 'm/s', '' for dimensionless).
        description: one sentence a ground-station user can read.
        type: 'float' (MAV_PARAM_TYPE_REAL32) or 'int' (MAV_PARAM_TYPE_INT32).
        values: for enumerations, {int value: meaning}.
    """

    name: str
    default: float
    min: float
    max: float
    unit: str
    description: str
    type: str = "float"
    values: Mapping[int, str] | None = None

    def __post_init__(self):
        if not self.name or len(self.name) > MAX_NAME_LEN or self.name != self.name.upper():
            raise ValueError(f"bad parameter name {self.name!r}")
        if self.type not in ("float", "int"):
            raise ValueError(f"{self.name}: type must be 'float' or 'int'")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")

    def validate(self, value) -> float | int:
        """Return ``value`` coerced to the parameter's type, or raise :class:`ParamError`."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParamError(f"{self.name}: {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ParamError(f"{self.name}: {value!r} is not finite")
        if self.type == "int":
            if v != round(v):
                raise ParamError(f"{self.name}: {value!r} is not an integer")
            v = int(round(v))
            if self.values is not None and v not in self.values:
                allowed = ", ".join(f"{k}={m}" for k, m in self.values.items())
                raise ParamError(f"{self.name}: {v} is not one of {allowed}")
        if not (self.min <= v <= self.max):
            raise ParamError(f"{self.name}: {v} outside [{self.min}, {self.max}] {self.unit}".rstrip())
        return v


def read_param(spec: ParamSpec, params: Mapping[str, float]) -> float | int:
    """``params[spec.name]`` validated by ``spec``; the spec's default when the name is absent.

    Raises :class:`ParamError` naming the parameter when the value is invalid.
    """
    return spec.validate(params.get(spec.name, spec.default))


def read_params(specs: Iterable[ParamSpec], params: Mapping[str, float]) -> dict[str, float | int]:
    """``{name: value}`` of :func:`read_param` for each of ``specs``."""
    return {s.name: read_param(s, params) for s in specs}


class ParamStore(Mapping[str, float]):
    """Current parameter values; a read-only ``Mapping`` for the laws, ``set`` for the protocol."""

    def __init__(self, specs: Iterable[ParamSpec], values: Mapping[str, float] | None = None):
        specs = tuple(specs)
        names = [s.name for s in specs]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"parameters declared twice: {dupes}")
        self._specs = {s.name: s for s in specs}
        self._order = list(self._specs)
        self._values = {n: s.validate(s.default) for n, s in self._specs.items()}
        if values:
            self.update(values)

    def spec(self, name: str) -> ParamSpec:
        try:
            return self._specs[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def index(self, name: str) -> int:
        self.spec(name)
        return self._order.index(name)

    def name_at(self, index: int) -> str:
        if not 0 <= index < len(self._order):
            raise ParamError(f"parameter index {index} out of range 0..{len(self._order) - 1}")
        return self._order[index]

    def set(self, name: str, value) -> float | int:
        """Validate and store one value; on error raise :class:`ParamError` and change nothing."""
        v = self.spec(name).validate(value)
        self._values[name] = v
        return v

    def update(self, values: Mapping[str, float]) -> None:
        """Set several values atomically: all are validated before any is stored."""
        checked = {n: self.spec(n).validate(v) for n, v in values.items()}
        self._values.update(checked)

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._order)

    def __len__(self) -> int:
        return len(self._order)

    def load_yaml(self, path: str | Path) -> None:
        """Load ``NAME: value`` pairs; an unknown name or bad value fails naming the file."""
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ParamError(f"{path}: cannot read parameters: {exc}") from None
        if not isinstance(data, dict):
            raise ParamError(f"{path}: expected a mapping of NAME: value")
        try:
            self.update(data)
        except ParamError as exc:
            raise ParamError(f"{path}: {exc}") from None

    def save_yaml(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(dict(self._values), sort_keys=False))
