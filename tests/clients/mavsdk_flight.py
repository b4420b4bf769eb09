"""A MAVSDK-Python (mavsdk-grpc) flight, run as its own process by test_mavsdk.py.

    python mavsdk_flight.py --api-port PORT --grpc-port PORT

Connects (udpin on the autopilot's API port), arms, takes off, starts offboard with
set_position_ned, flies to a point, stops offboard (-> Hold), goes to a global point with
action.goto_location (DO_REPOSITION), flies a three-waypoint mission (the mission plugin), returns
to launch (action.return_to_launch) and waits for the disarm after the landing.
Prints one ``STEP name {json}`` line per milestone and exits 0; on any failure or timeout prints
``FAIL reason`` and exits 1. Every await has a timeout. The mavsdk_server child is killed at exit
(and the test kills the whole process group anyway).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import sys

from mavsdk_grpc import System
from mavsdk_grpc.mission import MissionItem, MissionPlan
from mavsdk_grpc.offboard import OffboardError, PositionNedYaw
from mavsdk_grpc.telemetry import FlightMode, LandedState

TARGET_NED = (1.5, -1.0, -2.5)
GOTO_NED = (4.0, 3.0, -3.0)
MISSION_NED = [(8.0, 3.0, -3.0), (8.0, -3.0, -3.0), (2.0, -3.0, -3.0)]
RTL_ALT_M = 4.0
EARTH_RADIUS_M = 6378137.0


def mission_item(home, north_m: float, east_m: float, up_m: float) -> MissionItem:
    lat = home.latitude_deg + math.degrees(north_m / EARTH_RADIUS_M)
    lon = home.longitude_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(home.latitude_deg))))
    nan = float("nan")
    return MissionItem(
        lat, lon, up_m, 3.0, False, nan, nan, MissionItem.CameraAction.NONE, nan, nan, nan, nan, nan,
        MissionItem.VehicleAction.NONE,
    )  # fmt: skip


async def near(drone, ned, radius_m: float) -> bool:
    pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
    return math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), ned) < radius_m


def step(name: str, **info) -> None:
    print(f"STEP {name} {json.dumps(info)}", flush=True)


async def first(stream, predicate, timeout: float, what: str):
    async def go():
        async for item in stream:
            if predicate(item):
                return item

    try:
        return await asyncio.wait_for(go(), timeout)
    except TimeoutError:
        raise AssertionError(f"timeout ({timeout} s) waiting for {what}") from None


async def fly(api_port: int, grpc_port: int) -> None:
    drone = System(port=grpc_port)
    try:
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{api_port}"), 30)
        await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connection")
        step("connected")
        mode = await first(drone.telemetry.flight_mode(), lambda m: True, 10, "flight mode")
        step("mode", mode=str(mode))
        await asyncio.wait_for(drone.action.set_takeoff_altitude(2.0), 10)
        alt = await asyncio.wait_for(drone.action.get_takeoff_altitude(), 10)
        step("takeoff_altitude", value=alt)
        await asyncio.wait_for(drone.action.arm(), 10)
        await first(drone.telemetry.armed(), lambda a: a, 10, "armed")
        step("armed")
        await asyncio.wait_for(drone.action.takeoff(), 10)
        pv = await first(
            drone.telemetry.position_velocity_ned(), lambda p: p.position.down_m < -1.7, 30, "climb to 1.7 m"
        )
        step("airborne", down_m=pv.position.down_m)
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 30, "HOLD after takeoff")
        step("hold")
        # an off-by-default stream switched on by MAVSDK (SET_MESSAGE_INTERVAL ODOMETRY)
        await asyncio.wait_for(drone.telemetry.set_rate_odometry(10.0), 10)
        odo = await first(drone.telemetry.odometry(), lambda o: o.position_body.z_m < -1.7, 10, "odometry")
        step("odometry", down_m=odo.position_body.z_m)

        await asyncio.wait_for(
            drone.offboard.set_position_ned(PositionNedYaw(pv.position.north_m, pv.position.east_m, -2.0, 0.0)), 10
        )
        try:
            await asyncio.wait_for(drone.offboard.start(), 15)
        except OffboardError as exc:
            raise AssertionError(f"offboard.start failed: {exc._result.result}") from None
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.OFFBOARD, 10, "OFFBOARD")
        step("offboard")
        await asyncio.wait_for(drone.offboard.set_position_ned(PositionNedYaw(*TARGET_NED, 0.0)), 10)
        pv = await first(
            drone.telemetry.position_velocity_ned(),
            lambda p: math.dist((p.position.north_m, p.position.east_m, p.position.down_m), TARGET_NED) < 0.2,
            60,
            "offboard target",
        )
        step("at_target", north_m=pv.position.north_m, east_m=pv.position.east_m, down_m=pv.position.down_m)
        await asyncio.wait_for(drone.offboard.stop(), 15)
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 10, "HOLD after offboard")
        step("offboard_stopped")

        # go to a point (DO_REPOSITION, global), hold there; then return to launch and land there
        await asyncio.wait_for(drone.param.set_param_float("RTL_RETURN_ALT", RTL_ALT_M), 10)
        home = await first(drone.telemetry.home(), lambda h: True, 10, "home")
        north, east, down = GOTO_NED
        lat = home.latitude_deg + math.degrees(north / EARTH_RADIUS_M)
        lon = home.longitude_deg + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(home.latitude_deg))))
        await asyncio.wait_for(drone.action.goto_location(lat, lon, home.absolute_altitude_m - down, 0.0), 10)
        step("goto", latitude_deg=lat, longitude_deg=lon)
        pv = await first(
            drone.telemetry.position_velocity_ned(),
            lambda p: math.dist((p.position.north_m, p.position.east_m, p.position.down_m), GOTO_NED) < 0.3,
            60,
            "go-to point",
        )
        mode = await first(drone.telemetry.flight_mode(), lambda m: True, 10, "flight mode")
        step("at_goto", north_m=pv.position.north_m, east_m=pv.position.east_m, mode=str(mode))
        # a three-waypoint mission (MISSION_COUNT / MISSION_ITEM_INT, DO_CHANGE_SPEED items), then Hold
        plan = MissionPlan([mission_item(home, n, e, -d) for n, e, d in MISSION_NED])
        await asyncio.wait_for(drone.mission.set_return_to_launch_after_mission(False), 10)
        await asyncio.wait_for(drone.mission.upload_mission(plan), 20)
        await asyncio.wait_for(drone.mission.start_mission(), 10)
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.MISSION, 10, "MISSION")
        step("mission")
        seen = set()
        for _ in range(240):
            for k, wp in enumerate(MISSION_NED):
                if k not in seen and await near(drone, wp, 0.5):
                    seen.add(k)
            if await asyncio.wait_for(drone.mission.is_mission_finished(), 10):
                break
            await asyncio.sleep(0.25)
        else:
            raise AssertionError(f"mission not finished; waypoints passed {sorted(seen)}")
        # finished: it holds at the last one (after any overshoot of its leg's end, which a poll
        # on a loaded machine may catch: wait for the hold rather than sample one instant)
        last = MISSION_NED[-1]
        with contextlib.suppress(AssertionError):
            await first(
                drone.telemetry.position_velocity_ned(),
                lambda p: math.dist((p.position.north_m, p.position.east_m, p.position.down_m), last) < 0.5,
                30,
                "the hold at the last waypoint",
            )
            seen.add(len(MISSION_NED) - 1)
        progress = await first(drone.mission.mission_progress(), lambda p: True, 10, "mission progress")
        step("mission_finished", passed=sorted(seen), current=progress.current, total=progress.total)
        await asyncio.wait_for(drone.action.return_to_launch(), 10)
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH, 10, "RETURN_TO_LAUNCH")
        step("rtl")
        pv = await first(
            drone.telemetry.position_velocity_ned(), lambda p: p.position.down_m < -RTL_ALT_M + 0.3, 30, "RTL climb"
        )
        step("rtl_climbed", down_m=pv.position.down_m)
        await first(drone.telemetry.armed(), lambda a: not a, 90, "disarm after RTL")
        ls = await first(drone.telemetry.landed_state(), lambda s: s == LandedState.ON_GROUND, 10, "ON_GROUND")
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
        step("landed", landed_state=str(ls), north_m=pv.position.north_m, east_m=pv.position.east_m)
    finally:
        drone._stop_mavsdk_server()


def run_reported(flight) -> int:
    """Run the coroutine ``flight``; its outcome as the last line (``DONE``, or ``FAIL`` with the
    exception, which the test prints), then exit with its status. Shared by the MAVSDK scripts.
    ``os._exit``: a gRPC call abandoned by a timeout can leave a thread blocked that interpreter
    shutdown would wait for forever (seen: FAIL printed, the process alive 5 min later)."""
    code = 0
    try:
        asyncio.run(flight)
    except Exception as exc:  # report, do not hide: the test prints this
        print(f"FAIL {type(exc).__name__}: {exc}", flush=True)
        code = 1
    else:
        print("DONE", flush=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--api-port", type=int, required=True)
    p.add_argument("--grpc-port", type=int, required=True)
    args = p.parse_args()
    return run_reported(asyncio.wait_for(fly(args.api_port, args.grpc_port), 240))


if __name__ == "__main__":
    sys.exit(main())
