"""The autopilot's .tlog under faults, with both real processes: a file-size limit hit in
flight, rotation, the signals that end the process, and SIGKILL.

Criteria:
- RLIMIT_FSIZE set on the flying autopilot (``prlimit``): it keeps hovering (within 0.1 m of its
  hold point, HOLD, heartbeats on, for 5 s of simulated time after the limit was hit), says so
  by exactly one STATUSTEXT, and the log it leaves (<= the limit) parses without BAD_DATA;
- ``--log-max-mb``: several files, none above the limit, named by the log scheme, each parsing
  without BAD_DATA, together holding a continuous record (stamps non-decreasing across them);
- SIGHUP, SIGTERM, SIGINT: exit code 0, and a PARAM_SET sent just before the signal is in the log
  (the buffer was written; SIGHUP used to kill the process with it);
- SIGKILL: every record but possibly the last parses, and of the telemetry the ground station
  received before the kill, what the log lacks covers at most 0.4 s of wall time (the flush
  period is 0.1 s; the margin is for a loaded machine; with a 1 s flush this fails more often than
  not).
"""

from __future__ import annotations

import math
import re
import resource
import signal
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, EXIT_BOUND_S, HOLD_MODE
from .test_flight import take_off

NAME = re.compile(r"^\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d_i0(_\d+)?\.tlog$")


def log_order(path):
    """Files of the scheme in the order written: by stamp, then by the numeric suffix."""
    m = NAME.match(path.name)
    assert m, path.name
    return path.name[:22], int(m.group(1)[1:]) if m.group(1) else 0


def read_log(path):
    """(messages, BAD_DATA positions as indices into the record sequence)."""
    log = mavutil.mavlink_connection(str(path), dialect="common")
    msgs, bad = [], []
    try:
        while (m := log.recv_msg()) is not None:
            if m.get_type() == "BAD_DATA":
                bad.append(len(msgs))
            else:
                msgs.append(m)
    finally:
        log.close()
    return msgs, bad


def test_a_file_size_limit_in_flight_stops_logging_once_and_the_vehicle_keeps_hovering(rig):
    gcs = rig.gcs
    hold = take_off(gcs, 2.0)
    (path,) = rig.tlogs()
    limit = path.stat().st_size + 40_000  # a few more seconds of telemetry, then EFBIG
    soft, hard = resource.prlimit(rig.autopilot.pid, resource.RLIMIT_FSIZE)
    resource.prlimit(rig.autopilot.pid, resource.RLIMIT_FSIZE, (limit, hard))
    hit = gcs.wait_for("STATUSTEXT", lambda m: m.text.startswith("tlog stopped"), 60.0, AUTOPILOT_COMP)
    assert hit.text == "tlog stopped: File too large" and hit.severity == mavlink2.MAV_SEVERITY_ERROR
    after = gcs.collect_positions(5.0)
    for m in after:
        assert math.dist((m.x, m.y, m.z), (hold.x, hold.y, hold.z)) < 0.1, m
    assert gcs.heartbeat().custom_mode == HOLD_MODE and gcs.heartbeat().base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    assert [t for _, _, t in gcs.texts if "tlog" in t] == [hit.text]
    rig.assert_alive()
    assert rig.autopilot.stop() == 0
    assert rig.tlogs() == [path] and path.stat().st_size <= limit
    msgs, bad = read_log(path)
    assert bad == [] and len(msgs) > 100
    assert "records" in rig.autopilot.stderr_text() and "File too large" in rig.autopilot.stderr_text()


def test_log_max_mb_rotates_into_files_under_the_limit(rig_factory):
    rig = rig_factory(autopilot_args=("--log-max-mb", "0.02"))
    gcs = rig.gcs
    t0 = rig.wait_lockstep()
    gcs.wait_sim_time(t0 + 10.0, timeout=120.0)  # ~20 kB per s of simulated telemetry
    assert rig.autopilot.stop() == 0
    paths = rig.tlogs()
    assert len(paths) >= 3, paths
    stamps = []
    for p in sorted(paths, key=log_order):
        assert NAME.match(p.name), p.name
        assert 0 < p.stat().st_size <= 20_000, (p, p.stat().st_size)
        msgs, bad = read_log(p)
        assert bad == [] and msgs, p
        stamps += [m._timestamp for m in msgs]
    assert stamps == sorted(stamps)


def _signal_flushes(rig_factory, sig):
    rig = rig_factory()
    gcs = rig.gcs
    rig.wait_lockstep()
    marker = 1.0 + 0.125 * list(signal.Signals).index(sig) / 64  # a value the log can be searched for
    gcs.mav.param_set_send(1, AUTOPILOT_COMP, b"PAP_KV", marker, mavlink2.MAV_PARAM_TYPE_REAL32)
    gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "PAP_KV", 5.0, AUTOPILOT_COMP)
    rig.autopilot.send_signal(sig)  # within a flush period of the PARAM_SET
    assert rig.autopilot.wait(EXIT_BOUND_S) == 0, rig.autopilot.tail()
    (path,) = rig.tlogs()
    msgs, bad = read_log(path)
    assert bad == []
    sets = [m for m in msgs if m.get_type() == "PARAM_SET" and abs(m.param_value - marker) < 1e-6]
    echoes = [m for m in msgs if m.get_type() == "PARAM_VALUE" and abs(m.param_value - marker) < 1e-6]
    assert sets and echoes, [m.get_type() for m in msgs[-20:]]
    assert "control steps" in rig.autopilot.stderr_text()  # the exit summary: a clean exit


def test_sighup_flushes_the_log_and_exits_cleanly(rig_factory):
    _signal_flushes(rig_factory, signal.SIGHUP)


def test_sigterm_flushes_the_log_and_exits_cleanly(rig_factory):
    _signal_flushes(rig_factory, signal.SIGTERM)


def test_sigint_flushes_the_log_and_exits_cleanly(rig_factory):
    _signal_flushes(rig_factory, signal.SIGINT)


def test_after_sigkill_every_record_but_the_last_parses_and_little_is_lost(rig_factory):
    rig = rig_factory(sim_args=("--speed", "1"))  # ~20 kB/s of telemetry: the buffer never fills
    gcs = rig.gcs
    t0 = rig.wait_lockstep()
    received = []  # (wall time of receipt, time_boot_ms) of the autopilot's LOCAL_POSITION_NED
    gcs.observers.append(
        lambda m: (
            received.append((time.monotonic(), m.time_boot_ms))
            if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcComponent() == AUTOPILOT_COMP
            else None
        )
    )
    gcs.wait_sim_time(t0 + 3.0, timeout=60.0)
    rig.autopilot.kill()  # SIGKILL to the process group
    rig.autopilot.wait(EXIT_BOUND_S)
    (path,) = rig.tlogs()
    msgs, bad = read_log(path)
    assert all(i == len(msgs) for i in bad) and len(bad) <= 1, bad  # at most the torn last one
    logged = {m.time_boot_ms for m in msgs if m.get_type() == "LOCAL_POSITION_NED"}
    assert len(logged) > 50
    last_received = received[-1][0]
    in_log = [w for w, t in received if t in logged]
    lost_s = last_received - in_log[-1]
    assert lost_s <= 0.4, lost_s
    missing = [t for w, t in received if t not in logged and w < in_log[-1]]
    assert not missing, missing[:5]  # nothing missing before the last logged one
