"""The reference point: RotorPy (an established Python quadrotor simulator) at 1 kHz physics.

    .venv/bin/python bench/rotorpy_baseline.py [--sim-s S]

RotorPy 3.x (optional bench dependency: ``pip install 'rotorpy>=3,<4'``) with its SE3
controller flying its circular trajectory, ``sim_rate=1000`` (its controller runs at the physics
rate; ours runs at 250 Hz over a 1 kHz plant, the default rates), no plotting, no animation.
The real-time factor is simulated seconds per wall second of ``Environment.run``.
"""

from __future__ import annotations

import argparse
import time

ROTORPY_REQUIREMENT = "rotorpy>=3,<4"


def rotorpy_version() -> str | None:
    """The installed RotorPy version, or None when it is absent."""
    try:
        from importlib.metadata import version

        return version("rotorpy")
    except Exception:
        return None


def _environment(physics_rate_hz: float):
    import numpy as np
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    traj = ThreeDCircularTraj(center=np.zeros(3), radius=np.array([2.0, 2.0, 0.0]), freq=np.array([0.2, 0.2, 0.0]))
    start = traj.update(0.0)["x"]
    initial = {
        "x": np.array(start, dtype=float),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, 1788.53),
    }
    return Environment(
        vehicle=Multirotor(quad_params, initial_state=initial),
        controller=SE3Control(quad_params),
        trajectory=traj,
        sim_rate=physics_rate_hz,
    )


def measure_rotorpy_rtf(sim_s: float = 1.5, physics_rate_hz: float = 1000.0) -> dict:
    """One RotorPy run: {'rtf', 'sim_s', 'wall_s', 'exit'}; ImportError when RotorPy is absent."""
    import matplotlib

    matplotlib.use("Agg")  # Environment.run builds a Plotter; never open a window
    env = _environment(physics_rate_hz)
    t0 = time.perf_counter()
    result = env.run(t_final=sim_s, terminate=False, plot=False, animate_bool=False, verbose=False)
    wall = time.perf_counter() - t0
    flown = float(result["time"][-1])
    return {"rtf": flown / wall, "sim_s": flown, "wall_s": wall, "exit": str(result["exit"].value)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-s", type=float, default=1.5)
    args = ap.parse_args(argv)
    if rotorpy_version() is None:
        print(f"RotorPy not installed (pip install '{ROTORPY_REQUIREMENT}')")
        return 0
    r = measure_rotorpy_rtf(args.sim_s)
    print(
        f"RotorPy {rotorpy_version()}: real-time factor {r['rtf']:.3f} ({r['sim_s']:.2f} s simulated in "
        f"{r['wall_s']:.2f} s wall; {r['exit']})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
