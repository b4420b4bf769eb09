"""The MAVLink commands of ``sitl-gcs``: one module per command, each with
``add_arguments(parser)`` and ``run(args, out=None, err=None) -> int``.

:data:`COMMANDS` maps the sub-command name to (module name, one-line help); :func:`register`
adds them all to an argparse sub-parsers object, setting ``func`` to a ``(args, out, err)``
callable as ``gcs_tools.cli`` expects. (``scenario`` has its own parser in ``gcs_tools.cli``, which
hands MAVLink runs to :func:`gcs_tools.commands.scenario_mavlink.run`.)
"""

from __future__ import annotations

import importlib

COMMANDS = {
    "circle": ("circle", "fly a circle through the autopilot (arm, take off, upload or stream, offboard)"),
    "inject": ("inject", "change the simulator's mass, drag, tether or wind now or at simulated time T"),
    "telemetry": ("telemetry", "live one-line status of the autopilot"),
    "record": ("record", "record the autopilot's link to .tlog and CSV"),
    "plot": ("plot", "the paper's figures and report from a recorded log"),
    "keygen": ("keygen", "write a new MAVLink 2 signing key file (64 hex characters, mode 0600)"),
    "arm": ("arm", "arm the vehicle (MAV_CMD_COMPONENT_ARM_DISARM)"),
    "disarm": ("disarm", "disarm the vehicle (refused in flight unless --force)"),
    "takeoff": ("takeoff", "arm if needed and take off to ALT m (MAV_CMD_NAV_TAKEOFF), then hold"),
    "land": ("land", "land where the vehicle is (MAV_CMD_NAV_LAND)"),
    "rtl": ("rtl", "return to launch (MAV_CMD_NAV_RETURN_TO_LAUNCH)"),
    "mode": ("mode", "switch to a PX4 mode by name (MAV_CMD_DO_SET_MODE)"),
    "goto": ("goto", "fly to a local N E D point and hold there (MAV_CMD_DO_REPOSITION, global frame)"),
    "param": ("param", "get, set or list parameters (SIM_* are the simulator's)"),
    "mission": ("mission", "upload a mission file (YAML in local NED, or QGC WPL 110), start or clear it"),
    "resume": ("resume", "let simulated time run again if anyone paused the simulator"),
    "failure": (
        "failure",
        "inject a failure: UNIT TYPE [-n INSTANCE] (MAV_CMD_INJECT_FAILURE, relayed to the simulator)",
    ),
    "sweep": ("sweep", "a Monte-Carlo sweep of scenarios x controllers x swept values on Dask"),
    "view": ("view", "a live web page of the vehicle(s) on 127.0.0.1, with command buttons behind a token"),
    "compare": ("compare", "runs side by side in one self-contained HTML file (reports, run logs, tlogs)"),
    "fleet": (
        "fleet",
        "start N simulator + autopilot pairs (systems 1..N, GCS port 14550 shared), one status line each",
    ),
}


def module(name: str):
    return importlib.import_module(f"gcs_tools.commands.{COMMANDS[name][0]}")


def register(subparsers, names=tuple(COMMANDS), **parser_kwargs) -> dict:
    """Add the commands ``names`` to ``subparsers``; returns {name: parser}."""
    parsers = {}
    for name in names:
        mod = module(name)
        p = subparsers.add_parser(name, help=COMMANDS[name][1], description=COMMANDS[name][1], **parser_kwargs)
        mod.add_arguments(p)
        if p.description:  # module docstrings are reST; --help shows plain text
            p.description = p.description.replace("``", "")
        p.set_defaults(func=lambda args, out=None, err=None, _run=mod.run: _run(args, out, err))
        parsers[name] = p
    return parsers
