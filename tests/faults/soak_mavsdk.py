"""The MAVSDK-Python (mavsdk-grpc) side of the soak (test_soak.py), run as its own process.

    python soak_mavsdk.py --api-port PORT --grpc-port PORT --stop-file PATH

Connects (udpin on the autopilot's API link), arms, takes off, then repeats until PATH exists:
a four-waypoint mission (uploaded each cycle, the mission plugin), then an offboard circle
(set_position_velocity_ned, 20 Hz of wall time as MAVSDK's own resend: the point on the circle a
little ahead of the vehicle's bearing and the tangent velocity, one lap) ended by offboard.stop
(-> HOLD). Then return to launch and wait for the disarm. The circle follows the vehicle's
bearing, not a clock, so it flies the same at any speed factor. Prints ``STEP name {json}`` per
milestone and ``DONE``; on any failure ``FAIL reason`` and exit 1. Every await has a timeout.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import sys

from mavsdk_grpc import System

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "clients"))
from mavsdk_flight import first, mission_item, run_reported, step  # noqa: E402  (the clients' script helpers)
from mavsdk_grpc.mission import MissionPlan
from mavsdk_grpc.offboard import OffboardError, PositionNedYaw, VelocityNedYaw
from mavsdk_grpc.telemetry import FlightMode

ALT_M = 3.0
MISSION_NE = [(6.0, 0.0), (6.0, 6.0), (0.0, 6.0), (0.0, 0.0)]
CIRCLE_CENTRE_NE = (0.0, 0.0)
CIRCLE_RADIUS_M = 3.0
CIRCLE_SPEED_M_S = 1.5
CIRCLE_LEAD_RAD = 0.3


async def fly_mission(drone, home) -> None:
    plan = MissionPlan([mission_item(home, n, e, ALT_M) for n, e in MISSION_NE])
    await asyncio.wait_for(drone.mission.upload_mission(plan), 30)
    await asyncio.wait_for(drone.mission.start_mission(), 10)
    await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.MISSION, 10, "MISSION")
    for _ in range(2400):
        if await asyncio.wait_for(drone.mission.is_mission_finished(), 10):
            return
        await asyncio.sleep(0.05)
    raise AssertionError("mission not finished within 2400 polls")


async def fly_circle(drone) -> float:
    """One lap around CIRCLE_CENTRE_NE; returns the largest radial error seen [m]."""
    latest = {}

    async def watch():
        async for pv in drone.telemetry.position_velocity_ned():
            latest["pv"] = pv

    watcher = asyncio.ensure_future(watch())
    try:
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
        await asyncio.wait_for(drone.offboard.set_position_ned(PositionNedYaw(pv.position.north_m,
                               pv.position.east_m, -ALT_M, 0.0)), 10)  # fmt: skip
        try:
            await asyncio.wait_for(drone.offboard.start(), 15)
        except OffboardError as exc:
            raise AssertionError(f"offboard.start failed: {exc._result.result}") from None
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.OFFBOARD, 10, "OFFBOARD")
        swept, last, worst = 0.0, None, 0.0
        for _ in range(100_000):
            p = latest.get("pv", pv).position
            dn, de = p.north_m - CIRCLE_CENTRE_NE[0], p.east_m - CIRCLE_CENTRE_NE[1]
            bearing = math.atan2(de, dn)
            if last is not None:
                swept += math.remainder(bearing - last, 2 * math.pi)
                worst = max(worst, abs(math.hypot(dn, de) - CIRCLE_RADIUS_M)) if abs(swept) > 1.0 else worst
            last = bearing
            if swept >= 2 * math.pi:
                break
            a = bearing + CIRCLE_LEAD_RAD
            n, e = (
                CIRCLE_CENTRE_NE[0] + CIRCLE_RADIUS_M * math.cos(a),
                CIRCLE_CENTRE_NE[1] + CIRCLE_RADIUS_M * math.sin(a),
            )
            vn, ve = -CIRCLE_SPEED_M_S * math.sin(a), CIRCLE_SPEED_M_S * math.cos(a)
            await asyncio.wait_for(
                drone.offboard.set_position_velocity_ned(
                    PositionNedYaw(n, e, -ALT_M, 0.0), VelocityNedYaw(vn, ve, 0.0, 0.0)
                ),
                10,
            )
            await asyncio.sleep(0.05)
        else:
            raise AssertionError(f"circle not closed: swept {swept:.2f} rad")
        await asyncio.wait_for(drone.offboard.stop(), 15)
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 10, "HOLD after offboard")
        return worst
    finally:
        watcher.cancel()


async def fly(api_port: int, grpc_port: int, stop_file: str) -> None:
    drone = System(port=grpc_port)
    try:
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{api_port}"), 30)
        await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connection")
        step("connected")
        await asyncio.wait_for(drone.action.set_takeoff_altitude(ALT_M), 10)
        await asyncio.wait_for(drone.mission.set_return_to_launch_after_mission(False), 10)
        await asyncio.wait_for(drone.action.arm(), 10)
        await asyncio.wait_for(drone.action.takeoff(), 10)
        await first(drone.telemetry.position_velocity_ned(), lambda p: p.position.down_m < -ALT_M + 0.5, 60, "climb")
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 60, "HOLD after takeoff")
        step("airborne")
        home = await first(drone.telemetry.home(), lambda h: True, 10, "home")
        cycles, worst = 0, 0.0
        while not os.path.exists(stop_file):
            await fly_mission(drone, home)
            worst = max(worst, await fly_circle(drone))
            cycles += 1
            if cycles == 1:
                step("first_cycle", circle_radial_error_m=worst)
        step("cycles", cycles=cycles, circle_radial_error_m=worst)
        await asyncio.wait_for(drone.action.return_to_launch(), 10)
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH, 10, "RTL")
        await first(drone.telemetry.armed(), lambda a: not a, 300, "disarm after RTL")
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
        step("landed", north_m=pv.position.north_m, east_m=pv.position.east_m)
    finally:
        drone._stop_mavsdk_server()


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--api-port", type=int, required=True)
    p.add_argument("--grpc-port", type=int, required=True)
    p.add_argument("--stop-file", required=True)
    args = p.parse_args()
    return run_reported(fly(args.api_port, args.grpc_port, args.stop_file))


if __name__ == "__main__":
    sys.exit(main())
