"""docs/examples/cem_hover_rates.py, small: the cross-entropy search improves the rates-level
hover policy's return over its start on the same randomised episodes."""

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "cem_hover_rates.py"


def test_the_search_improves_on_its_start():
    spec = importlib.util.spec_from_file_location("cem_hover_rates", EXAMPLE)
    cem = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cem)
    lines = []
    start, end, theta = cem.search(
        iterations=2, population=6, elites=2, episodes=1, episode_s=1.0, seed=0, say=lines.append
    )
    assert end > start + 2.0, lines  # a return per episode of 50 steps (deterministic: fixed seeds)
    assert len(lines) == 4
