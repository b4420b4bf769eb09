"""Median time of one controller update [us] on this machine.

Usage: ``.venv/bin/python bench/bench_controller.py [name ...]`` (default: paper and
paper-adaptive). The vehicle flies nowhere: the same state on the paper's high-speed circle
(r = 2 m, w = 5.25 rad/s, 1 ms samples) is fed repeatedly, so the nearest-point search runs its
warm-started local path, as in flight. Speed is measured here only, never asserted in tests.

Measured while choosing the default eq. (9) gain PAP_KP (plant with rotors, 250 Hz control,
1 kHz RK4; see the lead's report): on the tethered high-speed circle every finite gain 0.5-8 1/s
held the path within ~2 cm, while the paper-literal 1/dt = 250 1/s tumbled (attitude error pi,
|x - x_d(t1)| ~ 1.5 m); 1/dt also diverged on the untethered low-speed circle and the flip.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.laws.controllers.registry import make_controller  # noqa: E402
from autopilot.laws.model import VehicleModel  # noqa: E402
from autopilot.laws.trajectory import Trajectory  # noqa: E402
from autopilot.laws.types import VehicleState  # noqa: E402

J_PAPER = np.diag([0.0820, 0.0820, 0.1490])  # eq. (27)


def measure_controller_update_us(name: str = "paper", n: int = 20000, repeats: int = 5, dt_s: float = 0.004) -> float:
    """Median wall time of one ``update`` of controller ``name`` [us] (after a JIT warm-up)."""
    model = VehicleModel(4.0, J_PAPER, 9.81)
    ctrl = make_controller(name, model, {}, dt_s)
    traj = Trajectory.circle(2.0, 5.25, duration_s=30.0)
    state = VehicleState(
        t_s=0.5,
        position_ned_m=np.array([1.9, 0.3, 0.05]),
        velocity_ned_m_s=np.array([-1.0, 10.0, 0.1]),
        q_wxyz=np.array([0.999, 0.02, -0.03, 0.01]) / np.linalg.norm([0.999, 0.02, -0.03, 0.01]),
        omega_frd_rad_s=np.array([0.1, -0.2, 0.05]),
    )
    for _ in range(200):  # compile / warm caches
        ctrl.update(state, traj)
    medians = []
    clock = time.perf_counter
    for _ in range(repeats):
        samples = []
        for _ in range(n // repeats):
            t0 = clock()
            ctrl.update(state, traj)
            samples.append(clock() - t0)
        medians.append(statistics.median(samples))
    return 1e6 * statistics.median(medians)


def main(argv: list[str] | None = None) -> int:
    names = (argv if argv else None) or ["paper", "paper-adaptive"]
    for name in names:
        print(f"{name}: {measure_controller_update_us(name):.2f} us per update (median)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
