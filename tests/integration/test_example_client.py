"""The README's pymavlink client (docs/examples/fly_circle.py) against real processes at real time,
run as the README says, after another ground station came and went (which arms the datalink-loss
failsafe: a client that sent no heartbeat was sent to HOLD by it).

Criteria: it exits 0, reports OFFBOARD, and the circle it flew with the paper's law lies outside
the commanded 2 m (no acceleration feed-forward in eq. 20: ~2.7 m on this circle at 2 m/s) but
within 1.2 m of it."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "fly_circle.py"


def test_readme_example_flies_the_circle_after_another_ground_station_left(rig_factory):
    rig = rig_factory(sim_args=("--speed", "1"))
    rig.gcs.drain(2.0)  # the earlier ground station: heartbeats, then gone
    rig.gcs.close()
    instance = rig.ports.gcs - 14550  # the example listens on 14550 + INSTANCE
    try:
        run = subprocess.run([sys.executable, str(EXAMPLE), str(instance)], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired as exc:
        raise AssertionError(f"the example hung\n{exc.stdout}\n{rig.tails()}") from None
    out = run.stdout + run.stderr
    assert run.returncode == 0, f"{out}\n{rig.tails()}"
    assert "mode OFFBOARD" in out, out
    radius = float(re.search(r"radius ([\d.]+) m", out)[1])
    assert 2.0 < radius < 3.2, out
