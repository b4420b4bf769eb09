"""Arming in the air through the real processes: ``sitl-sim --scenario paper-1`` starts the vehicle
at rest at z = 0 with the ground plane off; the simulator is paused at t = 0 before the autopilot
exists (gcs_tools.processes.start_paused), the ground station arms WITHOUT selecting OFFBOARD.

Physics: at v = 0 speed cannot tell 'in the air' from 'on the ground'; the accelerometer can (free
fall reads ~0 g, resting on the ground ~1 g). The autopilot must go to HOLD at the current
position, and the vehicle must stay there once time runs: with idle motors it would fall
g t^2 / 2 = 4.9 m in the first second. Ports are per run; every wait has a timeout."""

import math

import pytest

from gcs_tools.link import AUTOPILOT, mavlink2
from gcs_tools.link.flight import wait_mode
from gcs_tools.processes import SitlProcesses, start_paused

pytestmark = pytest.mark.timeout(180)


def test_armed_at_rest_in_the_air_holds_instead_of_falling(tmp_path):
    procs = SitlProcesses(tmp_path / "processes", scenario="paper-1", rate_hz=250.0, speed="4")
    try:
        link = start_paused(procs)
        try:
            link.wait_for(
                lambda m: (
                    m.get_type() == "HEARTBEAT"
                    and m.get_srcComponent() == 1
                    and m.system_status == mavlink2.MAV_STATE_STANDBY
                ),
                20.0,
                "simulator link up",
            )
            link.arm()
            wait_mode(link, True, "HOLD", 5.0)  # ARMED on idle reports Hold too: the landed state tells
            link.wait_for(
                lambda m: m.get_type() == "EXTENDED_SYS_STATE" and m.landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR,
                5.0,
                "landed state IN_AIR",
            )
            link.pump(0.3)
            assert any("airborne: holding" in t for _, _, t, _ in link.statustexts), list(link.statustexts)
            link.pause_simulator(False)
            t_end = None
            lp = None
            for _ in range(600):  # at most ~12 s wall for 2 s simulated at <= 4x
                link.pump(0.02)
                procs.check_alive()
                lp = link.get("LOCAL_POSITION_NED", AUTOPILOT)
                if lp is not None and lp.time_boot_ms >= 2000:
                    t_end = lp.time_boot_ms * 1e-3
                    break
            assert t_end is not None, "simulated time did not reach 2 s"
            # held at the start point x0 = (2, 0, 0): centimetres, not the metres of a fall
            assert math.dist((lp.x, lp.y, lp.z), (2.0, 0.0, 0.0)) < 0.1
            assert math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2) < 0.1
        finally:
            link.close()
    finally:
        procs.stop()
