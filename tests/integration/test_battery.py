"""The simulated battery through the real processes: the simulator drains it with the rotors'
power and reports it, the autopilot reports it as its own BATTERY_STATUS and lands the vehicle
when it is critical (COM_LOW_BAT_ACT = 2, the default). A tiny battery (0.2 Ah, set to 10 % while
hovering at 2.5 m) makes it a few seconds of simulated time. The simulator is capped at 4x real
time so that this client keeps up with the telemetry (every STATUSTEXT is looked at).

Criteria: a full battery reads 4.2 V per cell at rest; hovering draws more than 10 A (a 4 kg
quadrotor) and the remaining charge falls; "failsafe: battery low" is said, then "... battery critical" (or
"emergency", when one report crosses both) and "failsafe: battery: landing"; the autopilot
switches to LAND by itself, lands on the ground plane (z = 0) and disarms.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, HOLD_MODE, LAND_MODE, SIM_COMP

ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED


def test_a_low_battery_lands_the_vehicle(rig_factory):
    rig = rig_factory(sim_args=("--speed", "4"))
    gcs = rig.gcs
    full = gcs.wait_for("BATTERY_STATUS", None, 10.0, AUTOPILOT_COMP)
    assert full.battery_remaining == 100 and full.voltages[:6] == [4199] * 6  # 6 cells, full, 5 W avionics
    seen = []  # the autopilot's BATTERY_STATUS while armed

    def armed_battery(m):
        hb = gcs.heartbeat()
        if m.get_type() == "BATTERY_STATUS" and hb is not None and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED:
            seen.append(m)

    gcs.observers.append(armed_battery)
    assert gcs.arm().result == ACCEPTED
    assert gcs.takeoff(2.5).result == ACCEPTED
    gcs.wait_mode(HOLD_MODE, armed=True, timeout=30.0)
    assert abs(gcs.set_param("SIM_BAT_CAP_AH", 0.2, SIM_COMP).param_value - 0.2) < 1e-6
    assert abs(gcs.set_param("SIM_BAT_START", 0.10, SIM_COMP).param_value - 0.10) < 1e-6
    gcs.wait_mode(LAND_MODE, armed=True, timeout=20.0)
    gcs.wait_armed(False, timeout=30.0)
    assert gcs.position().z > -0.1  # on the ground
    texts = [t for comp, _, t in gcs.texts if comp == AUTOPILOT_COMP]
    low = next(i for i, t in enumerate(texts) if t.startswith("failsafe: battery low"))
    crit = next(
        i for i, t in enumerate(texts) if t.startswith(("failsafe: battery critical", "failsafe: battery emergency"))
    )
    assert low < crit < texts.index("failsafe: battery: landing"), texts
    flying = [m for m in seen if m.get_srcComponent() == AUTOPILOT_COMP and 0 < m.battery_remaining <= 10]
    assert len(flying) >= 2 and flying[-1].battery_remaining < flying[0].battery_remaining
    assert all(m.current_battery > 1000 for m in flying)  # > 10 A, hovering or landing
    status = gcs.wait_for("SYS_STATUS", None, 5.0, AUTOPILOT_COMP)
    assert 0 <= status.battery_remaining <= 7 and status.voltage_battery < 6 * 3700
