"""The scenario file format as one table: every YAML key, its type, unit, default and limits.

:mod:`simulator.scenario` takes the allowed and required keys of every section and the numeric
limits from :data:`FIELDS`, and ``docs/scenarios.md`` holds the table rendered by
:func:`schema_markdown` between :data:`BEGIN` and :data:`END` (a unit test fails when the two
differ), so the loader and its documentation cannot drift apart.

Regenerate the documented part after changing the table::

    python -m simulator.scenario_schema --write      # rewrites docs/scenarios.md between the markers
    python -m simulator.scenario_schema              # prints the generated section
    python -m simulator.scenario_schema --check      # exit 1 if docs/scenarios.md is out of date

Limits that are SIM_* parameters (mass, drag, tether length, wind) are the parameters' ranges,
so a scenario that loads is one the simulator accepts.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from simulator.sensors.params import PRESETS, SCENARIO_KEYS
from simulator.sim_params import SIM_PARAMS
from sitl_common.failures import TYPE_NAMES, UNIT_NAMES
from sitl_common.vehicle_config import REPO_ROOT

DOC_PATH = REPO_ROOT / "docs" / "scenarios.md"
BEGIN = "<!-- BEGIN GENERATED SCHEMA: python -m simulator.scenario_schema --write; do not edit by hand -->"
END = "<!-- END GENERATED SCHEMA -->"

REQUIRED = "required"
_SPEC = {s.name: s for s in SIM_PARAMS}


@dataclass(frozen=True)
class Field:
    """One YAML key of a section.

    Attributes:
        section: where the key lives ('' = the top level; see :data:`SECTIONS`).
        key: the YAML key.
        kind: what the value is, as a reader would write it.
        unit: SI unit of the value ('' when it has none).
        default: what an omitted key means, as text; :data:`REQUIRED` when it must be given.
        description: one line.
        ge, gt, le: numeric limits the loader enforces (per component for lists of numbers).
        choices: the words a string may be (the loader's list); ``kind`` is then rendered from it.
    """

    section: str
    key: str
    kind: str
    unit: str
    default: str
    description: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] = ()

    @property
    def required(self) -> bool:
        return self.default == REQUIRED

    def value_text(self) -> str:
        if self.choices:
            words = [f"`{c}`" for c in self.choices]
            return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]
        return self.kind

    def limits(self) -> str:
        """The limits as text ('' for none); per component for lists of numbers."""
        parts = []
        if self.gt is not None:
            parts.append(f"> {self.gt:g}")
        if self.ge is not None:
            parts.append(f">= {self.ge:g}")
        if self.le is not None:
            parts.append(f"<= {self.le:g}")
        text = ", ".join(parts)
        return f"each {text}" if text and "numbers" in self.kind else text


# section -> (title, what it is, a sentence); the order of the documentation.
SECTIONS: dict[str, tuple[str, str]] = {
    "": ("top level", "The file itself."),
    "initial": ("`initial`", "The state at t = 0."),
    "trajectory:circle": (
        "`trajectory` with `type: circle`",
        "The desired trajectory x_d(t) = center_ned + radius_m [cos(w t), sin(w t), 0], w = omega_rad_s "
        "(eq. (29)/(30)).",
    ),
    "trajectory:hold": ("`trajectory` with `type: hold`", "The desired trajectory x_d(t) = position_ned (eq. (32))."),
    "trajectory:figure8": (
        "`trajectory` with `type: figure8`",
        "A figure-eight (lemniscate of Gerono), x_d(t) = center_ned + a [sin(w t), sin(w t) cos(w t), 0], "
        "a = amplitude_m, w = omega_rad_s: it starts at the crossing point at its top speed sqrt(2) a |w|.",
    ),
    "trajectory:lissajous": (
        "`trajectory` with `type: lissajous`",
        "A Lissajous curve, per NED axis k: x_d,k(t) = center_ned[k] + amplitude_ned[k] sin(omega_ned[k] t + "
        "phase_ned[k]).",
    ),
    "trajectory:min_snap": (
        "`trajectory` with `type: min_snap`",
        "The minimum-snap polynomial (degree 7 per segment, derivatives to the 6th continuous) through "
        "waypoints_ned at waypoint_t_s, at rest at the first and the last; it rests at the last after its time.",
    ),
    "environment": ("`environment`", "The world at t = 0; every key is optional."),
    "drag": (
        "`drag` (in `environment` and in events)",
        "Eq. (4) on the airspeed va = v - wind: f_a = -(mu1 |va| + mu2 |va|^2) va / |va|.",
    ),
    "tether": ("`tether` (in `environment` and in events)", "A tether anchored at the NED origin."),
    "turbulence": (
        "`turbulence` (in `environment`)",
        "Dryden turbulence (simulator/physics/turbulence.py) added to the wind: the SIM_WIND_TURB, "
        "SIM_WIND_TURB_L and SIM_WIND_SEED parameters.",
    ),
    "events[]": (
        "each entry of `events`",
        "Changes applied at t_s; each event changes at least one of mass_kg, drag, wind_ned, tether, set, "
        "failure, gust.",
    ),
    "failure": (
        "`failure` (in events)",
        "A failure injected as MAV_CMD_INJECT_FAILURE would inject it (units and types by name). A combination "
        "the simulator does not implement makes the run fail to start the event (a message says why).",
    ),
    "gust": (
        "`gust` (in events)",
        "A 1-cosine gust added to the wind from t_s: v(t) = A/2 (1 - cos(2 pi (t - t_s) / D)) for D seconds.",
    ),
}


def _sim_range(name: str) -> dict:
    """The limits of a scenario value that becomes the SIM_* parameter ``name``: its range."""
    return {"ge": _SPEC[name].min, "le": _SPEC[name].max}


FIELDS: tuple[Field, ...] = (
    # -- top level
    Field("", "name", "string", "", "the file name without .yaml", "the scenario's name in reports"),
    Field("", "duration_s", "number", "s", REQUIRED, "simulated time flown", gt=0.0),
    Field("", "initial", "mapping", "", REQUIRED, "the state at t = 0 (below)"),
    Field("", "trajectory", "mapping", "", REQUIRED, "the desired trajectory x_d(t) (below)"),
    Field("", "environment", "mapping", "", "no drag, tether, wind or ground", "drag, tether, wind, ground (below)"),
    Field(
        "",
        "actuator",
        "",
        "",
        "motors",
        "rotors (thrust >= 0, speed limits, lag), or the commanded thrust and torque applied directly",
        choices=("motors", "ideal-wrench"),
    ),
    Field(
        "",
        "estimator",
        "",
        "",
        "truth",
        "what the autopilot flies on: the simulator's ground truth (EST_TYPE 0) or its EKF on the sensors (EST_TYPE 1)",
        choices=("truth", "ekf"),
    ),
    Field(
        "",
        "preroll_s",
        "number",
        "s",
        "5 with estimator: ekf, else 0",
        "held at the initial state, sensors running, before t = 0 (the estimator converges; arming at its end)",
        ge=0.0,
        le=60.0,
    ),
    Field("", "events", "list of mappings", "", "none", "timed changes (below); applied in t_s order"),
    # -- initial
    Field("initial", "position_ned", "3 numbers", "m", REQUIRED, "position x, NED"),
    Field("initial", "velocity_ned", "3 numbers", "m/s", "[0, 0, 0]", "velocity v, NED"),
    Field(
        "initial",
        "attitude",
        "`identity`, 3 rows of 3 numbers, or [w, x, y, z]",
        "",
        "identity",
        "body FRD -> NED: a rotation matrix R (orthonormal within 2e-3, det +1; re-orthonormalised) "
        "or a unit quaternion, scalar first (norm within 2e-3 of 1)",
    ),
    Field("initial", "omega_frd", "3 numbers", "rad/s", "[0, 0, 0]", "angular velocity, body FRD"),
    # -- trajectory: circle
    Field("trajectory:circle", "type", "", "", REQUIRED, "a horizontal circle", choices=("circle",)),
    Field("trajectory:circle", "radius_m", "number", "m", REQUIRED, "radius r", gt=0.0),
    Field("trajectory:circle", "omega_rad_s", "number", "rad/s", REQUIRED, "angular rate w; non-zero, < 0 turns back"),
    Field("trajectory:circle", "center_ned", "3 numbers", "m", "[0, 0, 0]", "centre, NED"),
    Field("trajectory:circle", "yaw_rad", "number", "rad", "0", "heading of b_1d from north (0: b_1d = [1, 0, 0])"),
    # -- trajectory: hold
    Field("trajectory:hold", "type", "", "", REQUIRED, "a fixed point", choices=("hold",)),
    Field("trajectory:hold", "position_ned", "3 numbers", "m", REQUIRED, "the point, NED"),
    Field("trajectory:hold", "yaw_rad", "number", "rad", "0", "heading of b_1d from north (0: b_1d = [1, 0, 0])"),
    # -- trajectory: figure8, lissajous, min_snap (autopilot/laws/trajectory_shapes.py)
    Field("trajectory:figure8", "type", "", "", REQUIRED, "a horizontal figure-eight", choices=("figure8",)),
    Field("trajectory:figure8", "amplitude_m", "number", "m", REQUIRED, "half-length a along north", gt=0.0),
    Field("trajectory:figure8", "omega_rad_s", "number", "rad/s", REQUIRED, "w: one loop in 2 pi / |w|; non-zero"),
    Field("trajectory:figure8", "center_ned", "3 numbers", "m", "[0, 0, 0]", "the crossing point, NED"),
    Field("trajectory:figure8", "yaw_rad", "number", "rad", "0", "heading of b_1d from north (0: b_1d = [1, 0, 0])"),
    Field("trajectory:lissajous", "type", "", "", REQUIRED, "a Lissajous curve", choices=("lissajous",)),
    Field("trajectory:lissajous", "amplitude_ned", "3 numbers", "m", REQUIRED, "amplitude per axis, NED", ge=0.0),
    Field("trajectory:lissajous", "omega_ned", "3 numbers", "rad/s", REQUIRED, "angular rate per axis"),
    Field("trajectory:lissajous", "phase_ned", "3 numbers", "rad", "[0, 0, 0]", "phase per axis"),
    Field("trajectory:lissajous", "center_ned", "3 numbers", "m", "[0, 0, 0]", "centre, NED"),
    Field("trajectory:lissajous", "yaw_rad", "number", "rad", "0", "heading of b_1d from north (0: b_1d = [1, 0, 0])"),
    Field("trajectory:min_snap", "type", "", "", REQUIRED, "a minimum-snap polynomial", choices=("min_snap",)),
    Field("trajectory:min_snap", "waypoints_ned", "list of 3 numbers", "m", REQUIRED, "2 to 100 points, NED"),
    Field("trajectory:min_snap", "waypoint_t_s", "list of numbers", "s", REQUIRED, "one time per point, increasing"),
    Field("trajectory:min_snap", "yaw_rad", "number", "rad", "0", "heading of b_1d from north (0: b_1d = [1, 0, 0])"),
    # -- environment
    Field("environment", "drag", "mapping or `off`", "", "off", "aerodynamic drag (below); `off`: none"),
    Field(
        "environment",
        "tether",
        "mapping or `off`",
        "",
        "off",
        "tether (below); `off`: none. A `constraint` tether must reach the start: length_m >= |initial.position_ned|",
    ),
    Field(
        "environment",
        "wind_ned",
        "3 numbers",
        "m/s",
        "[0, 0, 0]",
        "wind velocity, NED (the air moves this way)",
        **_sim_range("SIM_WIND_N"),
    ),
    Field("environment", "ground", "true or false", "", "false", "a ground plane at z_ned = 0"),
    Field("environment", "turbulence", "mapping or `off`", "", "off", "Dryden turbulence (below); `off`: none"),
    Field(
        "environment",
        "com_offset_frd",
        "3 numbers",
        "m",
        "[0, 0, 0]",
        "centre of mass from the rotors' geometric centre, body FRD (SIM_COM_OFS_X/Y/Z; the controllers are not told)",
        **_sim_range("SIM_COM_OFS_X"),
    ),
    # -- drag
    Field(
        "drag",
        "mu1",
        "number",
        "N s/m",
        REQUIRED,
        "linear coefficient",
        **_sim_range("SIM_DRAG_MU1"),
    ),
    Field(
        "drag",
        "mu2",
        "number",
        "N s^2/m^2",
        REQUIRED,
        "quadratic coefficient",
        **_sim_range("SIM_DRAG_MU2"),
    ),
    # -- tether
    Field(
        "tether",
        "length_m",
        "number",
        "m",
        REQUIRED,
        "length l_t",
        **_sim_range("SIM_TETHER_LEN"),
    ),
    Field(
        "tether",
        "model",
        "",
        "",
        "constraint",
        "`constraint`: a physical rope (slack allowed); `paper`: the formula of eq. (6)",
        choices=("constraint", "paper"),
    ),
    # -- turbulence
    Field(
        "turbulence",
        "intensity_m_s",
        "number",
        "m/s",
        REQUIRED,
        "standard deviation sigma of each component",
        **_sim_range("SIM_WIND_TURB"),
    ),
    Field(
        "turbulence",
        "length_scale_m",
        "number",
        "m",
        "10",
        "length scale L (time scale L / airspeed, airspeed floored at 1 m/s)",
        **_sim_range("SIM_WIND_TURB_L"),
    ),
    Field("turbulence", "seed", "integer", "", "0", "seed of the noise", **_sim_range("SIM_WIND_SEED")),
    # -- events
    Field("events[]", "t_s", "number", "s", REQUIRED, "when, in simulated time; within [0, duration_s]"),
    Field(
        "events[]",
        "mass_kg",
        "number",
        "kg",
        "unchanged",
        "the true mass (the controllers are not told)",
        **_sim_range("SIM_MASS"),
    ),
    Field("events[]", "drag", "mapping or `off`", "", "unchanged", "new drag (as above); `off`: mu1 = mu2 = 0"),
    Field(
        "events[]",
        "wind_ned",
        "3 numbers",
        "m/s",
        "unchanged",
        "new wind velocity, NED",
        **_sim_range("SIM_WIND_N"),
    ),
    Field("events[]", "tether", "mapping or `off`", "", "unchanged", "new tether (as above); `off`: cut it"),
    Field(
        "events[]",
        "set",
        "mapping of SIM_* names to numbers",
        "",
        "unchanged",
        "any simulator parameter (e.g. SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.7), each within its range",
    ),
    Field("events[]", "failure", "mapping", "", "none", "a failure to inject (below)"),
    Field("events[]", "gust", "mapping", "", "none", "a 1-cosine gust (below)"),
    # -- failure
    Field("failure", "unit", "", "", REQUIRED, "the part (PX4's FAILURE_UNIT)", choices=tuple(UNIT_NAMES)),
    Field("failure", "type", "", "", REQUIRED, "what happens to it (PX4's FAILURE_TYPE)", choices=tuple(TYPE_NAMES)),
    Field("failure", "instance", "integer", "", "0", "which one, 1-based (motor number); 0 = all", ge=0, le=255),
    # -- gust
    Field("gust", "amplitude_ned", "3 numbers", "m/s", REQUIRED, "peak gust velocity A, NED", ge=-100.0, le=100.0),
    Field("gust", "duration_s", "number", "s", REQUIRED, "duration D", gt=0.0, le=3600.0),
)


SECTIONS["sensors"] = (
    "`sensors` (a mapping)",
    "The sensors as SIM_* parameters (`simulator/sensors/params.py`): every key is optional and takes the value of "
    "`base` when omitted. `sensors: ideal` (the default) publishes the truth; `sensors: realistic` is the set "
    'below ("Sensors"). A noise density per sqrt(Hz) gives std = density x sqrt(rate) at the sample rate.',
)


def _sensor_fields() -> tuple[Field, ...]:
    top = Field(
        "",
        "sensors",
        "`ideal`, `realistic` or a mapping",
        "",
        "ideal",
        "the IMU, compass, barometer and GPS models (below); `ideal`: the truth, GPS on at 10 Hz",
    )
    base = Field("sensors", "base", "", "", "ideal", "the set the omitted keys come from", choices=tuple(PRESETS))
    rows = []
    for key, name in SCENARIO_KEYS.items():
        spec = _SPEC[name]
        if key == "gps":
            rows.append(Field("sensors", key, "true or false", "", "base's (true)", f"`{name}`: GPS on (HIL_GPS)"))
            continue
        kind = "integer" if spec.type == "int" else "number"
        default = f"base's ({spec.default:g})"
        rows.append(
            Field("sensors", key, kind, spec.unit, default, f"`{name}`: {spec.description}", **_sim_range(name))
        )
    return (top, base, *rows)


FIELDS += _sensor_fields()


def field(section: str, key: str) -> Field:
    """The table's entry for ``key`` in ``section`` (KeyError if it has none)."""
    for f in FIELDS:
        if f.section == section and f.key == key:
            return f
    raise KeyError(f"{section or '(top level)'}.{key}")


def keys(section: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(required, optional) keys of ``section``, in table order."""
    fields = [f for f in FIELDS if f.section == section]
    if not fields:
        raise KeyError(section)
    return tuple(f.key for f in fields if f.required), tuple(f.key for f in fields if not f.required)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def schema_markdown() -> str:
    """The generated part of docs/scenarios.md (without the markers)."""
    lines: list[str] = []
    for section, (title, what) in SECTIONS.items():
        lines += [f"### {title}", "", what, ""]
        lines += ["| key | value | unit | default | limits | meaning |", "|---|---|---|---|---|---|"]
        for f in (f for f in FIELDS if f.section == section):
            default = "**required**" if f.required else _cell(f.default)
            cells = (
                f"`{f.key}`",
                _cell(f.value_text()),
                f.unit or "-",
                default,
                f.limits() or "-",
                _cell(f.description),
            )
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def render_doc(text: str) -> str:
    """``text`` (a docs/scenarios.md) with the part between the markers regenerated."""
    try:
        head, rest = text.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
    except ValueError:
        raise ValueError(f"{DOC_PATH.name}: the markers {BEGIN!r} and {END!r} are missing") from None
    return f"{head}{BEGIN}\n\n{schema_markdown()}\n{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m simulator.scenario_schema", description=__doc__.split("\n")[0])
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--write", action="store_true", help=f"regenerate the schema in {DOC_PATH.name}")
    group.add_argument("--check", action="store_true", help=f"exit 1 if {DOC_PATH.name} is out of date")
    args = parser.parse_args(argv)
    if not (args.write or args.check):
        sys.stdout.write(schema_markdown())
        return 0
    current = Path(DOC_PATH).read_text(encoding="utf-8")
    wanted = render_doc(current)
    if args.check:
        if current != wanted:
            sys.stderr.write(f"{DOC_PATH}: out of date; run python -m simulator.scenario_schema --write\n")
            return 1
        return 0
    if current != wanted:
        DOC_PATH.write_text(wanted, encoding="utf-8")
    sys.stdout.write(f"{DOC_PATH}: {'updated' if current != wanted else 'up to date'}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
