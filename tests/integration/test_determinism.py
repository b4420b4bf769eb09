"""Lockstep determinism: the same flight twice gives the same states at the same simulated times.

The simulator owns time and steps only after the autopilot's answer, so wall-clock jitter (UDP,
scheduling, the GCS) must not change a single bit of the trajectory as long as every command
lands at the same simulated time. To make that so, the simulator is paused at t = 0 (before any
autopilot exists), the autopilot is started, armed and given NAV_TAKEOFF while time stands still,
and only then is time let go. The autopilot's .tlog (every telemetry message it sent, lossless,
unlike the UDP stream a GCS receives) is compared between the two runs: LOCAL_POSITION_NED and
ATTITUDE must be identical at every simulated time.
"""

from __future__ import annotations

from pathlib import Path

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, HOST, SIM_COMP, Gcs, Ports, Rig, WaitTimeout

FLIGHT_S = 8.0


def pause_sim(conn, paused: bool) -> None:
    """DO_PAUSE_CONTINUE straight to the simulator's port (we are one of its clients)."""
    for _ in range(5):
        conn.mav.command_long_send(
            1, SIM_COMP, mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, 0, 0.0 if paused else 1.0, 0, 0, 0, 0, 0, 0
        )
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0)
        if ack is not None and ack.command == mavlink2.MAV_CMD_DO_PAUSE_CONTINUE:
            assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
            return
    raise WaitTimeout("simulator did not acknowledge DO_PAUSE_CONTINUE")


def tlog_states(path: Path) -> dict[str, dict[int, list]]:
    log = mavutil.mavlink_connection(str(path), dialect="common")
    out: dict[str, dict[int, list]] = {"LOCAL_POSITION_NED": {}, "ATTITUDE": {}}
    try:
        while True:
            m = log.recv_match(type=list(out))
            if m is None:
                break
            if m.get_srcComponent() != AUTOPILOT_COMP:
                continue
            d = m.to_dict()
            d.pop("mavpackettype")
            t = d.pop("time_boot_ms")
            out[m.get_type()].setdefault(t, []).append(tuple(d.values()))
    finally:
        log.close()
    return out


def fly_once(log_dir: Path) -> dict:
    gcs = Gcs(0)
    rig = Rig(Ports.allocate(gcs=gcs.port), gcs, log_dir)
    direct = None
    try:
        rig.start_sim("--speed", "max").wait_stderr("sitl-sim: UDP", 60.0)
        direct = mavutil.mavlink_connection(
            f"udpout:{HOST}:{rig.ports.sim}", source_system=255, source_component=191, dialect="common"
        )
        pause_sim(direct, True)
        rig.start_autopilot()
        gcs.wait_for("HEARTBEAT", lambda m: m.system_status == mavlink2.MAV_STATE_STANDBY, 60.0, AUTOPILOT_COMP)
        first = gcs.position(10.0)
        assert first.time_boot_ms == 0, "simulated time moved before it was let go"
        assert gcs.arm().result == mavlink2.MAV_RESULT_ACCEPTED
        assert gcs.takeoff(2.0).result == mavlink2.MAV_RESULT_ACCEPTED
        gcs.drain(0.2)
        assert gcs.latest[("LOCAL_POSITION_NED", AUTOPILOT_COMP)].time_boot_ms == 0
        pause_sim(direct, False)
        end = gcs.wait_sim_time(FLIGHT_S + 0.5, 60.0)
        assert end.z < -1.5, "the vehicle did not fly: the comparison would prove little"
        rig.autopilot.stop()  # SIGTERM: the tlog is flushed and closed
        assert rig.autopilot.returncode == 0, rig.tails()
        (tlog,) = rig.tlogs()
        return tlog_states(tlog)
    finally:
        rig.stop()
        if direct is not None:
            direct.close()


def test_same_flight_twice_gives_identical_states(tmp_path):
    a = fly_once(tmp_path / "run1")
    b = fly_once(tmp_path / "run2")
    horizon_ms = int(FLIGHT_S * 1000)
    for mtype in ("LOCAL_POSITION_NED", "ATTITUDE"):
        ta = {t: v for t, v in a[mtype].items() if t <= horizon_ms}
        tb = {t: v for t, v in b[mtype].items() if t <= horizon_ms}
        assert len(ta) >= 0.9 * 50 * FLIGHT_S, (mtype, len(ta))  # 50 Hz of simulated time, lossless log
        assert sorted(ta) == sorted(tb), f"{mtype}: different simulated times in the two logs"
        diff = [t for t in sorted(ta) if ta[t] != tb[t]]
        assert not diff, f"{mtype} differs at t = {diff[:5]} ms: {ta[diff[0]]} vs {tb[diff[0]]}"
