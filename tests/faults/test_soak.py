"""Soak: a long simulated flight at ``--speed max`` with MAVSDK connected and a ground station
heartbeating at 1 Hz of wall time, looking for speed-factor artefacts (docs/clocks.md): a
timeout on the wrong clock fires a failsafe or a link-lost text at a high speed factor (PX4
#10648, #12010; ArduPilot #6836, #20970).

MAVSDK (``soak_mavsdk.py``, its own process, on the API link) takes off, then flies
mission / offboard circle cycles until told to stop, then RTL and lands. Our pymavlink GCS on the
GCS link (the harness's :class:`~integration.harness.Gcs`: its HEARTBEAT at 1 Hz wall) watches.
Criteria, all judged on simulated time or on counts:

- no failsafe and no link-lost text: no STATUSTEXT saying lost / failsafe / battery / critical,
  no HEARTBEAT with system_status CRITICAL or EMERGENCY;
- no dropped exchange: the autopilot skipped no control step (``overruns`` 0: simulated time
  never jumped by 2 periods), no HIL time out of range, and the simulator dropped no datagram
  (re-sends are counted and reported: they are the lockstep's wall-clock retry, not a loss);
- telemetry rates per simulated second as configured: over the soak window the count of each
  time-stamped stream on the GCS link is its default rate x the simulated duration (0.5 % + 2).

Size: ``SOAK_SIM_S`` simulated seconds (``make faults``, FAULTS_FULL=1: 3600 s, one hour);
skipped otherwise unless ``SOAK_SIM_S`` is set (e.g. 120 for a reduced run, ~40 s of wall time):
too long for ``make test`` (the hour: 12-25 min of wall time). The battery is given 1000 Ah,
its maximum (an hour of hover on the default 10 Ah pack would end in the battery failsafe, which
is right, and not what this test looks for). The figures are printed (pytest -s) and written to
``FAULTS_FIGURES`` when set.
"""

from __future__ import annotations

import json
import os
import re
import socket
import sys
import time
from pathlib import Path

import pytest
from clients.test_mavsdk import read_steps
from integration.harness import HOST, SIM_COMP, Proc, start_rig

from autopilot.mavlink.telemetry import DEFAULT_RATES_HZ
from gcs_tools.link import mavlink2

from .campaign import FULL

pytestmark = pytest.mark.faults

SOAK_SIM_S = float(os.environ.get("SOAK_SIM_S", "3600" if FULL else "0"))
SCRIPT = Path(__file__).with_name("soak_mavsdk.py")
# Debug streams a ground station does not want (50 Hz each): switched off on the GCS link, so
# that this test's own pymavlink parser keeps up at --speed max; everything else at its default.
OFF = ("NAMED_VALUE_FLOAT", "DEBUG_VECT", "ACTUATOR_OUTPUT_STATUS")
# time-stamped streams counted by their stamps (time_boot_ms): exact per simulated second
STAMPED = ("ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "POSITION_TARGET_LOCAL_NED",
           "GLOBAL_POSITION_INT", "SYSTEM_TIME")  # fmt: skip
UNSTAMPED = ("HEARTBEAT", "SYS_STATUS", "EXTENDED_SYS_STATE", "VFR_HUD", "GPS_RAW_INT", "BATTERY_STATUS")
FAILSAFE_TEXT = re.compile(r"lost|failsafe|battery|critical", re.IGNORECASE)
BAD_STATES = (mavlink2.MAV_STATE_CRITICAL, mavlink2.MAV_STATE_EMERGENCY)
WALL_PER_SIM = 2.0  # wall timeout per simulated second: only a bound on a hang, never a criterion


def _rate(name: str) -> float:
    return DEFAULT_RATES_HZ[getattr(mavlink2, f"MAVLINK_MSG_ID_{name}")]


def _free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _ints(pattern: str, text: str) -> int:
    m = re.search(pattern, text)
    assert m, f"no {pattern!r} in\n{text[-2000:]}"
    return int(m.group(1))


