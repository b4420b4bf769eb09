"""Bad input files (issue 25, row 10 of the audit): each refused at load, in one line naming the
file and the key, before anything is built from it (``sitl_common.file_limits``); and mission
items the file check would have refused, sent straight to the autopilot's mission protocol,
refused at upload.

Files: scenarios (``omega_rad_s: 1e308``, ``duration_s: 1e300``, a 1e30 m radius, body rates of
1e308 rad/s, 150 events written small with a YAML alias, 10^5 events; ``make faults``: 10^6), a
vehicle of 1e300 kg, sweeps (``samples: 10^7``, a 10^4 x 10^4 grid), missions (10^5 items, 1001
items, ``speed: 1e9``, a 1e30 m waypoint). ``make test`` calls the loaders in process and one
command line per tool; ``make faults`` runs every file through its tool's command line
(``sitl-sim --scenario / --vehicle``, ``sitl-gcs sweep``, ``sitl-gcs mission upload``): exit
status 2, the last line of stderr names the file and the key, no traceback.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools import mission_file
from gcs_tools.commands.mission import upload
from gcs_tools.processes import REPO_ROOT, free_udp_ports
from gcs_tools.sweep.spec import load_spec
from simulator.scenario import load_scenario
from sitl_common.vehicle_config import ConfigError, load_vehicle

from .campaign import FULL, scaled

BIG_EVENTS = scaled(10**5, 10**6)
SCENARIO = (REPO_ROOT / "config/scenarios/paper-1-free.yaml").read_text()
VEHICLE = (REPO_ROOT / "config/vehicles/paper_quad.yaml").read_text()
SWEEP = (REPO_ROOT / "config/sweeps/circle-robustness.yaml").read_text()


def _scenario(tmp: Path, name: str, text: str) -> Path:
    p = tmp / f"{name}.yaml"
    p.write_text(text)
    return p


def _with_events(n: int, alias: bool) -> str:
    head = SCENARIO.replace("events: []", "events:")
    if alias:  # small on disk: one event, referred to n - 1 times
        return head + "  - &e {t_s: 1.0, mass_kg: 0.5}\n" + "  - *e\n" * (n - 1)
    return head + "".join(f"  - {{t_s: {i * 1e-5:.5f}, mass_kg: 0.5}}\n" for i in range(n))


def _sweep(tmp: Path, text: str) -> str:
    return text.replace("scenarios: [paper-2b]", f"scenarios: [{REPO_ROOT / 'config/scenarios/paper-2b.yaml'}]")


def _grid(values: int) -> str:
    axis = ", ".join(f"{1 + i * 1e-4:.4f}" for i in range(values))
    return (
        SWEEP.replace("events[0].mass_kg: [4.0, 5.0, 6.0, 7.0]", f"events[0].mass_kg: [{axis}]")
        .replace("environment.drag.mu1: [0.172, 0.86, 2.4]", f"environment.drag.mu1: [{axis}]")
        .replace("samples: 5", "samples: 1")
    )


def cases(tmp: Path) -> list[tuple[str, str, Path, str]]:
    """(case, tool, file, the key the message must name)."""
    out = []
    sc = [
        ("omega_rad_s 1e308", SCENARIO.replace("omega_rad_s: 0.7853981633974483", "omega_rad_s: 1.0e+308"),
         "trajectory.omega_rad_s"),
        ("duration_s 1e300", SCENARIO.replace("duration_s: 15.0", "duration_s: 1.0e+300"), "duration_s"),
        ("radius 1e30 m", SCENARIO.replace("radius_m: 2.0", "radius_m: 1.0e+30"), "trajectory.radius_m"),
        ("body rates 1e308", SCENARIO.replace("omega_frd: [0.0, 0.0, 0.0]", "omega_frd: [1.0e+308, 0.0, 0.0]"),
         "initial.omega_frd"),
        ("150 events (alias)", _with_events(150, alias=True), "events"),
        (f"{BIG_EVENTS} events", _with_events(BIG_EVENTS, alias=False), "(file)"),
    ]  # fmt: skip
    for name, text, key in sc:
        out.append((f"scenario: {name}", "scenario", _scenario(tmp, name.replace(" ", "_"), text), key))
    out.append(
        (
            "vehicle: mass 1e300 kg",
            "vehicle",
            _scenario(tmp, "heavy", VEHICLE.replace("mass_kg: ", "mass_kg: 1.0e+300 #", 1)),
            "mass_kg",
        )
    )
    out.append(
        (
            "sweep: samples 10^7",
            "sweep",
            _scenario(tmp, "samples", _sweep(tmp, SWEEP.replace("samples: 5", "samples: 10000000"))),
            "samples",
        )
    )
    out.append(("sweep: grid 10^8", "sweep", _scenario(tmp, "grid", _sweep(tmp, _grid(10_000))), "grid"))
    missions = [
        ("10^5 items", "- waypoint: [1, 0, -5]\n" * 10**5, "(file)"),
        ("1001 items", "- waypoint: [1, 0, -5]\n" * 1001, "1001 items"),
        ("speed 1e9", "- takeoff: 5\n- speed: 1.0e+9\n- waypoint: [1, 0, -5]\n", "item 1"),
        ("waypoint 1e30 m", "- takeoff: 5\n- waypoint: [1.0e+30, 0, -5]\n", "item 1"),
    ]
    for name, text, key in missions:
        out.append((f"mission: {name}", "mission", _scenario(tmp, "m_" + name.replace(" ", "_"), text), key))
    return out


def _load(tool: str, path: Path) -> str:
    """The loader's one-line refusal, in process."""
    loaders = {"scenario": load_scenario, "vehicle": load_vehicle, "sweep": load_spec, "mission": mission_file.load}
    with pytest.raises((ConfigError, mission_file.MissionFileError, ValueError)) as exc:
        loaders[tool](path)
    return str(exc.value)


