"""The sweep file (YAML): what to run, what to vary, what counts as success.

::

    name: drag-wind-2b
    scenarios: [paper-2b]              # names (config/scenarios) or files (relative to this file)
    controllers: [paper, paper-adaptive, lee]
    set:                               # optional: fixed values for every run (same keys as below)
      duration_s: 10.0
    grid:                              # full factorial, in this order
      environment.drag.mu1: [0.172, 0.86, 2.4]
    random:                            # sampled per run from the sweep seed
      initial.velocity_ned[1]: {uniform: [-1, 1]}
      params.PAP_KV: {normal: [1.5, 0.1]}
    samples: 20                        # random draws per grid point (default 1)
    seed: 7                            # default 0
    success: {diverged: false, path_err_final_m: {lt: 0.2}}
    control_rate_hz: 250               # optional (250); physics_rate_hz (1000)
    seed_key: KEY                      # optional: a scenario key that receives each run's seed
    summary: {heatmap: success, cdf: [path_err_final_m], metrics: [path_err_final_m, ...]}   # optional

Keys: :mod:`gcs_tools.sweep.keys`. Distributions: ``uniform: [lo, hi]``, ``normal: [mean, std]``,
``loguniform: [lo, hi]`` (0 < lo), ``choice: [a, b, ...]``. Success: every criterion must hold, each
a metric of :data:`gcs_tools.metrics.METRIC_DOCS` with a bare value (equal) or ``{lt|le|gt|ge|eq: v}``
(several operators: all); a metric that is null (does not apply, or never settled) fails its
criterion. This module checks the file's shape; :mod:`gcs_tools.sweep.expand` checks every run's
scenario and parameters before anything runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from autopilot.laws.controllers import plugins
from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from gcs_tools.metrics import METRIC_DOCS
from gcs_tools.sweep.keys import SweepKeyError, is_param, param_name, parse_path
from sitl_common import file_limits
from sitl_common.vehicle_config import ConfigError, ConfigSection, read_config_file

TOP_KEYS = (
    "name",
    "scenarios",
    "controllers",
    "set",
    "grid",
    "random",
    "samples",
    "seed",
    "success",
    "control_rate_hz",
    "physics_rate_hz",
    "seed_key",
    "summary",
)
DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice")
OPERATORS = ("lt", "le", "gt", "ge", "eq")
SUMMARY_KEYS = ("heatmap", "metrics", "cdf")
DEFAULT_SUCCESS = {"diverged": {"eq": False}}
DEFAULT_METRICS = ("path_err_final_m", "track_err_final_m", "pos_err_peak_m", "z_err_peak_m", "att_err_settle_s")


class SweepSpecError(ConfigError):
    """The sweep file was rejected; the message reads ``FILE: key: reason``."""


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep file. ``scenarios``: (as written, resolved name or path) pairs; ``success``:
    {metric: {operator: value}}; ``grid`` / ``random`` / ``fixed`` keep the file's order."""

    name: str
    source: str
    scenarios: tuple[tuple[str, str], ...]
    controllers: tuple[str, ...]
    fixed: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list] = field(default_factory=dict)
    random: dict[str, tuple[str, list]] = field(default_factory=dict)
    samples: int = 1
    seed: int = 0
    success: dict[str, dict[str, Any]] = field(default_factory=lambda: dict(DEFAULT_SUCCESS))
    control_rate_hz: float = 250.0
    physics_rate_hz: float = 1000.0
    seed_key: str | None = None
    heatmap: str = "success"
    metrics: tuple[str, ...] = DEFAULT_METRICS
    cdf: tuple[str, ...] = ("path_err_final_m",)

    @property
    def swept_keys(self) -> list[str]:
        """The keys that vary between runs (grid, then random), in the file's order."""
        return [*self.grid, *self.random]


def _fail(sec: ConfigSection, key, message: str):
    raise SweepSpecError(f"{sec.file}: {sec.key_path(key)}: {message}")


def _check_key(sec: ConfigSection, key: Any) -> str:
    try:
        parse_path(key[len("params.") :] if isinstance(key, str) and is_param(key) else key)
    except SweepKeyError as exc:
        _fail(sec, str(key), str(exc))
    if is_param(key) and param_name(key) == "CTRL_TYPE":
        _fail(sec, key, "the controller is chosen by `controllers:`, not by a parameter")
    return key


