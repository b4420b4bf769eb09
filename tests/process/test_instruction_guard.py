"""The instruction-count guard (issue 21): the instructions per lockstep exchange that
``bench/instructions.py`` counts with valgrind's callgrind (the whole exchange, the simulator's
side, the autopilot's side) must not grow more than 10 % over ``bench/instructions_baseline.json``.
Updating the baseline is a reviewed commit that says why.

The count itself is skipped unless ``DIFFTRAJ_INSTRUCTION_GUARD=1`` (it needs valgrind and takes
minutes; and the baseline is to be re-measured once today's branches have merged). The
comparison's logic is checked always, on made-up numbers.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))

import instructions  # noqa: E402


def _result(exchange: int, simulator: int, autopilot: int) -> dict:
    return {"instructions_per_exchange": {"exchange": exchange, "simulator": simulator, "autopilot": autopilot}}


def test_guard_flags_growth_over_ten_percent_only():
    base = _result(1000, 400, 600)
    assert instructions.check(_result(1100, 400, 600), base) == []  # +10 % exactly: allowed
    assert instructions.check(_result(500, 200, 300), base) == []  # cheaper: fine
    bad = instructions.check(_result(1000, 441, 600), base)
    assert len(bad) == 1 and bad[0].startswith("simulator: 441")


@pytest.mark.skipif(
    os.environ.get("DIFFTRAJ_INSTRUCTION_GUARD") != "1", reason="DIFFTRAJ_INSTRUCTION_GUARD=1 enables it"
)
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
@pytest.mark.timeout(3600)
def test_instructions_per_exchange_within_ten_percent_of_the_baseline():
    baseline = json.loads(instructions.BASELINE.read_text())
    result = instructions.measure(baseline["n_exchanges"])
    assert result["checks"]["simulator_replay_same_bytes"] and result["checks"]["autopilot_replay_same_replies"]
    bad = instructions.check(result, baseline)
    assert bad == [], "; ".join(bad) + f"\nmeasured: {json.dumps(result['instructions_per_exchange'])}"
