"""Fly a 2 m circle at 3 m altitude with pymavlink against sitl-sim + sitl-autopilot (README).

python docs/examples/fly_circle.py [INSTANCE]      # INSTANCE: the -i N of both processes
"""

import math
import os
import sys
import time

os.environ["MAVLINK20"] = "1"  # speak MAVLink 2 (set before importing mavutil)
from pymavlink import mavutil

m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14550 + int((sys.argv + ['0'])[1])}", source_system=255)
hb = m.wait_heartbeat(timeout=30)


def heartbeat():  # a ground station sends one every second: the autopilot holds position when they stop
    m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def cmd(command, *p, tries=60):  # COMMAND_LONG to the autopilot (1, 1) until ACCEPTED; unset params are NaN
    for _ in range(tries):  # e.g. arming is denied until the simulator link is up
        heartbeat()
        m.mav.command_long_send(1, 1, command, 0, *(list(p) + [math.nan] * 7)[:7])
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
        if ack and ack.command == command and ack.result == 0:
            return True
        time.sleep(0.5)
    text = m.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
    print(f"command {command} refused{': ' + text.text if text else ''}")
    return False


if not hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:  # else: already flying (e.g. after sitl-gcs)
    cmd(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) or sys.exit(1)
    cmd(mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 3.0) or sys.exit(1)
    time.sleep(5)
r, w, t0, mode = 2.0, 1.0, time.time(), 0  # x_d(t) = r [cos wt, sin wt] at z = -3 m, velocity and acceleration
while (t := time.time() - t0) < 20:
    c, s = math.cos(w * t), math.sin(w * t)
    m.mav.set_position_target_local_ned_send(
        0, 1, 1, 1, 2048, r * c, r * s, -3, -r * w * s, r * w * c, 0, -r * w * w * c, -r * w * w * s, 0, 0, 0
    )  # mask: ignore yaw rate
    if int(t * 20) % 20 == 0:  # once a second: our heartbeat, and OFFBOARD (PX4 main mode 6) until it shows
        heartbeat()
        if t > 0.5 and mode != 6:
            m.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)
    while msg := m.recv_match(type=["LOCAL_POSITION_NED", "HEARTBEAT"], blocking=False):
        if msg.get_type() == "LOCAL_POSITION_NED":
            pos = msg
        elif msg.get_srcComponent() == 1:
            mode = (msg.custom_mode >> 16) & 0xFF
    time.sleep(0.05)
print(
    f"x = {pos.x:+.2f} {pos.y:+.2f} {pos.z:+.2f} m, radius {math.hypot(pos.x, pos.y):.2f} m (circle: 2 m; the "
    f"paper's law flies ~0.7 m outside it, Lee's on it), mode {'OFFBOARD' if mode == 6 else mode}"
)
cmd(mavutil.mavlink.MAV_CMD_NAV_LAND)