def _finite(sec: ConfigSection, key: str, v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        _fail(sec, key, f"{what} must be a finite number, got {v!r}")
    return float(v)


def _distribution(sec: ConfigSection, key: str, value: Any) -> tuple[str, list]:
    if not isinstance(value, dict) or len(value) != 1:
        _fail(sec, key, f"must be one of {{{': ..., '.join(DISTRIBUTIONS)}: ...}}, got {value!r}")
    ((kind, args),) = value.items()
    if kind not in DISTRIBUTIONS:
        _fail(sec, key, f"unknown distribution {kind!r} (known: {', '.join(DISTRIBUTIONS)})")
    if kind == "choice":
        if not isinstance(args, list) or not args:
            _fail(sec, key, "choice: needs a non-empty list of values")
        return kind, list(args)
    if not isinstance(args, list) or len(args) != 2:
        _fail(sec, key, f"{kind}: needs two numbers [{'mean, std' if kind == 'normal' else 'lo, hi'}], got {args!r}")
    a, b = (_finite(sec, key, x, kind) for x in args)
    if kind == "normal" and b < 0:
        _fail(sec, key, f"normal: the standard deviation must be >= 0, got {b:g}")
    if kind in ("uniform", "loguniform") and not a <= b:
        _fail(sec, key, f"{kind}: needs lo <= hi, got [{a:g}, {b:g}]")
    if kind == "loguniform" and a <= 0:
        _fail(sec, key, f"loguniform: needs 0 < lo, got {a:g}")
    return kind, [a, b]


def _criterion(sec: ConfigSection, metric: Any, value: Any) -> dict[str, Any]:
    if metric not in METRIC_DOCS:
        _fail(sec, str(metric), "not a metric of the report (see gcs_tools/metrics.py METRIC_DOCS)")
    if not isinstance(value, dict):
        value = {"eq": value}
    if not value:
        _fail(sec, metric, f"needs one of {', '.join(OPERATORS)}")
    for op, v in value.items():
        if op not in OPERATORS:
            _fail(sec, metric, f"unknown operator {op!r} (known: {', '.join(OPERATORS)})")
        if op != "eq" or not isinstance(v, bool):
            _finite(sec, metric, v, op)
    return dict(value)


def _metric_name(sec: ConfigSection, key: str, name: Any, allow_success: bool = False) -> str:
    if not (name in METRIC_DOCS or (allow_success and name == "success")):
        _fail(sec, key, f"{name!r} is not a metric of the report" + (" (or 'success')" if allow_success else ""))
    return name


def _scenarios(top: ConfigSection, base_dir: Path) -> tuple[tuple[str, str], ...]:
    from simulator.scenario import scenario_path

    items = top.raw("scenarios")
    if not isinstance(items, list) or not items or not all(isinstance(s, str) and s for s in items):
        _fail(top, "scenarios", f"must be a non-empty list of scenario names or files, got {items!r}")
    out = []
    for text in items:
        is_file = "/" in text or text.endswith((".yaml", ".yml"))
        resolved = str((base_dir / text).resolve()) if is_file and not Path(text).is_absolute() else text
        try:
            scenario_path(resolved)
        except ConfigError as exc:
            _fail(top, "scenarios", str(exc))
        if is_file and not Path(resolved).is_file():
            _fail(top, "scenarios", f"{text}: no such file (relative to {base_dir})")
        out.append((text, resolved))
    names = [t for t, _ in out]
    if len(set(names)) != len(names):
        _fail(top, "scenarios", f"lists a scenario twice: {names}")
    return tuple(out)


def _mapping(top: ConfigSection, key: str) -> ConfigSection | None:
    if not top.has(key) or top.raw(key) is None:
        return None
    return top.section(key)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (structure only; see :func:`gcs_tools.sweep.expand.expand`)."""
    path = Path(path)
    try:
        top = read_config_file(path)
        return _parse(top, path)
    except SweepSpecError:
        raise
    except ConfigError as exc:
        raise SweepSpecError(str(exc)) from None


def _parse(top: ConfigSection, path: Path) -> SweepSpec:
    top.check_keys(required=("name", "scenarios", "controllers"), optional=TOP_KEYS[3:])
    name = top.string("name")
    controllers = top.raw("controllers")
    if not isinstance(controllers, list) or not controllers:
        _fail(top, "controllers", f"must be a non-empty list of {', '.join(CONTROLLER_NAMES)} or plugins")
    for c in controllers:
        if not isinstance(c, str):
            _fail(top, "controllers", f"{c!r} is not a controller name")
        try:  # a plugin (its name, or package.module:Class) is installed here: its PARAMS are sweep keys
            plugins.resolve(c)
        except ValueError as exc:
            _fail(top, "controllers", f"{c!r}: {exc}")
    if len(set(controllers)) != len(controllers):
        _fail(top, "controllers", f"lists a controller twice: {controllers}")

    fixed, grid, random = {}, {}, {}
    if (sec := _mapping(top, "set")) is not None:
        fixed = {_check_key(sec, k): v for k, v in sec.data.items()}
    if (sec := _mapping(top, "grid")) is not None:
        for k, values in sec.data.items():
            _check_key(sec, k)
            if not isinstance(values, list) or not values:
                _fail(sec, k, f"a grid axis is a non-empty list of values, got {values!r}")
            grid[k] = list(values)
    if (sec := _mapping(top, "random")) is not None:
        for k, v in sec.data.items():
            random[_check_key(sec, k)] = _distribution(sec, k, v)
    for a, b, what in (
        (fixed, grid, "set and grid"),
        (fixed, random, "set and random"),
        (grid, random, "grid and random"),
    ):
        if both := sorted(set(a) & set(b)):
            _fail(top, both[0], f"is in both {what}")

    samples = top.number("samples", 1, ge=1)
    seed = top.number("seed", 0, ge=0)
    for key, v in (("samples", samples), ("seed", seed)):
        if v != int(v):
            _fail(top, key, f"must be an integer, got {v:g}")
    success = dict(DEFAULT_SUCCESS)
    if (sec := _mapping(top, "success")) is not None:
        success = {m: _criterion(sec, m, v) for m, v in sec.data.items()}
    seed_key = top.raw("seed_key", None)
    if seed_key is not None:
        _check_key(top, seed_key)
        if is_param(seed_key):
            _fail(top, "seed_key", "must be a scenario key, not a parameter")
    heatmap, metrics, cdf = "success", DEFAULT_METRICS, ("path_err_final_m",)
    if (sec := _mapping(top, "summary")) is not None:
        sec.check_keys(required=(), optional=SUMMARY_KEYS)
        heatmap = _metric_name(sec, "heatmap", sec.raw("heatmap", "success"), allow_success=True)
        raw_cdf = sec.raw("cdf", list(cdf))
        raw_cdf = raw_cdf if isinstance(raw_cdf, list) else [raw_cdf]
        cdf = tuple(_metric_name(sec, "cdf", m) for m in raw_cdf)
        raw_metrics = sec.raw("metrics", list(DEFAULT_METRICS))
        if not isinstance(raw_metrics, list):
            _fail(sec, "metrics", "must be a list of metric names")
        metrics = tuple(_metric_name(sec, "metrics", m) for m in raw_metrics)
    scenarios = _scenarios(top, path.resolve().parent)
    runs = len(scenarios) * len(controllers) * math.prod(len(v) for v in grid.values()) * int(samples)
    if runs > file_limits.MAX_RUNS:  # counted before a single run is expanded
        _fail(
            top, "samples" if samples > 1 else "grid",
            f"{runs} runs (scenarios x controllers x grid points x samples), at most {file_limits.MAX_RUNS}",
        )  # fmt: skip
    return SweepSpec(
        name=name,
        source=str(path.resolve()),
        scenarios=scenarios,
        controllers=tuple(controllers),
        fixed=fixed,
        grid=grid,
        random=random,
        samples=int(samples),
        seed=int(seed),
        success=success,
        control_rate_hz=top.number("control_rate_hz", 250.0, gt=0, le=file_limits.MAX_CONTROL_RATE_HZ),
        physics_rate_hz=top.number("physics_rate_hz", 1000.0, gt=0, le=file_limits.MAX_PHYSICS_RATE_HZ),
        seed_key=seed_key,
        heatmap=heatmap,
        metrics=metrics,
        cdf=cdf,
    )
