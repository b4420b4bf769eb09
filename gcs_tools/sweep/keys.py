"""Sweep keys: where a swept value goes.

A key is either ``params.NAME`` (an autopilot parameter, checked against the autopilot's table and
its range) or a path into the scenario file: dotted mapping keys with list indices, e.g.
``environment.drag.mu1``, ``initial.velocity_ned[1]``, ``events[0].mass_kg``, ``actuator``. Paths
are generic: any field the scenario loader knows (today's or one added later) can be swept, and the
loader itself judges the result. A missing mapping key on the way is created (so
``environment.drag.mu1`` works on a scenario without drag, with ``environment.drag.mu2`` beside it);
a list index must exist.

Three derived keys set ``initial.attitude`` from angles, since a sweep over "tilt" cannot address
one entry of a rotation matrix: ``initial.attitude.yaw_deg``, ``pitch_deg``, ``roll_deg`` [deg],
ZYX Euler angles as PX4 uses them (R = Rz(yaw) Ry(pitch) Rx(roll), body FRD -> NED; absent ones
are 0). With pitch 0 the roll is the tilt: the angle between body z and NED down.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

PARAMS_PREFIX = "params."
ATTITUDE_PREFIX = "initial.attitude."
EULER_KEYS = ("yaw_deg", "pitch_deg", "roll_deg")
_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_PATH = re.compile(rf"{_NAME}(\[-?\d+\])*(\.{_NAME}(\[-?\d+\])*)*")
_TOKEN = re.compile(rf"({_NAME})|\[(-?\d+)\]")


class SweepKeyError(ValueError):
    """A key cannot address anything; the message names the key."""


def is_param(key: str) -> bool:
    return key.startswith(PARAMS_PREFIX)


def param_name(key: str) -> str:
    return key[len(PARAMS_PREFIX) :]


def is_euler(key: str) -> bool:
    return key.startswith(ATTITUDE_PREFIX) and key[len(ATTITUDE_PREFIX) :] in EULER_KEYS


def parse_path(key: str) -> list[str | int]:
    """``'events[0].mass_kg'`` -> ``['events', 0, 'mass_kg']``; SweepKeyError for malformed text."""
    if not isinstance(key, str) or not _PATH.fullmatch(key):
        raise SweepKeyError(f"{key!r}: not a key (write name.name[2].name: mapping keys and list indices)")
    return [name if name else int(index) for name, index in _TOKEN.findall(key)]


def set_path(data: dict, key: str, value: Any) -> None:
    """Set ``key`` (a scenario path) in the nested ``data`` in place; SweepKeyError names the key."""
    tokens = parse_path(key)
    node: Any = data
    for depth, tok in enumerate(tokens):
        last = depth == len(tokens) - 1
        where = _shown(tokens[:depth]) or "the scenario"
        if isinstance(tok, int):
            if not isinstance(node, list):
                raise SweepKeyError(f"{key}: {where} is not a list (it is {_kind(node)}), so [{tok}] addresses nothing")
            if not -len(node) <= tok < len(node):
                raise SweepKeyError(f"{key}: {where} has {len(node)} entries, so [{tok}] addresses nothing")
        elif not isinstance(node, dict):
            raise SweepKeyError(f"{key}: {where} is not a mapping (it is {_kind(node)}), so .{tok} addresses nothing")
        if last:
            node[tok] = copy.deepcopy(value)
            return
        if isinstance(tok, str) and (tok not in node or not isinstance(node[tok], (dict, list))):
            if isinstance(tokens[depth + 1], int):
                raise SweepKeyError(f"{key}: {_shown(tokens[: depth + 1])} is not a list in this scenario")
            node[tok] = {}  # a mapping the scenario left out (or `off`): the loader checks it
        node = node[tok]


def euler_quaternion(yaw_deg: float = 0.0, pitch_deg: float = 0.0, roll_deg: float = 0.0) -> list[float]:
    """[w, x, y, z] of R = Rz(yaw) Ry(pitch) Rx(roll) (body FRD -> NED), w >= 0."""
    half = [math.radians(float(a)) / 2.0 for a in (yaw_deg, pitch_deg, roll_deg)]
    cy, cp, cr = (math.cos(h) for h in half)
    sy, sp, sr = (math.sin(h) for h in half)
    q = np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
    q /= np.linalg.norm(q)
    return [float(x) for x in (-q if q[0] < 0 else q)]


def apply_values(scenario_data: dict, values: Mapping[str, Any]) -> tuple[dict, dict[str, float]]:
    """A deep copy of ``scenario_data`` with every scenario key of ``values`` set (the Euler keys
    composed into ``initial.attitude``), and the ``params.*`` values as {NAME: value}."""
    data = copy.deepcopy(scenario_data)
    params: dict[str, float] = {}
    euler: dict[str, float] = {}
    for key, value in values.items():
        if is_param(key):
            params[param_name(key)] = value
        elif is_euler(key):
            euler[key[len(ATTITUDE_PREFIX) :]] = value
        else:
            set_path(data, key, value)
    if euler:
        bad = [k for k, v in euler.items() if not _is_number(v)]
        if bad:
            raise SweepKeyError(f"{ATTITUDE_PREFIX}{bad[0]}: must be a number of degrees, got {euler[bad[0]]!r}")
        data.setdefault("initial", {})
        if not isinstance(data["initial"], dict):
            raise SweepKeyError(f"{ATTITUDE_PREFIX}{next(iter(euler))}: the scenario's initial is not a mapping")
        data["initial"]["attitude"] = euler_quaternion(**euler)
    return data, params


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _shown(tokens: list[str | int]) -> str:
    text = ""
    for t in tokens:
        text += f"[{t}]" if isinstance(t, int) else (f".{t}" if text else t)
    return text


def _kind(node: Any) -> str:
    if node is None:
        return "empty"
    return {dict: "a mapping", list: "a list", str: f"the text {node!r}"}.get(type(node), f"the value {node!r}")