def _command_line(tool: str, path: Path, out_dir: Path) -> tuple[int, str]:
    """(exit status, stderr) of the tool's command line on ``path``."""
    port = str(free_udp_ports(1)[0])
    sim, gcs = (str(Path(sys.executable).parent / name) for name in ("sitl-sim", "sitl-gcs"))
    argv = {
        "scenario": [sim, "--scenario", str(path), "--port", port],
        "vehicle": [sim, "--vehicle", str(path), "--port", port],
        "sweep": [gcs, "sweep", str(path), "--report", str(out_dir)],
        "mission": [gcs, "mission", "upload", str(path), "--connect", f"udpout:127.0.0.1:{port}"],
    }[tool]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120, cwd=REPO_ROOT)
    return r.returncode, r.stderr


def test_bad_files_are_refused_in_one_line_naming_the_file_and_the_key(tmp_path, figures):
    refused = {}
    by_cli_tools: set[str] = set()
    for case, tool, path, key in cases(tmp_path):
        t0 = time.monotonic()
        if FULL or tool not in by_cli_tools:
            by_cli_tools.add(tool)
            status, err = _command_line(tool, path, tmp_path / "out")
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert status == 2 and lines, (case, status, err)
            assert "Traceback" not in err, (case, err)
            message = lines[-1]
        else:
            message = _load(tool, path)
        assert "\n" not in message and str(path) in message and key in message, (case, message)
        refused[case] = (time.monotonic() - t0, message.split(f"{path}: ", 1)[-1])
    figures.record(
        "bad files (scenario, vehicle, sweep, mission)",
        "each refused at load in one line naming the file and the key, no traceback",
        files=len(refused),
        slowest_s=max(t for t, _m in refused.values()),
        **{case: message[:90] for case, (_t, message) in refused.items()},
    )


def _item(command: int, params, x=0, y=0, z=0.0, frame=mavlink2.MAV_FRAME_MISSION) -> mission_file.Item:
    return mission_file.Item(frame, command, tuple(params), x, y, z)


def test_mission_items_beyond_the_limits_are_refused_at_upload(hover, figures):
    """Items sent straight to the protocol (no file check): a speed of 1e9 m/s, a waypoint 1e30 m
    away (MISSION_ITEM_INT's int32 x/y at their extreme in the local frame is 214 km; the global
    frame's extreme is beyond +-90 deg latitude)."""
    h = hover
    link = h.gcs.link
    link.select_system(1)
    takeoff = _item(mavlink2.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, float("nan")), mission_file.UNSET, mission_file.UNSET,
                    5.0, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)  # fmt: skip
    bad = {
        "speed 1e9 m/s": _item(mavlink2.MAV_CMD_DO_CHANGE_SPEED, (1, 1e9, -1, 0)),
        "waypoint 214 km (int32 extreme, local)": _item(
            mavlink2.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, float("nan")), 2**31 - 2, 0, -5.0, mavlink2.MAV_FRAME_LOCAL_NED
        ),
        "waypoint at latitude 214 deg": _item(
            mavlink2.MAV_CMD_NAV_WAYPOINT,
            (0, 0, 0, float("nan")),
            2**31 - 2,
            0,
            5.0,
            mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        ),  # fmt: skip
    }
    results = {}
    for name, item in bad.items():
        since = len(link.statustexts)
        result = upload(link, [takeoff, item])
        link.pump(0.2)
        results[name] = (result, link.recent_statustext(since))
    figures.record(
        "mission items beyond the limits, at upload",
        "every mission refused with a MISSION_ACK error and the reason",
        **{name: f"{r} ({why})"[:90] for name, (r, why) in results.items()},
    )
    for name, (result, why) in results.items():
        assert result != mavlink2.MAV_MISSION_ACCEPTED, (name, why)
        assert why, name
