"""The hand-run workflow of ``sitl-gcs`` against the real processes (issue 14): tools join the
autopilot's GCS link as peers, so two at once both get live telemetry and their own answers; a
Ctrl-C during ``circle --upload`` leaves the simulator running; ``circle`` started in the air
centres the circle at the current altitude and ends at rest on it, holding."""

from __future__ import annotations

import io
import math
import re
import select
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace

import pytest

from gcs_tools.link import AUTOPILOT, SIMULATOR, mavlink2, open_autopilot
from gcs_tools.link.flight import autopilot_time_s

from .harness import AUTOPILOT_COMP, EXIT_BOUND_S, HOLD_MODE, REPO, sigint_as_at_a_terminal
from .test_flight import take_off

pytestmark = pytest.mark.timeout(180)


def peer_url(rig) -> str:
    """What a sitl-gcs tool uses by default: the autopilot's GCS link's own port."""
    return f"udpout:127.0.0.1:{rig.ports.gcs_local}"


def _sim_time_advances(gcs, within_s: float) -> bool:
    """Simulated time moves within ``within_s`` of wall time (LOCAL_POSITION_NED times)."""
    gcs.drain(0.1)
    t0 = gcs.latest[("LOCAL_POSITION_NED", AUTOPILOT_COMP)].time_boot_ms
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        gcs.drain(0.1)
        if gcs.latest[("LOCAL_POSITION_NED", AUTOPILOT_COMP)].time_boot_ms > t0:
            return True
    return False


def test_two_tools_at_once_both_get_live_telemetry_and_their_answers(rig):
    rig.gcs.wait_heartbeat()
    a = open_autopilot(peer_url(rig), 10.0)
    b = open_autopilot(peer_url(rig), 10.0)
    try:
        for link in (a, b):
            link.pump(0.3)
        firsts = [link.get("LOCAL_POSITION_NED", AUTOPILOT).time_boot_ms for link in (a, b)]
        for _ in range(10):  # interleaved, as two terminals would run them
            a.pump(0.1)
            b.pump(0.1)
        lasts = [link.get("LOCAL_POSITION_NED", AUTOPILOT).time_boot_ms for link in (a, b)]
        assert all(last > first for first, last in zip(firsts, lasts)), (firsts, lasts)
        # each one's requests are answered to it: TIMESYNC, a parameter, a simulator parameter
        assert autopilot_time_s(a) > 0 and autopilot_time_s(b) > 0
        assert a.param_get("COM_OF_UPL_H") == b.param_get("COM_OF_UPL_H") == 300.0
        assert a.param_get("SIM_SPEED", target=SIMULATOR) == b.param_get("SIM_SPEED", target=SIMULATOR)
    finally:
        a.close()
        b.close()


def test_ctrl_c_during_circle_upload_leaves_the_simulator_running(rig):
    gcs = rig.gcs
    take_off(gcs, 2.0, settle_s=0.5)
    # a long upload (150 s at 1 ms: ~155000 samples), so the Ctrl-C lands while the simulator is paused
    argv = [sys.executable, "-m", "gcs_tools", "circle", "--radius", "1", "--omega", "1", "--duration", "150"]
    argv += ["--sample-dt", "0.001", "--connect", peer_url(rig)]
    p = subprocess.Popen(
        argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=sigint_as_at_a_terminal
    )
    try:
        lines = []
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            if not select.select([p.stderr], [], [], 0.05)[0]:
                gcs.drain(0.05)  # stay the autopilot's peer (heartbeats): its texts come to us
                continue
            line = p.stderr.readline()
            if not line:
                break
            lines.append(line)
            # samples have reached the autopilot: a partial upload, of more trajectory (20 s at 1 ms)
            # than simulated time runs before the test asks for OFFBOARD (an upload whose end has
            # passed is dropped as stale, whoever sent it)
            if "uploading:" in line and int(line.split("uploading:")[1].split("/")[0]) >= 20000:
                break
        assert any("paused for the upload" in x for x in lines), "".join(lines)
        assert any("uploading:" in x for x in lines), "".join(lines)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=EXIT_BOUND_S)
        gcs.drain(0.1)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, "".join(lines) + err
    assert "Traceback" not in err
    # released by the tool itself: well before the simulator's own 3 s lease would do it
    assert _sim_time_advances(gcs, 2.0), "simulated time stands still after the interrupted upload"
    assert not [t for t in gcs.texts if "sim resumed" in t[2]], "the simulator had to resume by itself"

    # issue 26 row 4: the partial upload is not flown by a later `mode offboard` from another client
    # (this test's link, 255/190): refused while open, discarded once the tool's heartbeats stopped
    def said() -> str:  # STATUSTEXTs come in chunks of 50 characters
        return "".join(t[2] for t in gcs.texts)

    ack = gcs.set_mode(6)
    assert ack.result == mavlink2.MAV_RESULT_DENIED, gcs.texts[-3:]
    gcs.drain(0.2)
    # refused as incomplete; or already gone. Either way it is said: discarded once the tool's
    # heartbeats stopped, or once its samples' end passed unstarted (the simulator runs at
    # --speed max once resumed: 20 s of samples may pass before the 3 s silence does)
    assert "only its uploader can start it" in said() or "and no upload" in said(), gcs.texts[-4:]
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and "samples from 255/26 discarded: " not in said():
        gcs.drain(0.2)
    assert re.search(r"samples from 255/26 discarded: (its uploader went silent|its end passed)", said()), gcs.texts[
        -8:
    ]
    assert gcs.set_mode(6).result == mavlink2.MAV_RESULT_DENIED
    gcs.wait_mode(HOLD_MODE, armed=True)


