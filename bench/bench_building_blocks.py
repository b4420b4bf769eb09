"""Cost of the autopilot's building blocks (median microseconds per call, JIT warmed up).

    .venv/bin/python bench/bench_building_blocks.py

Each ``measure_*_us()`` returns the median over several batches of the mean time per call in a
batch, so a later benchmark suite can import and tabulate them. Timings are of the public Python
entry points (argument checks and result objects included), as the controllers call them.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.laws import so3  # noqa: E402
from autopilot.laws.allocation import Allocator  # noqa: E402
from autopilot.laws.differential_trajectory import DifferentialTrajectory  # noqa: E402
from autopilot.laws.trajectory import Trajectory  # noqa: E402
from sitl_common.airframe import Airframe  # noqa: E402
from sitl_common.jit import JIT_ENABLED  # noqa: E402


def _median_us(call, n_calls: int = 2000, batches: int = 15) -> float:
    """Median over ``batches`` of the mean time [us] of ``call(i)`` for i in range(n_calls)."""
    for i in range(min(n_calls, 200)):  # JIT compilation and caches
        call(i)
    per_call = []
    for _ in range(batches):
        t0 = time.perf_counter()
        for i in range(n_calls):
            call(i)
        per_call.append((time.perf_counter() - t0) / n_calls * 1e6)
    return statistics.median(per_call)


def measure_log_so3_us() -> float:
    """One ``so3.log_so3`` of a generic rotation (60 deg)."""
    R = so3.exp_so3(np.array([0.3, -0.8, 0.5]) / math.sqrt(0.98) * math.radians(60.0))
    return _median_us(lambda i: so3.log_so3(R), n_calls=20000)


def _difftraj_on(traj: Trajectory, omega: float, radius: float, n_points: int) -> float:
    # the vehicle flies the path 10 cm outside and 20 cm low, one 2 ms control step per call
    law = DifferentialTrajectory(gain_1_s=2.0)
    phases = omega * 0.002 * np.arange(n_points)
    points = np.stack(
        [(radius + 0.1) * np.cos(phases), (radius + 0.1) * np.sin(phases), np.full(n_points, 0.2)], axis=1
    )
    law.update(points[0], traj)
    return _median_us(lambda i: law.update(points[i % n_points], traj), n_calls=n_points, batches=9)


def measure_difftraj_circle_us() -> float:
    """One ``DifferentialTrajectory.update`` on a 15 s circle (r 2 m, 5.25 rad/s, 1 ms samples)."""
    traj = Trajectory.circle(2.0, 5.25, duration_s=15.0, sample_dt_s=1e-3)
    return _difftraj_on(traj, 5.25, 2.0, 5000)


def measure_difftraj_long_us() -> float:
    """One ``DifferentialTrajectory.update`` on a 10^5-sample trajectory (100 s circle, 1 ms samples)."""
    traj = Trajectory.circle(2.0, 1.0, duration_s=99.999, sample_dt_s=1e-3)
    assert len(traj) == 100_000
    return _difftraj_on(traj, 1.0, 2.0, 40_000)


def measure_allocate_us() -> float:
    """One ``Allocator.allocate``: alternately an in-envelope request and a yaw-saturated one."""
    airframe = Airframe(arm_length_m=0.315, thrust_coefficient=1.3234e-5, moment_coefficient=1.0697e-7)
    alloc = Allocator(airframe, max_speed_rad_s=1750.0)
    torques = [np.array([0.2, -0.1, 0.05]), np.array([0.5, -0.8, 50.0])]
    return _median_us(lambda i: alloc.allocate(39.24, torques[i & 1]), n_calls=20000)


def measure_allocate_saturated_us() -> float:
    """One ``Allocator.allocate`` that needs the full saturation path (thrust above the maximum)."""
    airframe = Airframe(arm_length_m=0.315, thrust_coefficient=1.3234e-5, moment_coefficient=1.0697e-7)
    alloc = Allocator(airframe, max_speed_rad_s=1750.0)
    tau = np.array([1.0, 0.4, 0.2])
    return _median_us(lambda i: alloc.allocate(400.0, tau), n_calls=20000)


def measure_trajectory_sample_us() -> float:
    """One ``Trajectory.sample`` on the 15 s circle (the time-indexed baselines' reference)."""
    traj = Trajectory.circle(2.0, 5.25, duration_s=15.0, sample_dt_s=1e-3)
    return _median_us(lambda i: traj.sample(0.0013 * (i % 10000)), n_calls=20000)


MEASUREMENTS = {
    "log_so3": measure_log_so3_us,
    "difftraj_update_circle_15s": measure_difftraj_circle_us,
    "difftraj_update_1e5_samples": measure_difftraj_long_us,
    "allocate": measure_allocate_us,
    "allocate_saturated": measure_allocate_saturated_us,
    "trajectory_sample": measure_trajectory_sample_us,
}


def main() -> int:
    print(f"numba JIT: {'on' if JIT_ENABLED else 'off (DIFFTRAJ_NO_JIT)'}; median microseconds per call")
    for name, fn in MEASUREMENTS.items():
        print(f"  {name:30s} {fn():8.2f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
