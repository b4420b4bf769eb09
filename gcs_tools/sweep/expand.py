"""From a checked :class:`~gcs_tools.sweep.spec.SweepSpec` to the list of runs, each checked.

Order (the run's ``index``): for each scenario, each grid point (full factorial, the file's
axis order, the last axis fastest), each sample, each controller. All controllers of one
(scenario, grid point, sample) get the same random draws and the same seed (common random
numbers: their differences are the controllers', not the draws'). That draw's generator is
``numpy.random.default_rng(SeedSequence([sweep seed, draw index]))``, the draw index counting
(scenario, grid point, sample) from 0, and the random keys are drawn in sorted order; the run's
seed is the first 32-bit word of the same SeedSequence. Nothing depends on the process, the
worker or the time, so the same file gives the same runs wherever they are computed.

A run is a plain dict (``Task``; picklable, JSON-able): the full scenario as data (not its file
name, so a remote worker needs no copy of the files and an edited file changes the run), the
controller, the parameters, the swept values, the seed, the rates, the runner. Its ``run_id`` is
the sha256 of its sorted-key JSON without the index (16 hex digits): ``--resume`` recognises a run
by its content wherever it sits in the sweep.

:func:`check_runs` loads every distinct swept scenario with the scenario loader and builds the
autopilot's parameter store for every run, so an invalid key or value fails before anything runs,
naming the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gcs_tools.sweep.keys import SweepKeyError, apply_values, is_param
from gcs_tools.sweep.spec import SweepSpec, SweepSpecError

Task = dict[str, Any]
RUNNERS = ("in-process", "processes")


def draw(kind: str, args: list, rng: np.random.Generator) -> Any:
    """One value of a distribution of :data:`gcs_tools.sweep.spec.DISTRIBUTIONS`."""
    if kind == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if kind == "normal":
        return float(rng.normal(args[0], args[1]))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
    value = args[int(rng.integers(len(args)))]
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def draw_seed(sweep_seed: int, draw_index: int) -> tuple[int, np.random.Generator]:
    """(the run seed, the generator of the random keys) of draw ``draw_index``."""
    seq = np.random.SeedSequence([int(sweep_seed), int(draw_index)])
    return int(seq.generate_state(1)[0]), np.random.default_rng(seq)


def run_id(task: Task) -> str:
    """sha256 of the run's sorted-key JSON (index and id excluded), 16 hex digits."""
    body = {k: v for k, v in task.items() if k not in ("index", "run_id")}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def read_scenario_data(resolved: str) -> dict:
    """The scenario file as plain YAML data (the loader checks it after the keys are applied)."""
    from simulator.scenario import scenario_path

    with open(scenario_path(resolved), encoding="utf-8") as f:
        return yaml.safe_load(f)


def _values_text(values: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in values.items()) or "no swept values"


def expand(spec: SweepSpec, runner: str = "in-process") -> list[Task]:
    """Every run of ``spec`` (see the module docstring); SweepSpecError names a key that addresses nothing."""
    if runner not in RUNNERS:
        raise ValueError(f"runner must be one of {RUNNERS}, got {runner!r}")
    axes = list(spec.grid.items())
    points = list(itertools.product(*(values for _, values in axes))) if axes else [()]
    random_keys = sorted(spec.random)
    tasks: list[Task] = []
    draw_index = 0
    for shown, resolved in spec.scenarios:
        base = read_scenario_data(resolved)
        for point in points:
            for _ in range(spec.samples):
                seed, rng = draw_seed(spec.seed, draw_index)
                draw_index += 1
                values = dict(zip((k for k, _ in axes), point))
                values.update({k: draw(*spec.random[k], rng) for k in random_keys})
                applied = {**spec.fixed, **values}
                if spec.seed_key is not None:
                    applied[spec.seed_key] = seed
                try:
                    data, params = apply_values(base, applied)
                except SweepKeyError as exc:
                    raise SweepSpecError(f"{spec.source}: {exc} (scenario {shown})") from None
                for controller in spec.controllers:
                    task = {
                        "scenario": shown,
                        "controller": controller,
                        "values": {k: values[k] for k in spec.swept_keys},
                        "params": params,
                        "seed": seed,
                        "scenario_data": data,
                        "control_rate_hz": float(spec.control_rate_hz),
                        "physics_rate_hz": float(spec.physics_rate_hz),
                        "runner": runner,
                    }
                    try:
                        task["run_id"] = run_id(task)
                    except ValueError:  # NaN or inf: JSON (and the loader) refuse them
                        raise SweepSpecError(
                            f"{spec.source}: {_values_text(applied)}: every value must be finite (scenario {shown})"
                        ) from None
                    task["index"] = len(tasks)
                    tasks.append(task)
    return tasks


