"""Cost of one 1 kHz RK4 plant step with drag and the constraint tether on.

Usage: ``.venv/bin/python bench/bench_physics.py`` prints microseconds per step (median of
several repeats, JIT warm-up excluded) for

- compiled kernels, many steps per ``Plant.step(n)`` call (the kernel's own cost),
- compiled kernels, one ``Plant.step(1)`` call per step (what a lockstep loop pays),
- plain Python (``DIFFTRAJ_NO_JIT=1``, measured in a subprocess), same two ways,

and the plain/compiled ratio. :func:`measure_physics_step_us` is importable by a benchmark suite.

The flight: the paper's high-speed case, 10.5 m/s on the 2 m tether, level, rotors at hover
speed (the tether supplies the centripetal force), eq. (4) drag with the paper's coefficients.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from simulator.physics.plant import Plant  # noqa: E402
from sitl_common.airframe import Airframe  # noqa: E402
from sitl_common.vehicle_config import MotorConfig, VehicleConfig  # noqa: E402


def _vehicle() -> VehicleConfig:
    try:
        from sitl_common.vehicle_config import load_vehicle

        return load_vehicle()
    except Exception:  # the loader may not exist yet; the paper's values
        return VehicleConfig(
            name="paper-quad",
            mass_kg=4.0,
            inertia_kg_m2=np.diag([0.082, 0.082, 0.149]),
            gravity_m_s2=9.81,
            airframe=Airframe(arm_length_m=0.315, thrust_coefficient=1.3234e-5, moment_coefficient=1.0697e-7),
            motor=MotorConfig(max_speed_rad_s=1750.0, min_speed_rad_s=0.0, time_constant_s=0.0),
            drag_mu1=0.172,
            drag_mu2=0.0025,
            tether_length_m=2.0,
        )


def _circling_plant() -> Plant:
    vehicle = _vehicle()
    plant = Plant(vehicle, rate_hz=1000.0)
    plant.set_drag(vehicle.drag_mu1, vehicle.drag_mu2)
    plant.set_tether("constraint", vehicle.tether_length_m)
    hover = vehicle.airframe.hover_speed_rad_s(vehicle.mass_kg, vehicle.gravity_m_s2)
    plant.reset(
        (vehicle.tether_length_m, 0.0, 0.0), (0.0, 10.5, 0.0), motor_speeds_rad_s=[hover] * vehicle.airframe.n_motors
    )
    return plant


def measure_physics_step_us(steps: int = 20_000, batch: int = 1000, repeats: int = 7) -> float:
    """Median microseconds per 1 kHz RK4 step (drag + constraint tether on).

    ``batch`` steps per ``Plant.step`` call (1 = one call per step, including the Python call
    overhead). Uses whichever kernels this process has (compiled unless DIFFTRAJ_NO_JIT=1).
    The first call (JIT compilation or cache load) is excluded.
    """
    plant = _circling_plant()
    plant.step(batch)  # warm-up: compile or load the cached kernels
    calls = max(1, steps // batch)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            plant.step(batch)
        samples.append((time.perf_counter() - t0) / (calls * batch) * 1e6)
    return statistics.median(samples)


def _plain_python_us() -> dict[str, float]:
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]);"
        "from sitl_common import jit; assert not jit.JIT_ENABLED;"
        "import bench.bench_physics as b;"
        "print(json.dumps({'batch': b.measure_physics_step_us(steps=2000, batch=1000, repeats=5),"
        " 'single': b.measure_physics_step_us(steps=2000, batch=1, repeats=5)}))"
    )
    env = dict(os.environ, DIFFTRAJ_NO_JIT="1")
    res = subprocess.run(
        [sys.executable, "-c", code, str(REPO)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    from sitl_common import jit

    print("physics step: 1 kHz RK4, drag + constraint tether, 10.5 m/s circle (median us/step)")
    if jit.JIT_ENABLED:
        batch = measure_physics_step_us()
        single = measure_physics_step_us(steps=20_000, batch=1)
        print(f"  compiled      step(1000): {batch:8.3f} us   step(1) per call: {single:8.3f} us")
    else:
        print("  compiled: numba disabled in this process (DIFFTRAJ_NO_JIT set or numba missing)")
        batch = single = float("nan")
    plain = _plain_python_us()
    print(f"  plain Python  step(1000): {plain['batch']:8.3f} us   step(1) per call: {plain['single']:8.3f} us")
    if jit.JIT_ENABLED:
        print(f"  plain/compiled: {plain['batch'] / batch:.0f}x (kernel), {plain['single'] / single:.0f}x (per call)")


if __name__ == "__main__":
    main()
