"""docs/plugins.md's commands, run in order as written (its ```console blocks), in a scratch
directory whose `docs` is the repository's. One substitution, said in the page: `pip install
docs/examples/my_controller` puts the package into a directory on PYTHONPATH with the
entry-point metadata its pyproject.toml declares (a .dist-info read by importlib.metadata), not
into the test's virtual environment (which the other tests share, and which would need the
network to build a wheel). Every command must exit 0; what each printed is checked below."""

import os
import shlex
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # ~60 s: 2 flights in process, one through the processes, sweeps of 8 and 2 runs

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "plugins.md"
VENV_BIN = Path(sys.executable).parent


def console_lines() -> list[str]:
    text = PAGE.read_text(encoding="utf-8")
    blocks = text.split("```console\n")[1:]
    return [line for b in blocks for line in b.split("```", 1)[0].splitlines() if line.strip()]


def fake_install(package: Path, site: Path) -> None:
    """What `pip install PACKAGE` leaves for importlib.metadata: the modules and a .dist-info
    with the entry points of PACKAGE's pyproject.toml."""
    project = tomllib.loads((package / "pyproject.toml").read_text())["project"]
    for name in tomllib.loads((package / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]:
        shutil.copytree(package / name, site / name)
    dist = site / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    groups = project["entry-points"]
    (dist / "entry_points.txt").write_text(
        "".join(f"[{g}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) for g, eps in groups.items())
    )


def test_the_tutorial_commands_run(tmp_path):
    lines = console_lines()
    assert lines[0] == "pip install docs/examples/my_controller" and len(lines) == 7, lines
    work, site = tmp_path / "work", tmp_path / "site"
    work.mkdir()
    site.mkdir()
    (work / "docs").symlink_to(ROOT / "docs")
    env = {**os.environ, "PATH": f"{VENV_BIN}{os.pathsep}{os.environ['PATH']}"}
    env.pop("PYTHONPATH", None)
    outputs = []
    for line in lines:
        words = shlex.split(line)
        if words[:2] == ["pip", "install"]:
            fake_install(work / words[2], site)
            env["PYTHONPATH"] = str(site)
            continue
        run_env = dict(env)
        while "=" in words[0]:  # VAR=value prefixes
            k, v = words.pop(0).split("=", 1)
            run_env[k] = str(work / v) if k == "PYTHONPATH" else v
        run_env["PYTHONPATH"] = os.pathsep.join(filter(None, [run_env.get("PYTHONPATH"), env.get("PYTHONPATH")]))
        p = subprocess.run(words, cwd=work, env=run_env, capture_output=True, text=True, timeout=400)
        assert p.returncode == 0, f"{line}\n{p.stdout}\n{p.stderr}"
        outputs.append((line, p.stdout))
    in_process, processes, _sweep, summary, by_class, sweep_by_class = (out for _, out in outputs)
    assert "diverged=no" in in_process and "diverged=no" in processes and "diverged=no" in by_class
    assert "2 runs: 2 met the success criteria, 0 failed to fly" in sweep_by_class
    assert (work / "reports/my-pd-figure8/metrics.json").exists()
    for name in ("my-pd", "paper-adaptive", "lee", "pid"):
        assert name in summary
    assert "8 of 8 runs recorded; 0 failed to fly (error)" in summary, summary
