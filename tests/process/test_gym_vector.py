"""The Gymnasium environment across processes (gymnasium.vector.AsyncVectorEnv, one worker
process per environment): the same episodes as in this process for the same seeds."""

import gymnasium
import numpy as np

import gcs_tools.gym_env  # noqa: F401  (registers the ids)


def make():
    return gymnasium.make("difftraj_sitl/Track-v0", action="setpoint", episode_s=0.2, disable_env_checker=True)


def run(envs):
    obs, _ = envs.reset(seed=[3, 4])
    rows = [obs]
    for k in range(5):
        obs, r, term, trunc, _ = envs.step(np.full((2, 4), 0.1 * k, np.float32))
        rows.append(obs)
    envs.close()
    return np.stack(rows)


def test_async_vector_env_matches_the_sync_one():
    across = run(gymnasium.vector.AsyncVectorEnv([make, make]))
    here = run(gymnasium.vector.SyncVectorEnv([make, make]))
    assert across.shape == (6, 2, 16) and np.array_equal(across, here)
    assert not np.array_equal(across[:, 0], across[:, 1])