def scenario_from_data(data: dict, name: str, work_dir: str | Path):
    """Load swept scenario data with the scenario loader, through a file in ``work_dir`` (the
    simulator process needs the file; in process it costs ~1 ms). ScenarioError names the key,
    with the file shown as ``name (swept)``."""
    from simulator.scenario import ScenarioError, load_scenario
    from sitl_common.vehicle_config import display_name

    path = Path(work_dir) / f"{Path(name).stem}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    try:
        return load_scenario(path)
    except ScenarioError as exc:
        text = str(exc).replace(display_name(path), f"{name} (swept)").replace(str(path), f"{name} (swept)")
        raise ScenarioError(text) from None


def _keys_of(message: str, keys: list[str]) -> list[str]:
    """The swept keys a loader message is about: the key, or its parent field, is in the message
    (``environment.drag.mu1`` for "environment.drag.mu2: missing required key")."""
    hit = []
    for key in keys:
        heads = [key, key.split("[")[0]]
        if "." in key:
            heads.append(key.rsplit(".", 1)[0])
        if any(h in message for h in heads):
            hit.append(key)
    return hit


def check_runs(spec: SweepSpec, tasks: list[Task]) -> None:
    """Load every distinct swept scenario and build every run's parameter store; SweepSpecError
    naming the key (and the run) on the first invalid one. Nothing is run."""
    from autopilot.param_table import make_param_store
    from gcs_tools.runners.inprocess import _check_rates
    from sitl_common.params import ParamError
    from sitl_common.vehicle_config import ConfigError

    try:
        _check_rates(spec.control_rate_hz, spec.physics_rate_hz)
    except ValueError as exc:
        raise SweepSpecError(f"{spec.source}: control_rate_hz / physics_rate_hz: {exc}") from None
    all_keys = [*spec.fixed, *spec.swept_keys] + ([spec.seed_key] if spec.seed_key else [])
    seen_data, seen_params = set(), set()
    with tempfile.TemporaryDirectory(prefix="sitl-sweep-check-") as tmp:
        for task in tasks:
            where = f"run {task['index']} ({task['scenario']}, {_values_text(task['values'])})"
            pkey = json.dumps(task["params"], sort_keys=True)
            if pkey not in seen_params:
                seen_params.add(pkey)
                try:
                    make_param_store(task["params"])
                except (ParamError, ValueError) as exc:
                    name = str(exc).split(":")[0]
                    key = f"params.{name}" if f"params.{name}" in all_keys else "params"
                    raise SweepSpecError(f"{spec.source}: {key}: {exc} ({where})") from None
            dkey = json.dumps(task["scenario_data"], sort_keys=True)
            if dkey in seen_data:
                continue
            seen_data.add(dkey)
            try:
                scenario_from_data(task["scenario_data"], task["scenario"], tmp)
            except ConfigError as exc:
                keys = _keys_of(str(exc), [k for k in all_keys if not is_param(k)])
                named = ", ".join(keys) if keys else "the swept values"
                raise SweepSpecError(f"{spec.source}: {named}: {exc} ({where})") from None
