"""The README's pymavlink client (docs/examples/fly_circle.py) against real processes at real time,
run as the README says, after another ground station came and went (which arms the datalink-loss
failsafe: a client that sent no heartbeat was sent to HOLD by it).

Criteria: it joins the autopilot's GCS link (``udpout`` to its local port, as ``sitl-gcs``), takes
the system id it hears (here 6, as instance 5 has), exits 0, reports OFFBOARD, lands upright and
disarmed; the circle it flew with the paper's law lies outside the commanded 2 m (no acceleration
feed-forward in eq. 20: ~2.7 m on this circle at 2 m/s) but within 1.2 m of it. With nobody there,
``fly_circle.py N`` says in one line where it waited (18570 + N) and exits 1."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from gcs_tools.processes import free_udp_ports

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "fly_circle.py"


def test_readme_example_flies_the_circle_after_another_ground_station_left(rig_factory):
    rig = rig_factory(sim_args=("--speed", "1", "--sysid", "6"), autopilot_args=("--sysid", "6"))
    rig.gcs.drain(2.0)  # the earlier ground station: heartbeats, then gone
    rig.gcs.close()
    url = f"udpout:127.0.0.1:{rig.ports.gcs_local}"  # where `fly_circle.py N` goes for instance N
    try:
        run = subprocess.run([sys.executable, str(EXAMPLE), url], capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired as exc:
        raise AssertionError(f"the example hung\n{exc.stdout}\n{rig.tails()}") from None
    out = run.stdout + run.stderr
    assert run.returncode == 0, f"{out}\n{rig.tails()}"
    assert "mode OFFBOARD" in out, out
    assert "landed upright" in out and "system 6" in out, out
    radius = float(re.search(r"radius ([\d.]+) m", out)[1])
    assert 2.0 < radius < 3.2, out


def test_example_without_an_autopilot_says_where_it_waited_in_one_line():
    port = free_udp_ports(1)[0]  # nobody listens there
    instance = port - 18570
    run = subprocess.run(
        [sys.executable, str(EXAMPLE), str(instance), "--timeout", "2"], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 1
    assert run.stderr == "", run.stderr  # no traceback
    lines = run.stdout.strip().splitlines()
    assert lines == [f"fly_circle: no autopilot heartbeat on udpout:127.0.0.1:{port} in 2 s "
                     "(are sitl-sim and sitl-autopilot running?)"], run.stdout  # fmt: skip