def test_circle_in_the_air_centres_at_the_current_altitude_and_ends_at_rest(rig):
    from gcs_tools.commands import circle

    gcs = rig.gcs
    here = take_off(gcs, 3.0, settle_s=1.0)
    args = SimpleNamespace(
        radius=0.5, omega=1.0, center=None, duration=3.0, yaw=0.0, upload=True, stream=False, rate=50.0,
        sample_dt=0.005, then="hold", connect=peer_url(rig), instance=0, timeout=10.0, signing_key=None,
    )  # fmt: skip
    out, err = io.StringIO(), io.StringIO()
    code = circle.run(args, out, err)
    assert code == 0, err.getvalue()
    centre = next(line for line in err.getvalue().splitlines() if "centre N E D" in line)
    d = float(centre.split("[", 1)[1].split("]", 1)[0].split()[2])
    assert abs(d - here.z) < 0.3, (centre, here.z)  # not 2.5 m higher, as when taken for landed
    assert "in the air" in centre
    assert "then: holding at" in out.getvalue()
    gcs.drain(1.0)  # what queued up while the tool flew
    gcs.wait_mode(HOLD_MODE, armed=True)
    end = [float(v) for v in out.getvalue().split("holding at N E D [", 1)[1].split("]", 1)[0].split()]
    lp = gcs.latest[("LOCAL_POSITION_NED", AUTOPILOT_COMP)]
    assert math.dist((lp.x, lp.y, lp.z), end) < 0.3, ((lp.x, lp.y, lp.z), end)
    assert math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2) < 0.3


def test_mission_file_uploaded_and_flown_through_sitl_gcs(rig, tmp_path):
    """``sitl-gcs mission upload FILE`` then ``mission start``: the vehicle reaches each item in
    order (MISSION_ITEM_REACHED) and lands where the mission ends; a bad file changes nothing."""
    from gcs_tools.commands import mission

    gcs = rig.gcs
    take_off(gcs, 3.0, settle_s=1.0)
    f = tmp_path / "square.yaml"
    f.write_text("- waypoint: [3, 0, -3]\n- loiter: 1\n- waypoint: [3, 3, -4]\n- land\n")

    def sitl_gcs_mission(action: str, file=None, watched=False):
        args = SimpleNamespace(
            action=action,
            file=file,
            connect=peer_url(rig),
            instance=0,
            timeout=10.0,
            signing_key=None,
            no_wait=action == "start" and not watched,
        )
        out, err = io.StringIO(), io.StringIO()
        # The tool runs beside this test's ground station, which keeps reading as a real one
        # does: at --speed max a station that stops reading for the tool's second overflows its
        # socket buffer (~200 datagrams), and the kernel drops what the vehicle says meanwhile
        # (MISSION_ITEM_REACHED 0 and 1 among it).
        with ThreadPoolExecutor(1) as pool:
            done = pool.submit(mission.run, args, out, err)
            while not done.done():
                gcs.drain(0.02)
            return done.result(), out.getvalue() + err.getvalue()

    bad = tmp_path / "bad.yaml"
    bad.write_text("- waypoint: [3, 0]\n")
    code, text = sitl_gcs_mission("upload", bad)
    assert code == 2 and f"{bad}: item 0:" in text, text
    code, text = sitl_gcs_mission("upload", f)
    assert code == 0 and "4 items: ACCEPTED" in text, text
    reached = []
    gcs.observers.append(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and reached.append(m.seq))
    code, text = sitl_gcs_mission("start")
    assert code == 0 and "mission start: ACCEPTED" in text, text
    gcs.wait_armed(False, timeout=90.0)  # landed and disarmed at the end
    assert sorted(set(reached)) == reached[: len(set(reached))] and {0, 1, 2} <= set(reached), reached
    lp = gcs.position()
    assert math.dist((lp.x, lp.y), (3.0, 3.0)) < 0.5 and abs(lp.z) < 0.3, lp
