"""What MAVSDK-Python's examples do, written here, run as its own process by test_mavsdk_examples.py.

    python mavsdk_examples.py {attitude,orbit,geofence,mission_import} --api-port PORT --grpc-port PORT [--plan FILE]

* ``attitude`` (as examples/offboard_attitude.py): arm; set_actuator_control then offboard.start()
  must be refused (PX4 >= 1.14 dropped actuator-control offboard: no stream, no OFFBOARD);
  set_attitude(0, 0, 0, 0), start, climb at 70 % thrust, roll 30 deg at 60 %, then
  set_attitude_rate (yaw 30 deg/s), stop (-> HOLD), land, wait for the disarm.
* ``orbit`` (as examples/do_orbit.py): arm, take off, action.do_orbit (5 m clockwise at 2 m/s,
  front to the centre, around a point 8 m north of home, 5 m above it), judge 4 s of it from
  the vehicle's positions, change it while orbiting (r = -3 m: counter-clockwise), judge again,
  return_to_launch.
* ``geofence`` (as examples/geofence.py): the example's data (a square of +-0.0001 deg around
  home and a zero-radius circle at 0, 0) is refused by MAVSDK itself (mavsdk_server 4.0.5 checks
  circle radii before sending anything); the square with an exclusion circle instead is
  uploaded and downloaded back; then take off, go to a point 20 m north (outside): the fence is
  breached, the vehicle holds inside.
* ``mission_import`` (as examples/mission_import.py): import_qgroundcontrol_mission of ``--plan``
  (mission, geofence, rally points), upload_mission, upload_geofence (mission_raw),
  upload_rally_points, download_rallypoints.

Prints one ``STEP name {json}`` line per milestone and ``DONE``, exit 0; on any failure or timeout
``FAIL reason``, exit 1. Every await has a timeout.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys

from mavsdk_flight import EARTH_RADIUS_M, first, run_reported, step
from mavsdk_grpc import System
from mavsdk_grpc.action import OrbitYawBehavior
from mavsdk_grpc.geofence import Circle, FenceType, GeofenceData, GeofenceError, Point, Polygon
from mavsdk_grpc.offboard import ActuatorControl, ActuatorControlGroup, Attitude, AttitudeRate, OffboardError
from mavsdk_grpc.telemetry import FlightMode


async def connect(api_port: int, grpc_port: int) -> System:
    drone = System(port=grpc_port)
    await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{api_port}"), 30)
    await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connection")
    await first(drone.telemetry.health(), lambda h: h.is_global_position_ok and h.is_home_position_ok, 30, "health")
    step("connected")
    return drone


async def attitude(drone: System) -> None:
    await asyncio.wait_for(drone.action.arm(), 10)
    await first(drone.telemetry.armed(), lambda a: a, 10, "armed")
    step("armed")
    group = ActuatorControlGroup([0.0] * 8)
    await asyncio.wait_for(drone.offboard.set_actuator_control(ActuatorControl([group, group])), 10)
    try:
        await asyncio.wait_for(drone.offboard.start(), 15)
        raise AssertionError("offboard.start with actuator control was accepted")
    except OffboardError as exc:
        step("actuator_control_refused", result=str(exc._result.result))
    await asyncio.wait_for(drone.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0)), 10)
    await asyncio.wait_for(drone.offboard.start(), 15)
    await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.OFFBOARD, 10, "OFFBOARD")
    step("offboard")
    await asyncio.wait_for(drone.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.7)), 10)
    # High enough that the rolled phase (descending at g (1 - cos 30 deg)) cannot reach the ground
    # however late, in simulated time, a loaded machine lets this script send its next step.
    pv = await first(drone.telemetry.position_velocity_ned(), lambda p: p.position.down_m < -4.0, 20, "climb")
    step("climbed", down_m=pv.position.down_m)
    await asyncio.wait_for(drone.offboard.set_attitude(Attitude(30.0, 0.0, 0.0, 0.6)), 10)
    att = await first(drone.telemetry.attitude_euler(), lambda a: abs(a.roll_deg - 30.0) < 3.0, 10, "roll 30 deg")
    step("rolled", roll_deg=att.roll_deg)
    # level again (hover thrust holds the vertical speed), then spin about the vertical by rates
    await asyncio.wait_for(drone.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.6)), 10)
    await first(drone.telemetry.attitude_euler(), lambda a: abs(a.roll_deg) < 3.0, 10, "level")
    await asyncio.wait_for(drone.offboard.set_attitude_rate(AttitudeRate(0.0, 0.0, 30.0, 0.6)), 10)
    rate = await first(
        drone.telemetry.attitude_angular_velocity_body(), lambda w: abs(math.degrees(w.yaw_rad_s) - 30.0) < 3.0,
        10, "yaw rate 30 deg/s",
    )  # fmt: skip
    step("yaw_rate", yaw_deg_s=math.degrees(rate.yaw_rad_s))
    await asyncio.wait_for(drone.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.6)), 10)
    await asyncio.wait_for(drone.offboard.stop(), 15)
    await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 10, "HOLD after offboard")
    step("offboard_stopped")
    await asyncio.wait_for(drone.action.land(), 10)
    await first(drone.telemetry.armed(), lambda a: not a, 120, "disarm after landing")
    step("landed")


ORBIT_CENTRE_NED = (8.0, 0.0, -5.0)


def offset_latlon(home, north_m: float, east_m: float) -> tuple[float, float]:
    lat = home.latitude_deg + math.degrees(north_m / EARTH_RADIUS_M)
    lon = home.longitude_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(home.latitude_deg))))
    return lat, lon


async def judge_orbit(drone: System, seconds: float) -> dict:
    """Radius range [m], mean speed [m/s], turn sign (+ clockwise) and height range over ``seconds``."""
    n, e, d = ORBIT_CENTRE_NED
    radii, speeds, turns, downs = [], [], [], []

    async def collect():
        async for pv in drone.telemetry.position_velocity_ned():
            p, v = pv.position, pv.velocity
            dn, de = p.north_m - n, p.east_m - e
            radii.append(math.hypot(dn, de))
            speeds.append(math.hypot(v.north_m_s, v.east_m_s))
            turns.append(math.copysign(1.0, dn * v.east_m_s - de * v.north_m_s))
            downs.append(p.down_m)

    try:
        await asyncio.wait_for(collect(), seconds)
    except TimeoutError:
        pass
    return dict(r_min=min(radii), r_max=max(radii), speed=sum(speeds) / len(speeds), turn=sum(turns) / len(turns),
                down_min=min(downs), down_max=max(downs))  # fmt: skip


async def orbit(drone: System) -> None:
    home = await first(drone.telemetry.home(), lambda h: True, 10, "home")
    await asyncio.wait_for(drone.action.arm(), 10)
    await asyncio.wait_for(drone.action.takeoff(), 10)
    await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 30, "HOLD after takeoff")
    step("took_off")
    lat, lon = offset_latlon(home, *ORBIT_CENTRE_NED[:2])
    alt = home.absolute_altitude_m - ORBIT_CENTRE_NED[2]
    await asyncio.wait_for(
        drone.action.do_orbit(5.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon, alt), 10
    )
    step("orbit_accepted")
    await asyncio.sleep(8.0)  # approach and settle (the rig runs at twice real time)
    step("orbiting", **await judge_orbit(drone, 4.0))
    await asyncio.wait_for(
        drone.action.do_orbit(-3.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon, alt), 10
    )
    await asyncio.sleep(4.0)
    step("changed", **await judge_orbit(drone, 3.0))
    await asyncio.wait_for(drone.action.return_to_launch(), 10)
    await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH, 10, "RETURN_TO_LAUNCH")
    step("rtl")


async def geofence(drone: System, plan=None) -> None:
    home = await first(drone.telemetry.home(), lambda h: True, 10, "home")
    lat, lon = home.latitude_deg, home.longitude_deg
    d = 0.0001
    corners = [(-d, -d), (d, -d), (d, d), (-d, d)]
    square = Polygon([Point(lat + a, lon + b) for a, b in corners], FenceType.INCLUSION)
    try:
        await asyncio.wait_for(
            drone.geofence.upload_geofence(GeofenceData([square], [Circle(Point(0, 0), 0, FenceType.INCLUSION)])), 10
        )
        step("example_data", result="SUCCESS")
    except GeofenceError as exc:
        step("example_data", result=str(exc._result.result))
    hole = Circle(Point(lat - d / 2, lon - d / 2), 2.0, FenceType.EXCLUSION)
    await asyncio.wait_for(drone.geofence.upload_geofence(GeofenceData([square], [hole])), 10)
    back = await asyncio.wait_for(drone.geofence.download_geofence(), 10)
    step("uploaded", polygons=len(back.polygons), vertices=len(back.polygons[0].points), circles=len(back.circles),
         radius=back.circles[0].radius)  # fmt: skip
    await asyncio.wait_for(drone.action.arm(), 10)
    await asyncio.wait_for(drone.action.takeoff(), 10)
    await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 30, "HOLD after takeoff")
    north_lat, north_lon = offset_latlon(home, 20.0, 0.0)
    await asyncio.wait_for(drone.action.goto_location(north_lat, north_lon, home.absolute_altitude_m + 2.5, 0.0), 10)
    await asyncio.sleep(8.0)
    pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
    mode = await first(drone.telemetry.flight_mode(), lambda m: True, 10, "mode")
    step("held", north_m=pv.position.north_m, speed=math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s),
         mode=str(mode))  # fmt: skip


async def mission_import(drone: System, plan=None) -> None:
    out = await asyncio.wait_for(drone.mission_raw.import_qgroundcontrol_mission(plan), 10)
    step("imported", mission=len(out.mission_items), fence=len(out.geofence_items), rally=len(out.rally_items))
    await asyncio.wait_for(drone.mission_raw.upload_mission(out.mission_items), 20)
    await asyncio.wait_for(drone.mission_raw.upload_geofence(out.geofence_items), 20)
    await asyncio.wait_for(drone.mission_raw.upload_rally_points(out.rally_items), 20)
    rally = await asyncio.wait_for(drone.mission_raw.download_rallypoints(), 20)
    step("uploaded", rally=[(r.x, r.y) for r in rally])


FLIGHTS = {"attitude": attitude, "orbit": orbit, "geofence": geofence, "mission_import": mission_import}


async def run(name: str, api_port: int, grpc_port: int, plan) -> None:
    drone = await connect(api_port, grpc_port)
    try:
        await (FLIGHTS[name](drone, plan) if plan else FLIGHTS[name](drone))
    finally:
        drone._stop_mavsdk_server()


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("flight", choices=sorted(FLIGHTS))
    p.add_argument("--api-port", type=int, required=True)
    p.add_argument("--grpc-port", type=int, required=True)
    p.add_argument("--plan", default=None, help="the QGroundControl plan of mission_import")
    args = p.parse_args()
    return run_reported(asyncio.wait_for(run(args.flight, args.api_port, args.grpc_port, args.plan), 240))


if __name__ == "__main__":
    sys.exit(main())
