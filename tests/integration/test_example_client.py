"""The hand-run page's pymavlink client (docs/examples/fly_circle.py) against real processes at
real time, run as docs/hand-run.md says, after another ground station came and went (which arms
the datalink-loss failsafe: a client that sent no heartbeat was sent to HOLD by it).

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

from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.processes import free_udp_ports
from sitl_common import failures as F

from .harness import AUTOPILOT_COMP, EXIT_BOUND_S, OFFBOARD_MODE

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


def test_example_exits_non_zero_with_the_reason_when_the_vehicle_falls(rig_factory):
    """Issue 26 row 2: a vehicle that loses a motor during the circle falls and tilts over (a '+'
    quad cannot hold on three rotors); the example says so in one line and exits 1, not 0."""
    rig = rig_factory(sim_args=("--speed", "1"))
    url = f"udpout:127.0.0.1:{rig.ports.gcs_local}"
    p = subprocess.Popen([sys.executable, str(EXAMPLE), url], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        rig.gcs.wait_mode(OFFBOARD_MODE, armed=True, timeout=120.0)  # the example's circle
        rig.gcs.wait_sim_time(rig.gcs.sim_time_s() + 1.0, timeout=60.0)
        rig.gcs.mav.command_long_send(1, AUTOPILOT_COMP, F.MAV_CMD_INJECT_FAILURE, 0, F.UNIT_MOTOR, F.TYPE_OFF, 1,
                                      0, 0, 0, 0)  # fmt: skip
        ack = rig.gcs.wait_for("COMMAND_ACK", lambda m: m.command == F.MAV_CMD_INJECT_FAILURE and
                               m.result != mavlink2.MAV_RESULT_IN_PROGRESS, 10.0, AUTOPILOT_COMP)  # fmt: skip
        assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
        out, err = p.communicate(timeout=EXIT_BOUND_S)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 1, out + err
    last = out.strip().splitlines()[-1]
    assert re.fullmatch(r"fly_circle: the vehicle (tilted \d+ deg \(flipped\)|was disarmed in flight .*)", last), out
    assert "Traceback" not in err, err
