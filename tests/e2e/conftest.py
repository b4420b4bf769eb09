"""Shared e2e fixtures: each (scenario, controller) is flown through the processes once per
session at --speed max (per-run ports), and its report kept for every test that needs it."""

import pytest

from gcs_tools.runners.mavlink import run_one


class Flights:
    def __init__(self, root):
        self.root = root
        self.cache = {}

    def __call__(self, scenario: str, controller: str = "paper"):
        key = (scenario, controller)
        if key not in self.cache:
            out = self.root / f"{scenario}_{controller}"
            self.cache[key] = run_one(scenario, controller, report_dir=out, speed="max", plots=False)
        return self.cache[key]


@pytest.fixture(scope="session")
def flown(tmp_path_factory):
    return Flights(tmp_path_factory.mktemp("e2e_flights"))
