"""Contract tests over every registered environment: they assume nothing task-specific."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env

import clothlab
from clothlab.tasks.base import MAX_SEED, Task
from clothlab.tasks.registry import ENV_CLASS, ENVS

IDS = sorted(ENVS)


def _make(env_id: str, **extra):
    return clothlab.make(env_id, **{**ENVS[env_id].smoke_kwargs, **extra})


def _view(obs) -> np.ndarray:
    """What the tests compare: every entry of dict observations, else the array."""
    if isinstance(obs, dict):
        return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in obs.values()])
    return np.asarray(obs, dtype=np.float64)


def _actions(space: gym.spaces.Box, rng: np.random.Generator, shape=()) -> np.ndarray:
    return rng.uniform(-1, 1, shape + space.shape).astype(np.float32)


@pytest.mark.parametrize("env_id", IDS)
def test_registered_with_the_generic_env_and_a_task_of_the_contract(env_id):
    spec = gym.spec(env_id)
    assert spec.entry_point == ENV_CLASS and spec.kwargs["task"] == ENVS[env_id].task
    env = _make(env_id)
    assert isinstance(env.unwrapped.task, Task)
    assert isinstance(env.action_space, gym.spaces.Box)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)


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
def test_observations_stay_inside_their_space_and_rewards_are_named_terms(env_id):
    env = _make(env_id, **ENVS[env_id].full_observation_kwargs)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    assert np.isfinite(reward) and np.all(np.isfinite(_view(obs)))
    assert any(key.startswith("reward/") for key in info)


def _rollout(env_id: str, seed: int, steps: int) -> list:
    env = _make(env_id)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    trace = [_view(obs)]
    episode = seed
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(_actions(env.action_space, rng))
        terms = {k: v for k, v in info.items() if k.startswith("reward/")}
        trace.append((_view(obs), reward, terms))
        if terminated or truncated:
            episode += 1
            obs, _ = env.reset(seed=episode)
            trace.append(_view(obs))
    return trace


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_rollout_is_identical_twice(env_id):
    first = _rollout(env_id, 3, 12)
    second = _rollout(env_id, 3, 12)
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
    actions = _actions(vector.single_action_space, np.random.default_rng(0), (2, 3))
    vector_obs = [obs]
    rewards = []
    for action in actions:
        obs, reward, *_ = vector.step(action)
        vector_obs.append(obs)
        rewards.append(reward.copy())

    def row(obs, i):
        return _view({k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i])

    for i in range(3):
        single = _make(env_id)
        obs, _ = single.reset(seed=5 + i)
        assert np.array_equal(_view(obs), row(vector_obs[0], i))
        obs, reward, terminated, truncated, _ = single.step(actions[0][i])
        assert np.array_equal(_view(obs), row(vector_obs[1], i))
        assert reward == rewards[0][i]
        if not (terminated or truncated):  # both continue the same episode
            obs, reward, *_ = single.step(actions[1][i])
            assert np.array_equal(_view(obs), row(vector_obs[2], i))
            assert reward == rewards[1][i]


@pytest.mark.parametrize("env_id", IDS)
def test_next_step_autoreset_ignores_the_action_of_finished_envs(env_id):
    vector = clothlab.make_vec(env_id, 2, **ENVS[env_id].smoke_kwargs)
    vector.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(40):  # until some environment finishes
        _, _, terminated, truncated, _ = vector.step(
            _actions(vector.single_action_space, rng, (2,))
        )
        if np.any(terminated | truncated):
            break
    done = terminated | truncated
    assert np.any(done), "no episode ended within 40 steps of the smoke settings"
    _, reward, terminated, truncated, _ = vector.step(
        _actions(vector.single_action_space, rng, (2,))
    )
    assert np.all(reward[done] == 0) and not np.any((terminated | truncated)[done])


@pytest.mark.parametrize("env_id", IDS)
def test_step_before_reset_raises_reset_needed(env_id):
    with pytest.raises(ResetNeeded):
        clothlab.make_vec(env_id, 2, **ENVS[env_id].smoke_kwargs).step(
            np.zeros((2, *_make(env_id).action_space.shape), np.float32)
        )
    with pytest.raises(ResetNeeded):
        _make(env_id).unwrapped.step(_make(env_id).action_space.sample())


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions_raise_and_out_of_range_actions_are_clipped(env_id):
    env = _make(env_id)
    env.reset(seed=0)
    space = env.action_space
    dim = space.shape[0]
    bad = [
        np.full(space.shape, np.nan),  # NaN
        np.zeros(dim - 1),  # too short
        np.zeros((1, dim)),  # a batch of one is not reshaped
        np.zeros(space.shape, complex),
        np.array(["0.1"] * dim),
        None,
    ]
    for action in bad:
        with pytest.raises(ValueError, match="actions"):
            env.unwrapped.step(action)
    vector = clothlab.make_vec(env_id, 2, **ENVS[env_id].smoke_kwargs)
    vector.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        vector.step(np.zeros(2 * dim))  # no silent reshape of (2 dim,) into (2, dim)
    rng = np.random.default_rng(2)
    action = rng.uniform(-1, 1, space.shape)
    wild = action.copy()
    wild[: dim // 2] *= 7.0  # beyond [-1, 1] on these entries
    clipped = _make(env_id)
    clipped.reset(seed=0)
    a = env.unwrapped.step(wild)
    b = clipped.unwrapped.step(np.clip(wild, -1, 1))
    assert np.array_equal(_view(a[0]), _view(b[0])) and a[1] == b[1]


@pytest.mark.parametrize("env_id", IDS)
def test_seeds_out_of_range_raise_the_same_error_in_single_and_vector_envs(env_id):
    single = _make(env_id)
    vector = clothlab.make_vec(env_id, 2, **ENVS[env_id].smoke_kwargs)
    for seed in (-1, MAX_SEED + 1, 1.5):
        with pytest.raises(ValueError, match=r"seed must be an integer in \[0, "):
            single.reset(seed=seed)
        with pytest.raises(ValueError, match=r"seed must be an integer in \[0, "):
            vector.reset(seed=seed)
    with pytest.raises(ValueError, match=r"seed must be an integer in \[0, "):
        vector.reset(seed=MAX_SEED)  # the second environment would get MAX_SEED + 1


def test_flatten_reports_the_start_it_used():
    env = _make("clothlab/Flatten-v0")  # smoke settings: a pool of 3 starts
    _, info = env.reset(seed=7)
    assert info["start_index"] == 7 % 3
    vector = clothlab.make_vec("clothlab/Flatten-v0", 2, **ENVS["clothlab/Flatten-v0"].smoke_kwargs)
    _, info = vector.reset(seed=[4, 5])
    assert info["start_index"].tolist() == [1, 2]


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
    with pytest.raises(TypeError, match="colour"):
        _make("clothlab/Flatten-v0", colour="red")  # not a config field


@pytest.mark.parametrize("env_id", IDS)
def test_partial_reset_takes_one_seed_per_reset_environment(env_id):
    vector = clothlab.make_vec(env_id, 3, autoreset_mode="Disabled", **ENVS[env_id].smoke_kwargs)
    vector.reset(seed=[10, 11, 12])
    full, _ = vector.reset(seed=[10, 21, 12])
    vector.reset(seed=[10, 11, 12])
    partial, _ = vector.reset(seed=[21], options={"reset_mask": np.array([False, True, False])})
    view = (lambda o: o["rgb"]) if isinstance(full, dict) else (lambda o: o)
    np.testing.assert_array_equal(view(partial), view(full))
    with pytest.raises(ValueError, match="one per reset environment"):
        vector.reset(seed=[1, 2], options={"reset_mask": np.array([True, False, False])})
