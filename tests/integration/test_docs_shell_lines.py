"""Every shell line of README.md and docs/**/*.md (the ```sh and ```bash blocks) is checked by a test
(issue 26: the docs' `param set ... --sim` did not exist). Each line gets one scheme, and a line
no scheme takes fails :func:`test_every_documented_shell_line_has_a_scheme`:

- ``sitl-gcs ...``, ``sitl-sim ...``, ``sitl-autopilot ...``: parsed by the program's own argument
  parser (the same ``build_parser()`` the command runs), so a wrong option or value fails;
- ``sitl-gcs scenario ... --in-process``: run for real, with ``--duration 0.5`` (a file named
  ``my-run.yaml`` in the docs becomes a copy of a shipped scenario);
- the "Running it by hand" session's ``sitl-gcs`` lines (docs/hand-run.md, "The session": keygen,
  telemetry, takeoff, circle, goto, land, mission): run for real, in order, each to exit 0 with
  what its comment says, against real sitl-sim and sitl-autopilot processes (free ports,
  ``--speed max``; ``--connect`` to the rig's GCS link added; ``telemetry`` ended by SIGINT after
  a second; ``keygen`` writes in tmp), in :func:`test_the_hand_run_session_runs` (slow tier:
  ``-m "not slow"`` leaves it);
- ``python docs/examples/fly_circle.py``: run for real by tests/integration/test_example_client.py
  (here: the file exists);
- ``make X``: X is a target of the Makefile (``make -n X``, which runs nothing);
- ``. .venv/bin/activate``: what ``make`` creates (the Makefile's venv path);
- ``mavproxy.py ...``, ``dask scheduler|worker ...``: every option the line uses is in the tool's
  own ``--help`` (their behaviour is tested elsewhere: tests/clients for MAVProxy, tests/process
  for the Dask cluster);
- ``(...; echo "...") | mavproxy.py ...``: the mavproxy part as above (the piped text is MAVProxy's
  own command language, flown by tests/clients/test_mavproxy.py).
"""

from __future__ import annotations

import contextlib
import functools
import io
import re
import shlex
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
HAND_RUN = ROOT / "docs" / "hand-run.md"  # the manual's hand-run page (issue 24: moved from the README)
VENV_BIN = Path(sys.executable).parent
# The hand session's sitl-gcs commands in order, and what each must print when run in that order
# (every one exits 0: each does what its comment says; issue 26: `land` after a mission that ends
# landed and disarmed answered DENIED).
HAND_RUN_EXPECT = (
    ("keygen", "wrote a new signing key"),
    ("telemetry", ""),
    ("takeoff", "holding at"),
    ("circle", "then: holding at"),
    ("goto", "goto: there, at"),
    ("land", "land: landed and disarmed at"),
    ("mission", "mission upload: 7 items: ACCEPTED"),
    ("mission", "mission: done, landed and disarmed at"),
)


def shell_lines() -> list[tuple[str, str]]:
    """(where, line) of every command in the docs' sh/bash blocks: continuation lines joined,
    comments and blank lines dropped; ``&&`` and ``;`` chains split into their commands."""
    out = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for block in re.finditer(r"```(?:sh|bash)\n(.*?)```", text, re.S):
            joined = block.group(1).replace("\\\n", " ")
            for k, raw in enumerate(joined.splitlines()):
                words = shlex.split(raw, comments=True)
                if words:
                    out.append((f"{path.name} block at {block.start()} line {k + 1}", shlex.join(words)))
    return out


def _commands(line: str) -> list[list[str]]:
    words = shlex.split(line)
    cmds, cur = [], []
    for w in words:
        if w in ("&&", ";", "|", "&"):
            cmds.append(cur)
            cur = []
        else:
            cur.append(w)
    return [c for c in [*cmds, cur] if c]


def _parser(prog: str):
    if prog == "sitl-gcs":
        from gcs_tools.cli import build_parser
    elif prog == "sitl-sim":
        from simulator.__main__ import build_parser
    else:
        from autopilot.__main__ import build_parser
    return build_parser()


def _parses(prog: str, argv: list[str]) -> None:
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            _parser(prog).parse_args(argv)
        except SystemExit:  # sitl-sim's and sitl-autopilot's parsers: usage on stderr
            raise AssertionError(f"{prog} {shlex.join(argv)}: {err.getvalue().strip()}") from None
        except ValueError as exc:  # sitl-gcs's parser raises its UsageError
            raise AssertionError(f"{prog} {shlex.join(argv)}: {exc}") from None