@pytest.mark.skipif(SOAK_SIM_S <= 0, reason="soak: make faults (FAULTS_FULL=1) or SOAK_SIM_S=<simulated seconds>")
@pytest.mark.timeout(300 + WALL_PER_SIM * SOAK_SIM_S)  # the loop's own bound comes first
def test_soak_speed_max_mavsdk_and_gcs(tmp_path, figures):
    pytest.importorskip("mavsdk_grpc", reason="mavsdk-grpc is not installed (test extra)")
    rig = start_rig(tmp_path / "rig", ("--speed", "max"))
    gcs = rig.gcs
    stop_file = tmp_path / "stop"
    wall0 = time.monotonic()
    try:
        # watched from the start: a link-lost text during the set-up counts too
        stamped = {n: [] for n in STAMPED}
        unstamped = {n: [] for n in UNSTAMPED}  # the autopilot clock of the newest stamped message
        clock = {"t": 0.0}
        bad_states, texts = [], []

        def observe(m):
            t = m.get_type()
            if m.get_srcComponent() != 1:
                return
            if t in stamped:
                stamped[t].append(m.time_boot_ms * 1e-3)
                clock["t"] = max(clock["t"], m.time_boot_ms * 1e-3)
            elif t in unstamped:
                unstamped[t].append(clock["t"])
            if t == "HEARTBEAT" and m.system_status in BAD_STATES:
                bad_states.append((clock["t"], m.system_status))
            if t == "STATUSTEXT":
                texts.append((clock["t"], m.severity, m.text))

        gcs.observers.append(observe)
        assert abs(gcs.set_param("SIM_BAT_CAP_AH", 1000.0, SIM_COMP).param_value - 1000.0) < 1e-3
        for name in OFF:
            gcs.command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, getattr(mavlink2, f"MAVLINK_MSG_ID_{name}"), -1)
        proc = Proc(
            "mavsdk",
            [sys.executable, str(SCRIPT), "--api-port", str(rig.ports.api), "--grpc-port", str(_free_tcp_port()),
             "--stop-file", str(stop_file)],
            tmp_path,
        )  # fmt: skip
        rig.procs.append(proc)
        t_start = None
        deadline = time.monotonic() + 120.0 + WALL_PER_SIM * SOAK_SIM_S
        while proc.alive and time.monotonic() < deadline:
            gcs.recv(0.2)
            out = proc.stdout_text()
            if t_start is None and "STEP airborne" in out:
                t_start = clock["t"]
            if t_start is not None and not stop_file.exists() and clock["t"] >= t_start + SOAK_SIM_S:
                t_stop = clock["t"]
                stop_file.write_text("stop")
        assert not proc.alive, f"soak hung (MAVSDK still flying at t = {clock['t']:.1f} s)\n{proc.tail(3000)}"
        out = proc.stdout_text()
        assert proc.returncode == 0 and "DONE" in out, f"{proc.tail(3000)}\n{rig.tails()}"
        assert t_start is not None and stop_file.exists()
        wall_s = time.monotonic() - wall0
        gcs.drain(0.5)
    finally:
        rig.stop()
    sim_err = rig.sim.stderr_path.read_text()
    ap_err = rig.autopilot.stderr_path.read_text()
    steps = read_steps(out)
    window = t_stop - t_start
    rates = {}
    for name, ts in stamped.items():
        n = sum(1 for t in ts if t_start < t <= t_stop)
        rates[name] = (n / window, _rate(name))
    for name, ts in unstamped.items():
        n = sum(1 for t in ts if t_start < t <= t_stop)
        rates[name] = (n / window, _rate(name))
    fig = {
        "simulated_s": round(window, 3),
        "wall_s": round(wall_s, 1),
        "cycles": steps.get("cycles", {}).get("cycles"),
        "circle_radial_error_m": steps.get("cycles", {}).get("circle_radial_error_m"),
        "sim_resends": _ints(r"(\d+) re-sends", sim_err),
        "sim_stale": _ints(r"(\d+) stale replies", sim_err),
        "sim_dropped": _ints(r"(\d+) dropped datagrams", sim_err),
        "sim_real_time_factor": float(re.search(r"real-time factor ([\d.]+)", sim_err).group(1)),
        "ap_overruns": _ints(r"(\d+) overruns", ap_err),
        "ap_time_out_of_range": _ints(r"(\d+) HIL times out of range", ap_err),
        "failsafe_texts": [t for t in texts if FAILSAFE_TEXT.search(t[2])],
        "warning_texts": [t for t in texts if t[1] <= mavlink2.MAV_SEVERITY_WARNING][:20],
        "bad_states": bad_states[:10],
        "rates_per_sim_s": {k: [round(v[0], 4), v[1]] for k, v in rates.items()},
        "landed_ne_m": [steps.get("landed", {}).get("north_m"), steps.get("landed", {}).get("east_m")],
    }
    print("soak figures:", json.dumps(fig, indent=1))
    scalars = {k: v for k, v in fig.items() if isinstance(v, int | float)}
    scalars["failsafe_texts"] = len(fig["failsafe_texts"])
    scalars["worst_stamped_rate_ratio"] = min(rates[n][0] / rates[n][1] for n in STAMPED)
    figures.record("soak", "0 failsafes, 0 link-lost texts, 0 dropped exchanges, rates per simulated second", **scalars)
    assert fig["failsafe_texts"] == [], fig["failsafe_texts"]
    assert fig["bad_states"] == []
    assert fig["ap_overruns"] == 0 and fig["ap_time_out_of_range"] == 0 and fig["sim_dropped"] == 0
    for name in STAMPED:
        got, want = rates[name]
        assert abs(got * window - want * window) <= 0.005 * want * window + 2, (name, got, want)
    for name in UNSTAMPED:
        got, want = rates[name]
        assert got * window >= 0.99 * want * window - 2, (name, got, want)  # also sent on changes
