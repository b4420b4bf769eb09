"""sitl-gcs: bad input gives one clear line and a non-zero status; a short in-process run works."""

import io
import json

import pytest

from gcs_tools.cli import main


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize(
    "argv, message",
    [
        ((), "COMMAND is required"),
        (("frobnicate",), "invalid choice"),
        (("scenario", "--in-process"), "give NAME|FILE or --all"),
        (("scenario", "paper-1", "--all", "--in-process"), "need --report DIR"),
        (("scenario", "paper-1", "--in-process", "--controller", "paper,lee"), "need --report DIR"),
        (("scenario", "paper-1", "--in-process", "--controller", "paper,nope"), "'paper,nope': give one or more"),
        (("scenario", "--all", "--in-process"), "needs --report"),
        (("scenario", "no-such-scenario", "--in-process"), "no scenario named 'no-such-scenario'"),
        (("scenario", "paper-1", "--in-process", "--controller", "nope"), "'nope': give one or more of paper"),
        (("scenario", "paper-1", "--in-process", "--rate", "abc"), "'abc' is not a number"),
        (("scenario", "paper-1", "--in-process", "--rate", "300"), "integer multiple"),
        (("scenario", "paper-1", "--in-process", "--param", "PAP_KP"), "expected NAME=VALUE"),
        (("scenario", "paper-1", "--in-process", "--param", "PAP_KP=x"), "'x' is not a number"),
        (("scenario", "paper-1", "--in-process", "--param", "NOPE=1"), "NOPE"),
    ],
)
def test_bad_input_exits_non_zero_with_a_message(argv, message):
    code, out, err = run(*argv)
    assert code != 0
    assert message in err
    assert "Traceback" not in err and err.count("error:") >= 1


def test_scenario_file_that_is_not_yaml(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration_s: [\n")
    code, _, err = run("scenario", str(bad), "--in-process")
    assert code == 2 and "bad.yaml" in err and "Traceback" not in err


def test_short_in_process_run_writes_a_report(tmp_path):
    code, out, err = run(
        "scenario",
        "paper-1",
        "--in-process",
        "--controller",
        "pid",
        "--duration",
        "0.5",
        "--param",
        "CTRL_MASS=4.0",
        "--report",
        str(tmp_path),
        "--no-plots",
    )
    assert code == 0, err
    assert "sim/wall" in err and "paper-1 / pid" in err
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["controller"] == "pid" and doc["metadata"]["params"] == {"CTRL_MASS": 4.0}
    assert doc["metrics"]["run_duration_s"] == pytest.approx(0.5)


def test_help_exits_zero(capsys):
    assert main(["--help"]) == 0
    assert "scenario" in capsys.readouterr().out


def test_one_scenario_with_several_controllers_writes_one_comparison(tmp_path):
    """Issue 26: ``scenario FILE --controller lee,pid`` flies each and writes one comparison table
    and the overlaid figure, next to each run's own report (a copy of a shipped file: any file)."""
    src = tmp_path / "my-eight.yaml"
    src.write_text(
        open("config/scenarios/figure8.yaml", encoding="utf-8").read().replace("name: figure8", "name: my-eight")
    )
    code, out, err = run("scenario", str(src), "--in-process", "--controller", "lee,pid", "--duration", "2",
                         "--report", str(tmp_path / "r"))  # fmt: skip
    assert code == 0, err
    summary = tmp_path / "r" / "summary.md"
    assert f"comparison: {summary}" in out
    md = summary.read_text()
    for c in ("lee", "pid"):
        assert f"| my-eight | {c} | no |" in md
        assert (tmp_path / "r" / "my-eight" / c / "summary.md").is_file()
    assert "overlay_my-eight.png" in md and (tmp_path / "r" / "overlay_my-eight.png").is_file()
    assert "type: figure8" in md  # the scenario file, embedded
    doc = json.loads((tmp_path / "r" / "comparison.json").read_text())
    assert [r["controller"] for r in doc["runs"]] == ["lee", "pid"]


def test_all_with_a_file_flies_it_with_every_controller(tmp_path):
    """Issue 26: ``--all`` used to refuse a file; with one it is that file with every controller."""
    from autopilot.laws.controllers.registry import CONTROLLER_NAMES

    src = tmp_path / "mine.yaml"
    src.write_text(
        open("config/scenarios/min-snap.yaml", encoding="utf-8").read().replace("name: min-snap", "name: mine")
    )
    code, out, err = run("scenario", str(src), "--all", "--in-process", "--duration", "0.5", "--no-plots",
                         "--report", str(tmp_path / "r"))  # fmt: skip
    assert code == 0, err
    doc = json.loads((tmp_path / "r" / "comparison.json").read_text())
    assert [r["controller"] for r in doc["runs"]] == list(CONTROLLER_NAMES)
    assert {r["scenario"] for r in doc["runs"]} == {"mine"}
