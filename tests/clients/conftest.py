"""Fixtures for the real-client tests: the same process harness as tests/integration.

The clients are a test extra (``mavsdk-grpc``, ``MAVProxy``); a test whose client is not
importable is skipped with the reason. The rigs run the simulator at a modest speed (``--speed
2``): the clients keep wall-clock timeouts (MAVSDK's offboard wants an OFFBOARD heartbeat within
~3 s of wall time).
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"  # before anything imports pymavlink's mavutil

import pytest  # noqa: E402
from integration.harness import Rig, start_rig  # noqa: E402

CLIENT_SIM_ARGS = ("--speed", "2")


@pytest.fixture
def rig_factory(tmp_path):
    rigs: list[Rig] = []

    def make(sim_args=CLIENT_SIM_ARGS, autopilot_args=(), order="sim-first", wait=True, name=None, gcs_on="gcs") -> Rig:
        r = start_rig(tmp_path / (name or f"rig{len(rigs)}"), sim_args, autopilot_args, order, wait, gcs_on)
        rigs.append(r)
        return r

    yield make
    for r in rigs:
        r.stop()