@functools.cache
def _help(tool: tuple[str, ...]) -> str:
    exe = shutil.which(tool[0], path=str(VENV_BIN)) or shutil.which(tool[0])
    assert exe, f"{tool[0]} is not installed"
    run = subprocess.run([exe, *tool[1:], "--help"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    return run.stdout + run.stderr


def _help_has_options(tool: list[str], options: list[str]) -> None:
    text = _help(tuple(tool))
    for opt in options:
        assert re.search(rf"(?<![\w-]){re.escape(opt)}(?![\w-])", text), f"{shlex.join(tool)} --help lacks {opt}"


def check(cmd: list[str]) -> str:
    """Check one command by its scheme (module docstring); returns the scheme's name."""
    prog, args = cmd[0], cmd[1:]
    if prog in ("sitl-gcs", "sitl-sim", "sitl-autopilot"):
        _parses(prog, args)
        return "parsed"
    if prog == "make":
        run = subprocess.run(["make", "-n", *args], cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert run.returncode == 0, f"make -n {shlex.join(args)}: {run.stderr}"
        return "make target"
    if prog == "." and args == [".venv/bin/activate"]:
        assert "VENV := .venv" in (ROOT / "Makefile").read_text()
        return "venv"
    if prog == "python" and args and args[0] == "docs/examples/fly_circle.py":
        assert (ROOT / args[0]).is_file()
        return "run by tests/integration/test_example_client.py"
    if prog == "mavproxy.py":
        _help_has_options(["mavproxy.py"], [a.split("=")[0] for a in args if a.startswith("--")])
        return "--help"
    if prog == "dask" and args and args[0] in ("scheduler", "worker"):
        _help_has_options(["dask", args[0]], [a for a in args if a.startswith("--")])
        return "--help"
    if prog in ("sleep", "echo") or prog.startswith("("):
        return "piped text"
    raise AssertionError(f"no scheme for {shlex.join(cmd)}")


LINES = shell_lines()


def test_every_documented_shell_line_has_a_scheme():
    assert len(LINES) > 40  # the extraction finds the blocks
    for where, line in LINES:
        for cmd in _commands(line):
            try:
                check(cmd)
            except AssertionError as exc:
                raise AssertionError(f"{where}: {line}\n{exc}") from None


def test_every_page_with_shell_lines_is_checked():
    """The discovery covers every page the manual moved to (issue 24), and each one's lines are found."""
    with_blocks = {
        p for p in [ROOT / "README.md", *(ROOT / "docs").rglob("*.md")] if re.search(r"```(?:sh|bash)\n", p.read_text())
    }
    assert with_blocks <= set(DOCS)
    found = {where.split(" block at ")[0] for where, _ in LINES}
    assert {p.name for p in with_blocks} <= found
    for page in ("hand-run.md", "security.md", "sensors.md", "fleet.md", "sweeps.md"):
        assert page in found, page
    hand = _hand_run_block()
    assert hand and all(line.startswith("sitl-gcs ") for line in hand)


def test_the_docs_param_set_line_is_one_the_tool_takes():
    """The line that used to say `param set SIM_GPS_LAG_MS 200 --sim` (no such option)."""
    text = (ROOT / "docs" / "scenarios.md").read_text()
    assert "200 --sim" not in text
    _parses("sitl-gcs", ["param", "set", "SIM_GPS_LAG_MS", "200"])
    with pytest.raises(AssertionError, match="unrecognized arguments: --sim"):
        _parses("sitl-gcs", ["param", "set", "SIM_GPS_LAG_MS", "200", "--sim"])


IN_PROCESS = [line for _, line in LINES if line.startswith("sitl-gcs scenario") and "--in-process" in line]


@pytest.mark.parametrize("line", IN_PROCESS)
def test_documented_in_process_scenarios_run(line, tmp_path):
    from gcs_tools.cli import main

    argv = shlex.split(line)[1:]
    if "my-run.yaml" in argv:
        mine = tmp_path / "my-run.yaml"
        shutil.copy(ROOT / "config" / "scenarios" / "paper-1.yaml", mine)
        argv[argv.index("my-run.yaml")] = str(mine)
    if "--report" in argv:  # into the test's directory, not the working tree
        argv[argv.index("--report") + 1] = str(tmp_path / "report")
    out, err = io.StringIO(), io.StringIO()
    assert main([*argv, "--duration", "0.5"], out=out, err=err) == 0, err.getvalue()
    several = "--controller" in argv and "," in argv[argv.index("--controller") + 1]
    assert ("comparison: " if several else "diverged=no") in out.getvalue(), out.getvalue()


def _hand_run_block() -> list[str]:
    text = HAND_RUN.read_text(encoding="utf-8")
    block = text.split("## The session", 1)[1].split("```sh\n", 1)[1].split("```", 1)[0]
    lines = [shlex.join(shlex.split(raw, comments=True)) for raw in block.splitlines()]
    return [line for line in lines if line.startswith("sitl-gcs ")]


@pytest.mark.slow
def test_the_hand_run_session_runs(rig_factory, tmp_path):
    """The hand-run page's session, its sitl-gcs lines in order against real processes."""
    rig = rig_factory()  # sitl-sim --speed max + sitl-autopilot on free ports
    url = f"udpout:127.0.0.1:{rig.ports.gcs_local}"
    cmds = [cmd for line in _hand_run_block() for cmd in _commands(line)]
    assert [c[1] for c in cmds] == [tool for tool, _ in HAND_RUN_EXPECT]
    bounds = 600.0  # an upper bound only, for a hung tool: the judgement is each exit code
    for cmd, (_, expect) in zip(cmds, HAND_RUN_EXPECT, strict=True):
        if cmd[1] == "keygen":  # the rig has its pair's key; the user's line writes one (here: in tmp)
            argv = [str(VENV_BIN / "sitl-gcs"), "keygen", str(tmp_path / cmd[2])]
            run = subprocess.run(argv, capture_output=True, text=True, timeout=bounds)
            assert run.returncode == 0 and (tmp_path / cmd[2]).stat().st_size > 0, run.stdout + run.stderr
            assert expect in run.stdout + run.stderr, run.stdout + run.stderr
            continue
        argv = [str(VENV_BIN / "sitl-gcs"), *cmd[1:], "--connect", url]
        if cmd[1] == "telemetry":
            p = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            first = p.stdout.readline()  # one live status line
            p.send_signal(signal.SIGINT)
            out, err = p.communicate(timeout=bounds)
            assert first.strip(), err
            continue
        run = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=bounds)
        assert run.returncode == 0, f"{shlex.join(cmd)}: exit {run.returncode}\n{run.stdout}\n{run.stderr}"
        assert expect in run.stdout, f"{shlex.join(cmd)}: {expect!r} not said\n{run.stdout}\n{run.stderr}"
