"""Gymnasium single and vector environments over a batched clothlab task.

A task (e.g. :class:`clothlab.tasks.flatten.FlattenTask`) simulates ``num_envs`` episodes on one
batched simulator. :class:`ClothEnv` is that task with one environment; :class:`ClothVectorEnv`
steps all its environments in one solver call per frame, with Gymnasium's next-step autoreset
(or none, for callers that reset environments themselves with ``options={"reset_mask": ...}``).
A reset with seed ``s`` always gives the same episode start, alone or in a batch.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

_STEP_KEYS = ("reward", "terminated", "truncated")


def _start_index(seed: int | None, rng: np.random.Generator) -> int:
    return int(seed) if seed is not None else int(rng.integers(2**31 - 1))


class ClothEnv(gym.Env):
    """One environment of a batched task."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, task_factory, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task = task_factory(1)
        self.render_mode = render_mode
        self.observation_space = self.task.observation_space
        self.action_space = self.task.action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = _start_index(seed, self.np_random)
        self.task.reset(np.array([0]), np.array([start]))
        info = {"coverage": float(self.task.coverage[0]), "start_index": start}
        return _first(self.task.observation()), info

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(1, -1)
        out = self.task.step(action)
        info = {k: _scalar(v[0]) for k, v in out.items() if k not in _STEP_KEYS}
        return (
            _first(self.task.observation()),
            float(out["reward"][0]),
            bool(out["terminated"][0]),
            bool(out["truncated"][0]),
            info,
        )

    def render(self):
        if self.render_mode == "rgb_array":
            return _images(self.task)[0]
        return None


class ClothVectorEnv(VectorEnv):
    """``num_envs`` environments of a batched task, stepped together."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 4,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        task_factory,
        num_envs: int,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
    ) -> None:
        self.task = task_factory(num_envs)
        self.num_envs = int(num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            raise ValueError("ClothVectorEnv supports NEXT_STEP and DISABLED autoreset")
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = render_mode
        self.single_observation_space = self.task.observation_space
        self.single_action_space = self.task.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Resets all environments, or those in ``options["reset_mask"]``.

        Args:
            seed: One seed (environment ``i`` gets ``seed + i``) or one per environment.
            options: ``{"reset_mask": bool array}`` to reset only some environments.
        """
        mask = np.ones(self.num_envs, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},)")
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            self._rng = np.random.default_rng(int(seed))
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"give one seed or {self.num_envs} seeds, got {len(seeds)}")
        ids = np.nonzero(mask)[0]
        starts = np.array([_start_index(seeds[i], self._rng) for i in ids], dtype=np.int64)
        self.task.reset(ids, starts)
        self._needs_reset[ids] = False
        info = {"coverage": self.task.coverage.copy()}
        return self.task.observation(), info

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64)
        resetting = self._needs_reset.copy()
        out = self.task.step(actions.reshape(self.num_envs, -1), active=~resetting)
        if np.any(resetting):  # next-step autoreset: these envs ignore the action and restart
            ids = np.nonzero(resetting)[0]
            starts = np.array([_start_index(None, self._rng) for _ in ids], dtype=np.int64)
            self.task.reset(ids, starts)
            for key, values in self.task.episode_info().items():
                out[key][ids] = values[ids]
        done = out["terminated"] | out["truncated"]
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._needs_reset = done & ~resetting
        info: dict[str, Any] = {k: v for k, v in out.items() if k not in _STEP_KEYS}
        return (
            self.task.observation(),
            out["reward"].astype(np.float64),
            out["terminated"],
            out["truncated"],
            info,
        )

    def render(self):
        if self.render_mode == "rgb_array":
            return _images(self.task)
        return None


def _images(task) -> np.ndarray:
    """RGB images of all environments: the task's ``render()`` or its ``rgb`` observation."""
    return task.render() if hasattr(task, "render") else task.observation()["rgb"]


def _first(obs):
    """The first environment's observation (dict or array observations)."""
    return {k: v[0] for k, v in obs.items()} if isinstance(obs, dict) else obs[0]


def _scalar(value):
    return value.item() if isinstance(value, np.ndarray | np.generic) else value
