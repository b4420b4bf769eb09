"""What a report says about its scenario: the environment and the events in words, and the file
itself, embedded (a report read later, elsewhere, must not depend on a path that may have changed).
"""

from __future__ import annotations

from pathlib import Path

from gcs_tools.plots import event_label


def scenario_text(scenario) -> str | None:
    """The scenario file's contents as it was when the report was written (None: no file)."""
    source = getattr(scenario, "source", None)
    if not source:
        return None
    try:
        return Path(source).read_text(encoding="utf-8")
    except OSError:
        return None


def environment_lines(scenario) -> list[str]:
    """One line per part of the environment at t = 0 (drag, tether, wind, turbulence, ground,
    actuator, estimator, sensors), in words with units."""
    env = scenario.environment
    lines = []
    lines.append(
        "drag: " + ("off" if env.drag is None else f"mu1 {env.drag[0]:g} N s/m, mu2 {env.drag[1]:g} N s^2/m^2")
    )
    lines.append("tether: " + ("off" if env.tether is None else f"{env.tether.length_m:g} m ({env.tether.model})"))
    lines.append("wind NED: [" + ", ".join(f"{w:g}" for w in env.wind_ned_m_s) + "] m/s")
    turb = env.turbulence
    lines.append(
        "turbulence: "
        + ("off" if turb is None else f"Dryden sigma {turb.intensity_m_s:g} m/s, L {turb.length_scale_m:g} m, "
           f"seed {turb.seed}")
    )  # fmt: skip
    lines.append(f"ground: {'yes (z_ned = 0)' if env.ground else 'no'}")
    lines.append(f"actuator: {scenario.actuator}; estimator: {scenario.estimator}")
    sensors = ", ".join(f"{k} = {v:g}" for k, v in scenario.sensors) if scenario.sensors else "ideal"
    lines.append(f"sensors: {sensors}")
    return lines


def scenario_markdown(scenario) -> list[str]:
    """The report's 'Scenario' section: trajectory type, environment, events, and the file."""
    lines = ["## Scenario", "", f"- trajectory: {scenario.trajectory.type}, duration {scenario.duration_s:g} s"]
    lines += [f"- {x}" for x in environment_lines(scenario)]
    lines += ["", "Events:", ""]
    if scenario.events:
        lines += [f"- t = {e.t_s:g} s: {event_label(e)}" for e in scenario.events]
    else:
        lines.append("- none")
    text = scenario_text(scenario)
    lines += ["", f"The scenario file ({scenario.source}), as flown:" if text else "(no scenario file)", ""]
    if text:
        lines += ["```yaml", text.rstrip("\n"), "```"]
    lines.append("")
    return lines
