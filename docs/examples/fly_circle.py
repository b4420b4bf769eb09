"""Fly a 2 m circle at 3 m altitude with pymavlink against sitl-sim + sitl-autopilot (README)."""
import math, os, sys, time
os.environ["MAVLINK20"] = "1"  # speak MAVLink 2 (set before importing mavutil)
from pymavlink import mavutil
m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14550 + int((sys.argv + ['0'])[1])}", source_system=255)
m.wait_heartbeat(timeout=30)
def cmd(command, *p):  # COMMAND_LONG to the autopilot (1, 1), retried until ACCEPTED; unset params are NaN
    for _ in range(60):  # e.g. arming is denied until the simulator link is up
        m.mav.command_long_send(1, 1, command, 0, *(list(p) + [math.nan] * 7)[:7])
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
        if ack and ack.command == command and ack.result == 0: return
        time.sleep(0.5)
    sys.exit(f"command {command} refused")
cmd(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
cmd(mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 3.0)
time.sleep(5)
r, w, t0 = 2.0, 1.0, time.time()  # x_d(t) = r [cos wt, sin wt] at z = -3 m, with velocity and acceleration
while (t := time.time() - t0) < 20:
    c, s = math.cos(w * t), math.sin(w * t)
    m.mav.set_position_target_local_ned_send(0, 1, 1, 1, 2048, r * c, r * s, -3, -r * w * s, r * w * c, 0,
                                             -r * w * w * c, -r * w * w * s, 0, 0, 0)  # mask: ignore yaw rate
    if 0.5 < t < 0.55: m.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)  # OFFBOARD (PX4 main mode 6)
    while msg := m.recv_match(type="LOCAL_POSITION_NED", blocking=False): pos = msg
    time.sleep(0.05)
print(f"x = {pos.x:+.2f} {pos.y:+.2f} {pos.z:+.2f} m, radius {math.hypot(pos.x, pos.y):.2f} m (circle: 2 m)")
cmd(mavutil.mavlink.MAV_CMD_NAV_LAND)
