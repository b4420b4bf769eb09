"""Issue 26 rows 1, 3 and 6 through the real processes and the ``sitl-gcs`` command line: the
tools watch the vehicle and exit non-zero with the reason when it crashed, flipped or was
disarmed by a failsafe; a sensor failure on the truth says it has no effect.

- ``takeoff 3`` waits until the vehicle holds at 3 m (exit 0, "holding at");
- ``failure gyro garbage`` with EST_TYPE 0: ACCEPTED with "no effect on the flight";
- ``param set CTRL_TYPE 2`` (Lee) then ``circle --radius 2 --omega 1``: exit 0, ends holding;
- ``failure motor off -n 1``, then ``goto 0 0 -3``: the vehicle flips, the failure detector
  disarms it (STATUSTEXT), and goto exits 1 naming it; a take-off lying tilted is refused.
"""

from __future__ import annotations

import io
import subprocess
import sys

import pytest

from gcs_tools.cli import main

from .harness import REPO

pytestmark = pytest.mark.timeout(240)


def gcs(rig, *argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main([*argv, "--connect", f"udpout:127.0.0.1:{rig.ports.gcs_local}", "--timeout", "10"], out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def test_the_readme_commands_then_a_motor_failure_through_the_tools(rig):
    rig.gcs.wait_heartbeat()
    code, out, err = gcs(rig, "takeoff", "3")
    assert code == 0, out + err
    assert "takeoff 3 m: ACCEPTED" in out and "holding at N E D" in out, out

    code, out, err = gcs(rig, "failure", "gyro", "garbage")
    assert code == 0, out + err
    assert "ACCEPTED" in out and "no effect on the flight" in out, out
    assert gcs(rig, "failure", "gyro", "ok")[0] == 0

    assert gcs(rig, "param", "set", "CTRL_TYPE", "2")[0] != 0  # not while flying: docs/hand-run.md sets it first
    code, out, err = gcs(rig, "circle", "--radius", "2", "--omega", "1", "--duration", "4")
    assert code == 0, out + err
    assert "then: holding at" in out, out

    # the motor fails while the vehicle holds: the rotor-loss override (FT_ENABLE 1, the default,
    # issue 20) keeps it flying, and land brings it down and disarms it, on sitl-sim's defaults
    # (no yaw damping, no rotor inertia, no motor lag): the law's gain holds a plant with or
    # without the rotors' gyroscopic coupling (FT_ROTOR_J_MIN; docs/rotor-loss.md)
    code, out, err = gcs(rig, "failure", "motor", "off", "-n", "1")
    assert code == 0, out + err
    code, out, err = gcs(rig, "land")
    assert code == 0 and "landed and disarmed" in out, out + err
    assert gcs(rig, "failure", "motor", "ok", "-n", "1")[0] == 0

    # without the override the failure detector's flip: goto exits 1 saying so, the vehicle is
    # disarmed, and a take-off from lying tilted is refused
    assert gcs(rig, "param", "set", "FT_ENABLE", "0")[0] == 0
    code, out, err = gcs(rig, "takeoff", "3")
    assert code == 0, out + err
    code, out, err = _goto_while_motor_1_fails(rig)
    assert code == 1 and "goto [+6.00 +0.00 -3.00] failed:" in err and "flip detected" in err, err
    code, out, err = gcs(rig, "disarm")
    assert code == 0 and "ACCEPTED" in out  # already disarmed by the failure detector
    code, out, err = gcs(rig, "failure", "motor", "ok", "-n", "1")
    assert code == 0
    code, out, err = gcs(rig, "takeoff", "3", "--no-wait")
    # lying tilted: refused; landed on its feet: it may fly again
    assert ("vehicle tilted" in out and code == 1) or code == 0, out + err


def _goto_while_motor_1_fails(rig) -> tuple[int, str, str]:
    """``sitl-gcs goto 6 0 -3`` as its own process, motor 1 off once it is on its way."""
    url = f"udpout:127.0.0.1:{rig.ports.gcs_local}"
    p = subprocess.Popen(
        [sys.executable, "-m", "gcs_tools", "goto", "6", "0", "-3", "--connect", url, "--timeout", "10"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        first = p.stdout.readline()
        assert "ACCEPTED" in first, first + p.stderr.read()
        code, out, err = gcs(rig, "failure", "motor", "off", "-n", "1")
        assert code == 0, out + err
        out, err = p.communicate(timeout=60.0)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p.returncode, first + out, err


@pytest.mark.parametrize("ctrl_type", ["1", "2", "3"])  # paper-adaptive, lee, pid (paper: the test above)
def test_every_baseline_flies_the_readme_circle_from_the_ground(rig, ctrl_type):
    """Row 1 as written: the controller selected on the ground, take-off, the circle centred on the
    vehicle, then land: every command exits 0, nothing detected, landed and disarmed."""
    rig.gcs.wait_heartbeat()
    assert gcs(rig, "param", "set", "CTRL_TYPE", ctrl_type)[0] == 0
    code, out, err = gcs(rig, "takeoff", "3")
    assert code == 0, out + err
    code, out, err = gcs(rig, "circle", "--radius", "2", "--omega", "1")
    assert code == 0, out + err
    assert "ramp-in from" in err and "then: holding at" in out, err + out
    assert "detected" not in err
    code, out, err = gcs(rig, "land")
    assert code == 0, out + err
    rig.gcs.wait_armed(False, timeout=60.0)  # landed and disarmed (a flip would have said so above)


def test_mission_start_watches_the_flight_to_its_end(rig, tmp_path):
    rig.gcs.wait_heartbeat()
    f = tmp_path / "hop.yaml"
    f.write_text("- waypoint: [2, 0, -2]\n- land\n")
    assert gcs(rig, "mission", "upload", str(f))[0] == 0
    assert gcs(rig, "arm")[0] == 0
    code, out, err = gcs(rig, "mission", "start")
    assert code == 0, out + err
    assert "mission start: ACCEPTED" in out and "mission: done, landed and disarmed at" in out, out
