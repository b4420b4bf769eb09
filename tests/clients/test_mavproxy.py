"""MAVProxy, headless (commands piped on stdin), on the autopilot's GCS link.

Criteria: MAVProxy detects vehicle 1:1, decodes the PX4 modes (Hold = LOITER, TAKEOFF), shows
the landed state and LOCAL_POSITION_NED, downloads the parameters (it tries MAVLink FTP first; the
autopilot NAKs it, so the fallback is quick), shows and sets one, arms with ``arm throttle``,
takes off with ``takeoff 2`` and lands with ``long NAV_LAND``. Every effect is checked also from our
own pymavlink GCS on the autopilot's API link (not only from MAVProxy's printout).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from integration.harness import HOLD_MODE, LAND_MODE, TAKEOFF_MODE, Proc

pytest.importorskip("MAVProxy", reason="MAVProxy is not installed (test extra: pip install MAVProxy)")

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")


class MavProxy:
    def __init__(self, rig, log_dir: Path):
        if not MAVPROXY.exists():
            pytest.skip(f"MAVProxy is importable but {MAVPROXY} is missing")
        log_dir.mkdir(parents=True, exist_ok=True)
        self.rig = rig
        self.proc = Proc(
            "mavproxy",
            [sys.executable, str(MAVPROXY), f"--master=udpin:127.0.0.1:{rig.ports.gcs}", "--no-state", "--nowait"],
            log_dir,
            stdin=subprocess.PIPE,
            cwd=log_dir,
            term_timeout=2.0,
        )  # it ignores SIGTERM for ~10 s; then the group is killed
        rig.procs.append(self.proc)  # stopped with the rig, pass or fail

    def send(self, line: str) -> None:
        self.proc.popen.stdin.write((line + "\n").encode())
        self.proc.popen.stdin.flush()

    def wait_output(self, text: str, timeout: float = 15.0, after: int = 0) -> int:
        """Until ``text`` appears in MAVProxy's stdout after offset ``after``; returns its end offset."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            out = self.proc.stdout_text()
            i = out.find(text, after)
            if i >= 0:
                return i + len(text)
            assert self.proc.alive, f"MAVProxy exited\n{self.proc.tail()}"
            self.rig.gcs.drain(0.1)
        raise AssertionError(f"{text!r} not in MAVProxy's output within {timeout} s\n{self.proc.tail(4000)}")

    def command_until(self, line: str, expect: str, timeout: float = 20.0, every: float = 2.0) -> int:
        """Repeat ``line`` until ``expect`` follows one of its answers."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                return self.command(line, expect, timeout=min(every, max(0.1, deadline - time.monotonic())))
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise

    def check(self, fn, *args, **kwargs):
        """Run a GCS wait; on failure show MAVProxy's output too."""
        try:
            return fn(*args, **kwargs)
        except AssertionError as exc:
            raise AssertionError(f"{exc}\n{self.proc.tail(4000)}") from None

    def command(self, line: str, expect: str, timeout: float = 15.0) -> int:
        mark = len(self.proc.stdout_text())
        self.send(line)
        return self.wait_output(expect, timeout, mark)


def test_mavproxy_headless_shows_state_sets_params_arms_and_flies(rig_factory, tmp_path):
    rig = rig_factory(gcs_on="api")  # MAVProxy takes the GCS port
    gcs = rig.gcs
    mp = MavProxy(rig, tmp_path / "mavproxy")
    mp.wait_output("Detected vehicle 1:1", 30.0)
    mp.wait_output("Received", 30.0)  # "Received N parameters" (FTP NAKed, fell back to the list)
    # The autopilot's HEARTBEAT custom_mode (Hold = AUTO.LOITER = 4 << 16 | 3 << 24) decoded by
    # MAVProxy's PX4 mode table. ('status HEARTBEAT' cannot show it reliably: MAVProxy keeps one
    # HEARTBEAT per system, the newest, and the simulator component 1:25 sends one every second.)
    mp.wait_output("Mode LOITER")
    mp.command("status EXTENDED_SYS_STATE", "landed_state : 1")  # MAV_LANDED_STATE_ON_GROUND
    mp.command("status LOCAL_POSITION_NED", "LOCAL_POSITION_NED {time_boot_ms")
    mp.command("mode", "Available modes:")
    mp.command("param show PAP_KV", "PAP_KV           1.5")
    mp.send("param set PAP_KV 1.6")
    gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "PAP_KV" and abs(m.param_value - 1.6) < 1e-6, 10.0)
    # MAVProxy applies the echo in its own loop, asynchronously to its stdin commands: ask again.
    mp.command_until("param show PAP_KV", "PAP_KV           1.60000", timeout=20.0)

    mp.command("arm throttle", "COMPONENT_ARM_DISARM: ACCEPTED")
    gcs.wait_armed(True)
    mp.command("takeoff 2", "NAV_TAKEOFF: ACCEPTED")
    gcs.wait_mode(TAKEOFF_MODE, armed=True)
    mp.wait_output("Mode TAKEOFF")
    gcs.wait_mode(HOLD_MODE, armed=True, timeout=30.0)
    up = gcs.wait_sim_time(gcs.sim_time_s() + 3.0)
    assert abs(up.z + 2.0) < 0.35, up
    mp.command("status LOCAL_POSITION_NED", "z : -")  # MAVProxy shows it in the air

    # (MAVProxy's named PX4 modes are broken in the client, 'mode LAND' included: a command it is)
    mp.command("long NAV_LAND", "NAV_LAND: ACCEPTED")
    mp.check(gcs.wait_mode, LAND_MODE, armed=True)
    mp.check(gcs.wait_armed, False, timeout=60.0)
    mp.wait_output("landed: disarmed", 20.0)
    assert mp.proc.alive
    assert "fence breach" not in mp.proc.stdout_text()  # SYS_STATUS: no fence, so never breached
