"""SIGKILL and restart of each process mid-flight, in either order, hovering at 3 m in HOLD.

What must hold: the processes that were not killed keep running; after the restart lockstep
resumes (the genuine ground station sees the autopilot's heartbeat and simulated time advancing
again) within 30 s; every .tlog is readable by pymavlink except at most the last record of a
killed autopilot's log (a write cut by the kill); no traceback. Reported: the time to
recovery, and what the vehicle does afterwards (armed or not, altitude), which the restarted
process decides (a new simulator starts a new flight on the ground at t = 0; a new autopilot
starts disarmed).
"""

from __future__ import annotations

import signal
import time

import pytest
from integration.harness import EXIT_BOUND_S
from pymavlink.dialects.v20 import common as mavlink2

from .campaign import tlog_check

CASES = {  # what is killed, and the order of the restarts
    "simulator": ("sim",),
    "autopilot": ("autopilot",),
    "both, simulator restarted first": ("sim", "autopilot"),
    "both, autopilot restarted first": ("autopilot", "sim"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_sigkill_and_restart(case, hover, figures):
    h = hover
    rig, gcs = h.rig, h.gcs
    order = CASES[case]
    t0 = time.time()
    for name in order:
        getattr(rig, name).send_signal(signal.SIGKILL)
    for name in order:
        getattr(rig, name).wait(EXIT_BOUND_S)
    gcs.drain(1.5)  # the survivors notice (the autopilot's heartbeat floor keeps going)
    for k, name in enumerate(order):
        if name == "sim":
            rig.start_sim("--speed", "max", name=f"sim-restart{k}").wait_stderr("sitl-sim: UDP", 60.0)
        else:
            rig.start_autopilot(name=f"autopilot-restart{k}")
            gcs.wait_heartbeat(60.0)
    t_restart = time.time()
    t_lockstep = rig.wait_lockstep(timeout=30.0)
    recovery_s = time.time() - t_restart
    gcs.drain(1.0)
    hb = gcs.wait_heartbeat()
    pos = gcs.position()
    fig = h.figures(t0, time.time(), after_s=0.0)
    logs = {p.name: tlog_check(p) for p in rig.tlogs()}
    lost = {name: framed - parsed for name, (framed, parsed) in logs.items()}
    figures.record(
        f"SIGKILL and restart: {case}",
        "lockstep resumes within 30 s; tlogs readable but the last record of a killed autopilot's",
        recovery_s=recovery_s,
        sim_time_after_s=t_lockstep,
        armed_after=bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED),
        altitude_after_m=-pos.z,
        tlog_records_lost=sum(lost.values()),
        **{k: v for k, v in fig.items() if k in ("hb_gap_max_s", "tlog_growth_kb")},
    )
    assert rig.sim.alive and rig.autopilot.alive, rig.tails()
    assert recovery_s < 30.0
    assert all(n <= (1 if "autopilot" in order else 0) for n in lost.values()), logs
    for proc in rig.procs:
        err = proc.stderr_text()
        assert "Traceback" not in err, proc.tail()
