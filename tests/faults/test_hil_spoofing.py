"""HIL hijack and spoofing by a stranger while the vehicle hovers at 3 m in HOLD.

- hijack: the stranger heartbeats as component 1 of system 1 to the simulator's port at 10 Hz
  and answers every HIL_SENSOR it gets with zero rotor speeds;
- spoofing, to the autopilot's simulator-side socket: ODOMETRY + HIL_SENSOR stamped 10 s in the
  future, stamped 2^64 - 1, with a NaN pose, and a HIL_SENSOR with no pose before it, each as
  the simulator would send them (system 1, component 25), 50 datagrams each.

What must hold: the vehicle stays within 0.1 m of its hover point, armed, in HOLD; the
autopilot's clock (LOCAL_POSITION_NED time_boot_ms) never goes backwards nor jumps; no
flapping of the simulator link (at most one loss: a loaded machine can stall once); the
stranger gets no HIL stream (hijack) and nothing back (spoofing).
"""

from __future__ import annotations

import math
import time

import pytest
from integration.harness import HOLD_MODE
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil import FLAG_LOCKSTEP, FLAG_ROTOR_SPEEDS, MSGID_HIL_SENSOR, codecs
from sitl_common.hil_codec import split_frames

ATTACK_S = 3.0


def clock_ok(monitor, since_wall_s: float) -> tuple[bool, float]:
    """(the autopilot clock never went backwards, its largest step [s]) since ``since_wall_s``."""
    ts = [p[1] for p in monitor.positions if p[0] >= since_wall_s]
    steps = [b - a for a, b in zip(ts, ts[1:])]
    return all(s >= 0 for s in steps), max(steps, default=0.0)


def link_losses(h) -> int:
    return sum(1 for _c, _s, t in h.gcs.texts if "simulator link lost" in t)


def assert_holding(h, fig) -> None:
    h.rig.assert_alive()
    assert fig["hold_err_max_m"] < 0.1, fig
    hb = h.gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    assert link_losses(h) <= 1, h.gcs.texts  # one stall of a loaded machine is not a flapping link


def test_hijack_of_the_simulator_link(hover, figures):
    h = hover
    stranger = h.stranger()
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, 0, 0, 4).pack(mav)
    act = codecs(1, 1)["HIL_ACTUATOR_CONTROLS"]
    hil_sensors = 0
    t0 = time.time()
    next_hb = 0.0
    while time.time() - t0 < ATTACK_S:
        if time.time() >= next_hb:
            stranger.send(hb, h.rig.ports.sim)
            next_hb = time.time() + 0.1
        try:
            data, _ = stranger.sock.recvfrom(65536)
        except BlockingIOError:
            h.tick()
            time.sleep(0.001)
            continue
        stranger.received += 1
        for mid, a, _b in split_frames(data) or ():
            if mid == MSGID_HIL_SENSOR:
                hil_sensors += 1
                t_us = int.from_bytes(data[a + 10 : a + 18], "little")
                stranger.send(act.pack(0, t_us, FLAG_LOCKSTEP | FLAG_ROTOR_SPEEDS, *([0.0] * 16), 0), h.rig.ports.sim)
    fig = h.figures(t0, time.time(), after_s=1.0)
    figures.record(
        "HIL hijack (heartbeats as component 1 to the simulator, zero-thrust replies)",
        "no HIL stream to the stranger; hover within 0.1 m in HOLD; the link does not flap (<= 1 loss)",
        hil_sensor_to_stranger=hil_sensors,
        simulator_link_losses=link_losses(h),
        **fig,
    )
    assert hil_sensors == 0
    assert_holding(h, fig)


def _spoof_frames(kind: str, sim_time_us: int) -> bytes:
    c = codecs(1, 25)
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    t = {"future": sim_time_us + 10_000_000, "max": 2**64 - 1}.get(kind, sim_time_us + 2000)
    pose = (0.0, 0.0, -3.0, math.nan if kind == "nan" else 1.0, 0.0, 0.0, 0.0)
    odom = mav.odometry_encode(t, 1, 1, *pose[:3], list(pose[3:]), 0, 0, 0, 0, 0, 0, [math.nan] + [0.0] * 20,
                               [math.nan] + [0.0] * 20, 0, 1, 100).pack(mav)  # fmt: skip
    sensor = c["HIL_SENSOR"].pack(0, t, 0.0, 0.0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1013.0, 0, 3.0, 20.0, 0x1FFF, 0)
    return sensor if kind == "no_pose" else bytes(odom) + sensor


@pytest.mark.parametrize("kind", ["future", "max", "nan", "no_pose"])
def test_spoofed_hil_state_to_the_autopilot(kind, hover, figures):
    h = hover
    port = h.autopilot_hil_port()
    stranger = h.stranger()
    t0 = time.time()
    for _ in range(50):
        sim_us = int(h.gcs.sim_time_s() * 1e6)
        stranger.send(_spoof_frames(kind, sim_us), port)
        h.gcs.drain(0.02)
    fig = h.figures(t0, time.time(), after_s=1.0)
    monotonic, max_step = clock_ok(h.monitor, t0)
    figures.record(
        f"HIL spoofing to the autopilot ({kind})",
        "hover within 0.1 m in HOLD; autopilot clock continuous; nothing back to the stranger",
        clock_max_step_s=max_step,
        **fig,
    )
    assert monotonic and max_step < 0.5, max_step
    assert fig["to_stranger"] == 0, fig
    assert_holding(h, fig)
