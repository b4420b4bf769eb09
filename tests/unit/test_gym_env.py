"""The Gymnasium environment (gcs_tools/gym_env): Gymnasium's own checker, determinism for a
seed, termination and truncation, the EKF observation, any scenario file, the sync vector form.
Short episodes (simulated time), no sockets."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gcs_tools.gym_env  # noqa: F401  (registers the ids)


def make(env_id="difftraj_sitl/Hover-v0", **kw):
    return gymnasium.make(env_id, disable_env_checker=True, **kw)


@pytest.mark.parametrize("action", ["setpoint", "rates", "motors"])
@pytest.mark.parametrize("env_id", ["difftraj_sitl/Hover-v0", "difftraj_sitl/Track-v0"])
def test_gymnasium_check_env_passes(env_id, action):
    env = gymnasium.make(env_id, action=action, episode_s=0.3).unwrapped
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == (4,) and env.observation_space.shape == (16,)


def rollout(env, seed, n=25):
    obs, info = env.reset(seed=seed)
    rows = [obs]
    for k in range(n):
        a = np.array([0.1 * np.sin(0.3 * k), 0.0, -0.05, 0.0], np.float32)
        obs, r, term, trunc, _ = env.step(a)
        rows.append(np.append(obs, r))
    return info["randomized"], np.concatenate(rows)


def test_a_seed_gives_the_same_episode_whatever_ran_before():
    first = make(action="setpoint")
    values, a = rollout(first, 5)
    other = make(action="setpoint")
    rollout(other, 9)  # another episode first: nothing of it may leak into the next
    values_b, b = rollout(other, 5)
    assert values == values_b and np.array_equal(a, b)
    values_c, c = rollout(other, 6)
    assert values_c != values and not np.array_equal(a, c)  # reset re-randomises


def test_truncated_on_time_and_terminated_when_it_falls():
    env = make(action="setpoint", episode_s=0.5)
    env.reset(seed=1)
    steps, done = 0, (False, False)
    while not any(done):
        _, r, *done, info = env.step(np.zeros(4, np.float32))
        steps += 1
    assert done == [False, True] and steps == 25 and info["t_s"] == pytest.approx(0.5)  # 50 Hz steps
    env = make(action="motors", episode_s=5.0)
    env.reset(seed=1)
    for _ in range(250):
        _, r, term, trunc, info = env.step(-np.ones(4, np.float32))  # rotors at their minimum: it falls
        if term or trunc:
            break
    assert term and not trunc and info["terminated_because"] in ("left the 5 m box", "below the ground plane")
    assert r < -5.0 and info["t_s"] < 2.0


def test_the_ekf_observation_is_the_estimate_not_the_truth():
    env = make(action="setpoint", estimator="ekf", episode_s=1.0)
    obs, _ = env.reset(seed=2)
    for _ in range(25):
        obs, *_ = env.step(np.zeros(4, np.float32))
    truth = env.unwrapped.truth.position_ned_m
    assert env.unwrapped.ap.estimating
    assert not np.allclose(obs[:3], truth, atol=1e-4) and np.allclose(obs[:3], truth, atol=0.5)


def test_any_scenario_file_is_a_tracking_task():
    env = make(task="figure8", action="setpoint", episode_s=0.2)
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.scenario.trajectory.type == "figure8"
    obs, r, *_ = env.step(np.zeros(4, np.float32))
    assert np.isfinite(obs).all() and np.isfinite(r)


def test_sync_vector_env_steps_two_and_resets_them_on_their_own():
    envs = gymnasium.vector.SyncVectorEnv([lambda: make(action="rates", episode_s=0.2) for _ in range(2)])
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, 16) and not np.array_equal(obs[0], obs[1])
    hover = np.tile(np.array([0.2, 0, 0, 0], np.float32), (2, 1))
    for _ in range(10):  # 0.2 s at 50 Hz
        obs, r, term, trunc, _ = envs.step(hover)
    assert r.shape == (2,) and trunc.all() and not term.any() and np.isfinite(obs).all()
    obs, r, term, trunc, _ = envs.step(hover)  # Gymnasium's next-step autoreset: a new episode each
    assert not (term.any() or trunc.any()) and (r == 0).all()
    envs.close()


def test_a_bad_randomisation_is_refused_naming_the_key():
    from simulator.scenario import ScenarioError

    env = make(randomize={"environment.wind_ned[0]": {"uniform": [500.0, 600.0]}})
    with pytest.raises(ScenarioError, match=r"gym-hover \(randomised\): environment.wind_ned"):
        env.reset(seed=0)
