"""Both start orders reach a steady lockstep: simulated time advances, one control step per exchange.

Criteria (docs/architecture.md, "The HIL link"; mavlink-compat notes, PX4 lockstep):
- the autopilot is system 1 component 1, a PX4-style QUADROTOR, and its clock is simulated time
  (LOCAL_POSITION_NED.time_boot_ms advances on the 50 Hz grid of simulated time);
- before the simulator exists the autopilot reports CRITICAL and refuses to arm (no state);
- every exchange of the simulator gets exactly one control step of the autopilot (the two
  counts the processes print at exit agree to within the one exchange in flight at shutdown),
  and no control period is skipped (SYS_STATUS errors_count2 = overruns = 0).
"""

from __future__ import annotations

import re

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, SIM_COMP, TAKEOFF_MODE

LPOS_PERIOD_MS = 20  # LOCAL_POSITION_NED default rate 50 Hz of the autopilot clock
EXCHANGE_MS = 4  # sitl-sim default exchange rate 250 Hz


def _exit_counts(rig):
    rig.stop()
    sim_err, ap_err = rig.sim.stderr_text(), rig.autopilot.stderr_text()
    ex = re.search(r"(\d+) exchanges", sim_err)
    steps = re.search(r"(\d+) control steps, (\d+) overruns", ap_err)
    assert ex and steps, f"exit summaries missing:\n{rig.tails()}"
    assert rig.sim.returncode == 0 and rig.autopilot.returncode == 0, rig.tails()
    return int(ex.group(1)), int(steps.group(1)), int(steps.group(2))


@pytest.mark.parametrize("order", ["sim-first", "autopilot-first"])
def test_both_start_orders_reach_lockstep(rig_factory, order):
    rig = rig_factory(order=order, wait=False)
    gcs = rig.gcs
    hb = gcs.wait_heartbeat(60.0)
    assert (hb.type, hb.autopilot) == (mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    t0 = rig.wait_lockstep(60.0, advance_s=0.2)

    # Time advances on the simulated-time grid of the telemetry, strictly increasing.
    positions = gcs.collect_positions(3.0, timeout=60.0)
    times = [m.time_boot_ms for m in positions]
    assert times[-1] - times[0] >= 3000
    # 50 Hz of simulated time, on the 4 ms exchange grid (one exchange of jitter allowed); a longer
    # gap is a datagram lost on the way to us (UDP), never a shorter one.
    steps = [b - a for a, b in zip(times, times[1:])]
    on_grid = [LPOS_PERIOD_MS - EXCHANGE_MS - 1 <= d <= LPOS_PERIOD_MS + EXCHANGE_MS + 1 for d in steps]
    assert min(steps) >= LPOS_PERIOD_MS - EXCHANGE_MS - 1, steps
    assert sum(on_grid) >= 0.9 * len(steps), steps
    # Resting on the ground at the origin, disarmed.
    last = positions[-1]
    assert abs(last.z) < 0.05 and abs(last.x) < 1e-3 and abs(last.y) < 1e-3
    # The simulator's heartbeat is routed to the GCS (component 25, not a vehicle).
    sim_hb = gcs.wait_for("HEARTBEAT", None, 10.0, SIM_COMP)
    assert sim_hb.type == mavlink2.MAV_TYPE_ONBOARD_CONTROLLER
    status = gcs.wait_for("SYS_STATUS", None, 10.0, AUTOPILOT_COMP)
    assert status.errors_count2 == 0, "control periods skipped (overruns) in lockstep"
    assert gcs.wait_heartbeat().system_status == mavlink2.MAV_STATE_STANDBY
    assert gcs.sim_time_s() > t0

    exchanges, steps, overruns = _exit_counts(rig)
    assert exchanges > 500
    assert abs(steps - exchanges) <= 1, (steps, exchanges)
    assert overruns == 0


def test_autopilot_alone_is_critical_and_refuses_to_arm(rig_factory):
    rig = rig_factory(order="autopilot-first", wait=False)  # starts the sim after a heartbeat
    rig.sim.stop()  # take it away again before it ever runs (or right after)
    gcs = rig.gcs
    # Once the simulator is gone the autopilot says so (CRITICAL) within COM_SIM_LOSS_T + 1 s.
    hb = gcs.wait_for("HEARTBEAT", lambda m: m.system_status == mavlink2.MAV_STATE_CRITICAL, 10.0, AUTOPILOT_COMP)
    assert not hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    ack = gcs.arm()
    assert ack.result == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
    # A simulator started now (same port) brings the link up and arming becomes possible.
    rig.start_sim("--speed", "max", name="sim2")
    rig.wait_lockstep(60.0)
    gcs.wait_for("HEARTBEAT", lambda m: m.system_status == mavlink2.MAV_STATE_STANDBY, 10.0, AUTOPILOT_COMP)
    assert gcs.arm().result == mavlink2.MAV_RESULT_ACCEPTED
    gcs.wait_armed(True)
    assert gcs.takeoff(1.5).result == mavlink2.MAV_RESULT_ACCEPTED
    gcs.wait_mode(TAKEOFF_MODE, armed=True)


def test_telemetry_is_stamped_with_the_simulated_time_of_its_exchange(rig):
    """time_boot_ms is the simulated time of the exchange the state comes from: a multiple of the
    4 ms exchange period (simulated time is an integer number of 1 ms physics steps)."""
    times = [m.time_boot_ms for m in rig.gcs.collect_positions(2.0)]
    off_grid = [t for t in times if t % EXCHANGE_MS]
    assert not off_grid, f"time_boot_ms off the exchange grid (truncated float ms?): {off_grid[:10]}"
