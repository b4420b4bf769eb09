"""The autopilot's .tlog: readable by pymavlink and by mavlogdump.py, holding the GCS traffic.

Criteria: every record parses (no BAD_DATA) through ``mavutil.mavlink_connection(path)``; the
log holds both directions of the ground link: what the GCS sent (its HEARTBEAT from system 255,
the COMMAND_LONG and PARAM_SET it sent) and what the autopilot answered (COMMAND_ACK,
PARAM_VALUE, telemetry); record time stamps (unix time) are non-decreasing and lie within the
test's wall-clock span; mavlogdump.py prints the same messages.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2


def test_tlog_is_readable_and_holds_the_gcs_traffic(rig):
    t_start = time.time()
    gcs = rig.gcs
    ack = gcs.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    gcs.set_param("PAP_KV", 1.6)
    gcs.drain(1.5)  # at least one GCS heartbeat
    rig.autopilot.stop()  # closes the log
    t_end = time.time()
    (path,) = rig.tlogs()

    log = mavutil.mavlink_connection(str(path), dialect="common")
    types: dict[tuple[str, int], int] = {}
    stamps = []
    bad = 0
    try:
        while True:
            m = log.recv_msg()
            if m is None:
                break
            if m.get_type() == "BAD_DATA":
                bad += 1
                continue
            types[(m.get_type(), m.get_srcSystem())] = types.get((m.get_type(), m.get_srcSystem()), 0) + 1
            stamps.append(m._timestamp)
            if m.get_type() == "PARAM_SET":
                assert m.param_id == "PAP_KV" and abs(m.param_value - 1.6) < 1e-6
    finally:
        log.close()
    assert bad == 0
    # from the GCS (system 255)
    assert types.get(("HEARTBEAT", 255), 0) >= 1
    assert types.get(("COMMAND_LONG", 255), 0) >= 1
    assert types.get(("PARAM_SET", 255), 0) >= 1
    # from the autopilot (system 1)
    for t in ("COMMAND_ACK", "PARAM_VALUE", "AUTOPILOT_VERSION", "HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE"):
        assert types.get((t, 1), 0) >= 1, (t, sorted(types))
    # no HIL traffic in the ground log
    assert not [k for k in types if k[0] in ("HIL_SENSOR", "HIL_ACTUATOR_CONTROLS", "HIL_STATE_QUATERNION")]
    assert stamps == sorted(stamps)
    assert t_start - 120 <= stamps[0] and stamps[-1] <= t_end + 1

    # mavlogdump.py (the pymavlink tool in the venv) reads it too
    tool = Path(sys.executable).with_name("mavlogdump.py")
    assert tool.exists(), tool
    env = dict(os.environ, MAVLINK20="1")
    out = subprocess.run(
        [sys.executable, str(tool), "--dialect", "common", "--types", "COMMAND_ACK,PARAM_SET,HEARTBEAT", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    assert "COMMAND_ACK" in out.stdout and "PARAM_SET" in out.stdout and "PAP_KV" in out.stdout
    assert out.stdout.count("HEARTBEAT") >= types[("HEARTBEAT", 1)] + types[("HEARTBEAT", 255)]
