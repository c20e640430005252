"""Contract tests over every registered environment (Gymnasium's env checker and more)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import clothlab
from clothlab.tasks.registry import ENVS

IDS = sorted(ENVS)


def _make(env_id: str, **extra):
    return clothlab.make(env_id, **{**ENVS[env_id].smoke_kwargs, **extra})


def _view(obs) -> np.ndarray:
    """What the tests compare: the RGB image of dict observations, else the whole vector."""
    return obs["rgb"] if isinstance(obs, dict) else obs


def _actions(env_id: str, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    size = ENV_ACTION_DIMS[env_id]
    return rng.uniform(-1, 1, shape + (size,)).astype(np.float32)


ENV_ACTION_DIMS = {env_id: int(_make(env_id).action_space.shape[0]) for env_id in IDS}


@pytest.mark.parametrize("env_id", IDS)
def test_env_checker_passes_with_warnings_as_errors(env_id):
    env = _make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
        # gymnasium.make wraps the env in the passive checker; run it too
        env.reset(seed=0)
        env.step(env.action_space.sample())


@pytest.mark.parametrize("env_id", IDS)
def test_observations_stay_inside_their_space(env_id):
    env = _make(env_id, **ENVS[env_id].full_observation_kwargs)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    assert np.isfinite(reward) and any(key.startswith("reward/") for key in info)


def _rollout(env_id: str, seed: int, steps: int) -> list:
    env = _make(env_id)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    trace = [_view(obs).copy()]
    episode = seed
    for _ in range(steps):
        action = _actions(env_id, rng, ())
        obs, reward, terminated, truncated, info = env.step(action)
        trace.append((_view(obs).copy(), reward, info["coverage"]))
        if terminated or truncated:
            episode += 1
            obs, _ = env.reset(seed=episode)
    return trace


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_50_step_rollout_is_identical_twice(env_id):
    steps = 50 if ENV_ACTION_DIMS[env_id] == 4 else 6  # a fling episode is one long step
    first = _rollout(env_id, 3, steps)
    second = _rollout(env_id, 3, steps)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        if isinstance(a, tuple):
            assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
        else:
            assert np.array_equal(a, b)


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_equals_single_envs_for_the_same_seeds(env_id):
    kwargs = ENVS[env_id].smoke_kwargs
    vector = clothlab.make_vec(env_id, 3, **kwargs)
    assert isinstance(vector, gym.vector.VectorEnv)
    obs, _ = vector.reset(seed=5)
    actions = _actions(env_id, np.random.default_rng(0), (2, 3))
    vector_trace = [_view(obs).copy()]
    rewards = []
    for action in actions:
        obs, reward, *_ = vector.step(action)
        vector_trace.append(_view(obs).copy())
        rewards.append(reward.copy())
    for i in range(3):
        single = _make(env_id)
        obs, _ = single.reset(seed=5 + i)
        assert np.array_equal(_view(obs), vector_trace[0][i])
        obs, reward, terminated, truncated, _ = single.step(actions[0][i])
        assert np.array_equal(_view(obs), vector_trace[1][i])
        assert reward == rewards[0][i]
        if not (terminated or truncated):  # both continue the same episode
            obs, reward, *_ = single.step(actions[1][i])
            assert np.array_equal(_view(obs), vector_trace[2][i])
            assert reward == rewards[1][i]


def test_next_step_autoreset_restarts_finished_envs():
    vector = clothlab.make_vec(
        "clothlab/Flatten-v0", 2, **{**ENVS["clothlab/Flatten-v0"].smoke_kwargs, "max_actions": 1}
    )
    vector.reset(seed=0)
    _, _, terminated, truncated, _ = vector.step(np.zeros((2, 4), np.float32))
    assert np.all(terminated | truncated)
    _, reward, terminated, truncated, info = vector.step(np.zeros((2, 4), np.float32))
    assert np.all(reward == 0) and not np.any(terminated | truncated)
    assert np.all(info["actions"] == 0)


def test_bad_actions_raise_and_out_of_range_actions_are_clipped():
    env = _make("clothlab/Flatten-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.unwrapped.step(np.array([np.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match="shape"):
        env.unwrapped.step(np.zeros(3))
    clipped = _make("clothlab/Flatten-v0")
    clipped.reset(seed=0)
    a = env.unwrapped.step(np.array([0.3, 5.0, -7.0, 0.2]))
    b = clipped.unwrapped.step(np.array([0.3, 1.0, -1.0, 0.2]))
    assert np.array_equal(a[0]["rgb"], b[0]["rgb"]) and a[1] == b[1]


def test_a_pick_that_misses_the_cloth_is_reported():
    env = _make("clothlab/Flatten-v0")
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.array([-0.98, -0.98, 0.9, 0.9]))
    assert info["grasp_success"] is False and info["grasped_particles"] == 0
    assert abs(reward) < 0.02


def test_unknown_ids_and_bad_configs_raise():
    with pytest.raises(ValueError, match="unknown clothlab environment"):
        clothlab.make("clothlab/Iron-v0")
    with pytest.raises(ValueError, match="init"):
        _make("clothlab/Flatten-v0", init="ironed")
    with pytest.raises(ValueError, match="unknown cloth"):
        _make("clothlab/Flatten-v0", cloth="sock")
