"""An empty or truncated run log is a failed run with its reason, never metrics (issue 26: a
through-the-processes run came back as one sample, duration 0, every error exactly 1 m, and the
report called it "not diverged")."""

import io

import numpy as np
import pytest
from test_metrics import circle, make_log

from gcs_tools import cli
from gcs_tools.metrics import MIN_RUN_SAMPLES, IncompleteRun, check_complete, incomplete_reason
from gcs_tools.runners.mavlink import load


@pytest.fixture(scope="module")
def case1():
    return load("paper-1", 2.0)


def _log(case1, t_end_s, n=None, **meta):
    t = np.linspace(0.0, t_end_s, n or max(2, int(round(t_end_s * 100)) + 1))
    x, _ = circle(t)
    return make_log(t, x, x + [1.0, 0.0, 0.0], **meta)


def test_a_log_over_the_scenario_is_a_run_and_a_short_or_empty_one_is_not(case1):
    assert incomplete_reason(_log(case1, 2.0), case1) is None
    assert incomplete_reason(_log(case1, 1.95), case1) is None  # within the 0.1 s tolerance
    one = make_log([0.0], np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0]]))
    assert "1 sample(s)" in incomplete_reason(one, case1)
    assert f"fewer than {MIN_RUN_SAMPLES}" in incomplete_reason(_log(case1, 2.0, n=5), case1)
    why = incomplete_reason(_log(case1, 1.0), case1)
    assert "spans 1.000 s of the scenario's 2 s" in why
    with pytest.raises(IncompleteRun, match="spans 1.000 s"):
        check_complete(_log(case1, 1.0), case1)
    # a run the runner stopped as diverged ended for its own, stated reason
    assert incomplete_reason(_log(case1, 1.0, diverged=True, diverge_reason="non-finite state"), case1) is None


def test_the_sweep_row_of_a_truncated_run_has_the_reason_and_no_metrics(case1, monkeypatch):
    from gcs_tools.sweep import run_task as rt

    monkeypatch.setattr(rt, "fly", lambda task, work_dir: (_log(case1, 0.5), case1))
    record = rt.run_task({"run_id": "x", "index": 0})
    assert record["metrics"] == {} and record["error"].startswith("IncompleteRun: the run log spans 0.500 s")


def test_sitl_gcs_scenario_exits_1_with_the_reason_on_a_truncated_log(case1, monkeypatch):
    import gcs_tools.runners.inprocess as inprocess

    monkeypatch.setattr(inprocess, "run_scenario", lambda *a, **k: _log(case1, 0.3))
    out, err = io.StringIO(), io.StringIO()
    code = cli.main(["scenario", "paper-1", "--in-process", "--duration", "2"], out=out, err=err)
    assert code == 1
    assert "IncompleteRun: the run log spans 0.300 s of the scenario's 2 s" in err.getvalue()
    assert "diverged" not in out.getvalue()  # no metrics printed
