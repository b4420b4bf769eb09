"""Cross-entropy search of a `rates`-level hover policy on the Gymnasium environment (docs/gym.md).

    python docs/examples/cem_hover_rates.py [--iterations N] [--population N] [--episode-s S] [--seed N]

The policy is six numbers: position and velocity gains (horizontal, vertical), an attitude gain
and the hover thrust. From the observation (NED, FRD, SI) it asks for the acceleration
``a = -kp e - kd v``, tilts towards it and sends the collective thrust and body rates that the
autopilot's rate loop flies (``action='rates'``). Each candidate is scored by its return over the
same randomised episodes (seeds 0..E-1: common random numbers, so candidates differ only by their
numbers); the search keeps the best few, refits a Gaussian to them and draws again. It prints the
mean policy's return before and after, and exits 1 if the search did not improve it.
Needs only numpy and gymnasium (the `gym` extra).
"""

from __future__ import annotations

import argparse
import math
import sys

import gymnasium
import numpy as np

import gcs_tools.gym_env  # noqa: F401  (registers difftraj_sitl/Hover-v0)
from gcs_tools.gym_env.env import RATES_MAX_RAD_S

G = 9.81
START = np.array([0.3, 0.3, 0.5, 0.5, 2.0, 0.5])  # kp_xy, kd_xy, kp_z, kd_z, k_att, hover thrust: a poor start
SCALE = np.array([1.0, 1.0, 1.0, 1.0, 3.0, 0.1])  # the search's initial spread


def act(theta, obs) -> np.ndarray:
    kp_xy, kd_xy, kp_z, kd_z, k_att, hover = theta
    v, q, e = obs[3:6], obs[6:10], obs[13:16]
    a = np.array([-kp_xy * e[0] - kd_xy * v[0], -kp_xy * e[1] - kd_xy * v[1], -kp_z * e[2] - kd_z * v[2]])
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    c, s = math.cos(yaw), math.sin(yaw)
    a_fwd, a_right = c * a[0] + s * a[1], -s * a[0] + c * a[1]  # the acceleration in the heading frame
    pitch_d, roll_d = -a_fwd / G, a_right / G  # nose down to go forward, right wing down to go right
    rates = np.array([k_att * (roll_d - roll), k_att * (pitch_d - pitch), -k_att * yaw]) / RATES_MAX_RAD_S
    thrust = hover * (1.0 - a[2] / G) / max(0.5, math.cos(roll) * math.cos(pitch))  # NED: a_z < 0 climbs
    return np.clip(np.concatenate(([2.0 * thrust - 1.0], rates)), -1.0, 1.0).astype(np.float32)


def score(env, theta, seeds) -> float:
    total = 0.0
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        done = False
        while not done:
            obs, r, term, trunc, _ = env.step(act(theta, obs))
            total += r
            done = term or trunc
    return total / len(seeds)


def search(iterations=6, population=12, elites=3, episodes=2, episode_s=2.0, seed=0, say=print):
    env = gymnasium.make("difftraj_sitl/Hover-v0", action="rates", episode_s=episode_s, disable_env_checker=True)
    rng = np.random.default_rng(seed)
    seeds = range(episodes)
    mean, std = START.copy(), SCALE.copy()
    start = score(env, mean, seeds)
    say(f"start: return {start:.1f} per episode, policy {np.round(mean, 3).tolist()}")
    for k in range(iterations):
        cands = mean + std * rng.standard_normal((population, len(mean)))
        cands[:, 4:] = np.abs(cands[:, 4:])  # attitude gain and hover thrust are positive
        scores = np.array([score(env, c, seeds) for c in cands])
        best = cands[np.argsort(scores)[-elites:]]
        mean, std = best.mean(axis=0), best.std(axis=0) + 0.05 * SCALE
        say(f"iteration {k + 1}: best {scores.max():.1f}, median {np.median(scores):.1f}")
    end = score(env, mean, seeds)
    say(f"end: return {end:.1f} per episode, policy {np.round(mean, 3).tolist()}")
    env.close()
    return start, end, mean


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=6)
    ap.add_argument("--population", type=int, default=12)
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--episode-s", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    start, end, _ = search(args.iterations, args.population, 3, args.episodes, args.episode_s, args.seed)
    print(f"{'IMPROVED' if end > start else 'NOT IMPROVED'}: {start:.1f} -> {end:.1f}")
    return 0 if end > start else 1


if __name__ == "__main__":
    sys.exit(main())
