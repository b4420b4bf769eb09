"""Fly a 2 m circle at 3 m altitude with pymavlink against sitl-sim + sitl-autopilot (README).

python docs/examples/fly_circle.py [INSTANCE | URL] [--timeout S]

INSTANCE: the -i N of both processes (default 0): the script joins the autopilot's GCS link at
udpout:127.0.0.1:18570+N as a peer, as sitl-gcs does, and commands the system whose autopilot
heartbeat it hears there (instance N is system N + 1 unless --sysid). URL: any pymavlink URL.
Exit 0 when the circle was flown and the vehicle landed upright; 1 with one line saying why
otherwise (no heartbeat, a refused command, disarmed in flight, tilted past 60 deg).
"""

import argparse
import math
import os
import sys
import time

os.environ["MAVLINK20"] = "1"  # speak MAVLink 2 (set before importing mavutil)
from pymavlink import mavutil

ap = argparse.ArgumentParser(description="fly a 2 m circle at 3 m (pymavlink)")
ap.add_argument("target", nargs="?", default="0", help="instance N (the processes' -i N) or a pymavlink URL")
ap.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the autopilot's heartbeat")
args = ap.parse_args()
url = args.target if ":" in args.target else f"udpout:127.0.0.1:{18570 + int(args.target)}"
m = mavutil.mavlink_connection(url, source_system=255, source_component=190)
MAX_TILT_DEG = 60.0  # beyond this the vehicle is flipping, not flying


def fail(why):
    print(f"fly_circle: {why}")
    sys.exit(1)


def heartbeat():  # a ground station sends one every second: the autopilot holds position when they stop
    m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


hb, deadline = None, time.time() + args.timeout
while hb is None and time.time() < deadline:  # udpout: our heartbeat makes us a peer of the link
    heartbeat()
    msg = m.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
    if msg and msg.type != mavutil.mavlink.MAV_TYPE_GCS and msg.autopilot != mavutil.mavlink.MAV_AUTOPILOT_INVALID:
        hb = msg
if hb is None:
    fail(f"no autopilot heartbeat on {url} in {args.timeout:g} s (are sitl-sim and sitl-autopilot running?)")
SYS, COMP = hb.get_srcSystem(), hb.get_srcComponent()  # whichever system answers there
state = {"armed": bool(hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED), "mode": 0, "tilt": 0.0, "pos": None}


def watch(airborne, landing=False):  # read what arrived; in the air, a disarm or a large tilt ends the flight
    while msg := m.recv_match(blocking=False):
        kind = msg.get_type()
        if kind == "HEARTBEAT" and (msg.get_srcSystem(), msg.get_srcComponent()) == (SYS, COMP):
            state["armed"] = bool(msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            state["mode"] = (msg.custom_mode >> 16) & 0xFF
        elif kind == "ATTITUDE":
            state["tilt"] = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(msg.roll) * math.cos(msg.pitch)))))
        elif kind == "LOCAL_POSITION_NED":
            state["pos"] = msg
        elif kind == "STATUSTEXT" and msg.severity <= mavutil.mavlink.MAV_SEVERITY_WARNING:
            print(f"vehicle: {msg.text}")
    if airborne and not landing and not state["armed"]:
        fail("the vehicle was disarmed in flight (crash or failsafe)")
    if airborne and state["tilt"] > MAX_TILT_DEG:
        fail(f"the vehicle tilted {state['tilt']:.0f} deg (flipped)")


def cmd(command, *p, tries=60, airborne=False):  # COMMAND_LONG until ACCEPTED; unset params are NaN
    for _ in range(tries):  # e.g. arming is denied until the simulator link is up
        heartbeat()
        m.mav.command_long_send(SYS, COMP, command, 0, *(list(p) + [math.nan] * 7)[:7])
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
        if ack and ack.command == command and ack.result == 0:
            return
        watch(airborne)
        time.sleep(0.5)
    text = m.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
    fail(f"command {command} refused{': ' + text.text if text else ''}")


def wait_for(what, done, seconds, airborne=True, landing=False):
    end = time.time() + seconds
    while not done():
        if time.time() > end:
            fail(f"{what} did not happen within {seconds:g} s")
        heartbeat()
        watch(airborne, landing)
        time.sleep(0.1)


if not state["armed"]:  # else: already flying (e.g. after sitl-gcs)
    cmd(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    state["armed"] = True  # ACCEPTED; the heartbeats recv_match skipped meanwhile said otherwise
    cmd(mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 3.0)
    wait_for("the climb to 2.7 m", lambda: state["pos"] is not None and state["pos"].z < -2.7, 30.0)
r, w, t0 = 2.0, 1.0, time.time()  # x_d(t) = r [cos wt, sin wt] at z = -3 m, velocity and acceleration
while (t := time.time() - t0) < 20:
    c, s = math.cos(w * t), math.sin(w * t)
    m.mav.set_position_target_local_ned_send(
        0, SYS, COMP, 1, 2048, r * c, r * s, -3, -r * w * s, r * w * c, 0, -r * w * w * c, -r * w * w * s, 0, 0, 0
    )  # mask: ignore yaw rate
    if int(t * 20) % 20 == 0:  # once a second: our heartbeat, and OFFBOARD (PX4 main mode 6) until it shows
        heartbeat()
        if t > 0.5 and state["mode"] != 6:
            m.mav.command_long_send(SYS, COMP, 176, 0, 1, 6, 0, 0, 0, 0, 0)
    watch(airborne=True)
    time.sleep(0.05)
pos, mode = state["pos"], state["mode"]
print(
    f"x = {pos.x:+.2f} {pos.y:+.2f} {pos.z:+.2f} m, radius {math.hypot(pos.x, pos.y):.2f} m (circle: 2 m; the "
    f"paper's law flies ~0.7 m outside it, Lee's on it), mode {'OFFBOARD' if mode == 6 else mode}"
)
cmd(mavutil.mavlink.MAV_CMD_NAV_LAND, airborne=True)
wait_for("the landing and disarm", lambda: not state["armed"], 90.0, landing=True)  # tilt still watched
if state["pos"].z < -0.5:
    fail(f"disarmed at {-state['pos'].z:.1f} m above the ground")
if state["tilt"] > 30.0:
    fail(f"landed tilted {state['tilt']:.0f} deg")
print(f"landed upright (tilt {state['tilt']:.0f} deg) and disarmed, system {SYS}")
