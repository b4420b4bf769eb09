"""Fixtures: the sitl-sim and sitl-autopilot processes on per-test loopback ports, with a GCS.

``rig`` is a started pair (sim first, ``--speed max``, lockstep reached); ``rig_factory(...)``
starts more or differently configured ones (see :func:`integration.harness.start_rig`). All of
them are stopped (SIGTERM, then SIGKILL) at the end of the test, pass or fail. The processes'
stderr/stdout and the autopilot's .tlog are in the test's ``tmp_path``.
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"  # before anything imports pymavlink's mavutil

import pytest  # noqa: E402

from .harness import Rig, start_rig  # noqa: E402


@pytest.fixture
def rig_factory(tmp_path, request):
    rigs: list[Rig] = []

    def make(
        sim_args=("--speed", "max"), autopilot_args=(), order="sim-first", wait=True, name=None, gcs_on="gcs"
    ) -> Rig:
        d = tmp_path / (name or f"rig{len(rigs)}")
        r = start_rig(d, sim_args, autopilot_args, order, wait, gcs_on)
        rigs.append(r)
        return r

    yield make
    failed = getattr(request.node, "rep_call", None)
    for r in rigs:
        r.stop()
        if failed is not None and failed.failed:
            print(r.tails())


@pytest.fixture
def rig(rig_factory) -> Rig:
    return rig_factory()
