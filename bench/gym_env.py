"""The Gymnasium environment's speed (gcs_tools/gym_env, docs/gym.md), beside RotorPy's
``QuadrotorEnv`` when it can be imported.

    .venv/bin/python bench/gym_env.py [--steps N] [--rounds R]

- steps/s of one ``difftraj_sitl/Hover-v0`` (``setpoint`` level: the paper's law in the loop;
  50 Hz steps = 5 control periods of 250 Hz, 20 physics steps of 1 kHz each), medians of rounds;
  the same for the ``motors`` level (the autopilot only estimates);
- steps/s of a vector of 2 across processes (``gymnasium.vector.AsyncVectorEnv``: all env steps
  per wall second, on the machine's cores), and of the sync vector of 2 in one process;
- reset latency [ms]: ``reset(seed=k)`` (new randomised scenario, Session, Autopilot, take-off),
  median and 90th percentile; with ``estimator='ekf'`` it includes the 5 s simulated pre-roll;
- RotorPy 3's ``QuadrotorEnv`` (``cmd_ctbr``, one drone, its default 100 Hz) steps/s; RotorPy 3's
  is a batched stable-baselines3 ``VecEnv`` on torch: without torch and stable_baselines3 it is
  not measured and the result says why.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def _make(action="setpoint", estimator="truth"):
    import gymnasium

    import gcs_tools.gym_env  # noqa: F401

    return gymnasium.make(
        "difftraj_sitl/Hover-v0", action=action, estimator=estimator, episode_s=3000.0, disable_env_checker=True
    )


def _steps_per_s(env, steps: int, action) -> float:
    env.reset(seed=0)
    t = time.perf_counter()
    for _ in range(steps):
        env.step(action)
    return steps / (time.perf_counter() - t)


def measure_single(steps: int, rounds: int, level: str = "setpoint") -> list[float]:
    import numpy as np

    env = _make(level)
    a = np.zeros(env.action_space.shape, np.float32)
    if level == "motors":
        a[:] = 0.2
    _steps_per_s(env, 20, a)  # compile and warm up, not timed
    return [_steps_per_s(env, steps, a) for _ in range(rounds)]


def measure_vector(steps: int, rounds: int, across_processes: bool) -> list[float]:
    import gymnasium
    import numpy as np

    cls = gymnasium.vector.AsyncVectorEnv if across_processes else gymnasium.vector.SyncVectorEnv
    envs = cls([_make, _make])
    a = np.zeros((2, 4), np.float32)
    envs.reset(seed=[0, 1])
    for _ in range(20):
        envs.step(a)
    out = []
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(steps):
            envs.step(a)
        out.append(2 * steps / (time.perf_counter() - t))
    envs.close()
    return out


def measure_reset_ms(n: int, estimator: str = "truth") -> list[float]:
    env = _make(estimator=estimator)
    env.reset(seed=0)
    out = []
    for k in range(n):
        t = time.perf_counter()
        env.reset(seed=k + 1)
        out.append(1e3 * (time.perf_counter() - t))
    return out


def measure_rotorpy_env(steps: int, rounds: int) -> dict:
    try:
        import numpy as np
        from rotorpy.learning.quadrotor_environments import QuadrotorEnv
    except Exception as exc:  # RotorPy absent, or its torch / stable_baselines3
        return {"rotorpy_env_steps_per_s": None, "rotorpy_env_note": f"not measured: {type(exc).__name__}: {exc}"}
    env = QuadrotorEnv(1, None, control_mode="cmd_ctbr")
    env.reset()
    a = np.zeros((1, 4))
    out = []
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(steps):
            env.step(a)
        out.append(steps / (time.perf_counter() - t))
    return {"rotorpy_env_steps_per_s": statistics.median(out), "rotorpy_env_steps_per_s_runs": out}


def _p90(xs):
    return sorted(xs)[int(0.9 * (len(xs) - 1))]


def measure_all(steps: int = 500, rounds: int = 3, resets: int = 50) -> dict:
    res = {}
    for key, runs in (
        ("gym_steps_per_s", measure_single(steps, rounds)),
        ("gym_steps_per_s_motors", measure_single(steps, rounds, "motors")),
        ("gym_vector2_async_steps_per_s", measure_vector(steps, rounds, True)),
        ("gym_vector2_sync_steps_per_s", measure_vector(steps, rounds, False)),
    ):
        res[key], res[key + "_runs"] = statistics.median(runs), runs
    for key, est, n in (("gym_reset_ms", "truth", resets), ("gym_reset_ms_ekf", "ekf", max(3, resets // 10))):
        runs = measure_reset_ms(n, est)
        res[key], res[key + "_p90"], res[key + "_min"] = statistics.median(runs), _p90(runs), min(runs)
    res.update(measure_rotorpy_env(steps, rounds))
    if res.get("rotorpy_env_steps_per_s"):
        res["gym_vs_rotorpy_env"] = res["gym_steps_per_s"] / res["rotorpy_env_steps_per_s"]
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--resets", type=int, default=50)
    args = ap.parse_args(argv)
    for k, v in measure_all(args.steps, args.rounds, args.resets).items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
