"""A MAVSDK-Python (mavsdk-grpc) flight that loses a motor, run as its own process by
test_mavsdk_rotor_loss.py (issue 20).

    python mavsdk_rotor_loss.py --api-port PORT --grpc-port PORT

Connects, takes off to 5 m, waits for Hold, injects ``failure.inject(SYSTEM_MOTOR, OFF, 2)``
(MAV_CMD_INJECT_FAILURE, relayed to the simulator), waits for the autopilot's STATUSTEXT
``motor 2 lost: fault-tolerant flight``, holds 5 s (lowest height recorded), lands
(``action.land``) and waits for the disarm. One ``STEP name {json}`` line per milestone, ``DONE`` or
``FAIL reason`` last; every await has a timeout.
"""

from __future__ import annotations

import argparse
import asyncio
import time

from mavsdk_flight import first, run_reported, step
from mavsdk_grpc import System
from mavsdk_grpc.failure import FailureType, FailureUnit
from mavsdk_grpc.telemetry import FlightMode, LandedState

MOTOR = 2


async def fly(api_port: int, grpc_port: int) -> None:
    drone = System(port=grpc_port)
    try:
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{api_port}"), 30)
        await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connection")
        step("connected")
        await asyncio.wait_for(drone.action.set_takeoff_altitude(5.0), 10)
        await asyncio.wait_for(drone.action.arm(), 10)
        await first(drone.telemetry.armed(), lambda a: a, 10, "armed")
        await asyncio.wait_for(drone.action.takeoff(), 10)
        await first(drone.telemetry.position_velocity_ned(), lambda p: p.position.down_m < -4.7, 40, "climb to 4.7 m")
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 30, "HOLD after takeoff")
        await asyncio.sleep(2.0)
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
        hover = (pv.position.north_m, pv.position.east_m, pv.position.down_m)
        step("hover", north_m=hover[0], east_m=hover[1], down_m=hover[2])
        texts = drone.telemetry.status_text()
        await asyncio.wait_for(drone.failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, MOTOR), 15)
        step("injected")
        said = await first(texts, lambda t: f"motor {MOTOR} lost" in t.text, 15, "the rotor-loss STATUSTEXT")
        step("said", text=said.text, type=str(said.type))
        lowest = hover[2]
        far = 0.0
        end = time.monotonic() + 5.0
        async for p in drone.telemetry.position_velocity_ned():
            lowest = max(lowest, p.position.down_m)
            far = max(far, ((p.position.north_m - hover[0]) ** 2 + (p.position.east_m - hover[1]) ** 2) ** 0.5)
            if time.monotonic() > end:
                break
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
        step("held", altitude_loss_m=lowest - hover[2], max_horizontal_m=far, north_m=pv.position.north_m,
             east_m=pv.position.east_m)  # fmt: skip
        await asyncio.wait_for(drone.action.land(), 10)
        step("land")
        await first(drone.telemetry.armed(), lambda a: not a, 90, "disarm after landing")
        ls = await first(drone.telemetry.landed_state(), lambda s: s == LandedState.ON_GROUND, 10, "ON_GROUND")
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10, "position")
        step("landed", landed_state=str(ls), north_m=pv.position.north_m, east_m=pv.position.east_m,
             held_north_m=hover[0], held_east_m=hover[1])  # fmt: skip
    finally:
        drone._stop_mavsdk_server()


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--api-port", type=int, required=True)
    p.add_argument("--grpc-port", type=int, required=True)
    args = p.parse_args()
    return run_reported(asyncio.wait_for(fly(args.api_port, args.grpc_port), 200))


if __name__ == "__main__":
    raise SystemExit(main())
