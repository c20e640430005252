"""The generic Gymnasium single and vector environments over any clothlab task.

Both are registered for every id with the task named in their keyword arguments
(``task="clothlab.tasks.flatten:FlattenTask"``); the other keyword arguments are the fields of
the task's config dataclass. :class:`ClothEnv` is a task with one environment;
:class:`ClothVectorEnv` steps all its environments in one solver call per frame, with
Gymnasium's next-step autoreset (or none, for callers that reset environments themselves with
``options={"reset_mask": ...}``). A reset with seed ``s`` gives the same episode, alone or in
a batch.
"""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from clothlab.tasks.base import (
    MAX_SEED,
    Task,
    check_actions,
    check_seed,
    info_value,
    observation_row,
)


def task_class(task: str | type) -> type:
    """The task class named by ``"module:Class"`` (or the class itself), imported lazily."""
    if isinstance(task, str):
        module_name, _, attribute = task.partition(":")
        try:
            cls = getattr(importlib.import_module(module_name), attribute)
        except (ImportError, AttributeError) as error:
            raise ValueError(f"cannot import task {task!r}: {error}") from error
    else:
        cls = task
    if not (isinstance(cls, type) and hasattr(cls, "Config") and hasattr(cls, "name")):
        raise ValueError(f"{task!r} is not a clothlab task (it needs `name` and `Config`)")
    return cls


def build_task(task: str | type, num_envs: int, config: dict[str, Any]) -> Task:
    """The task ``task`` with ``num_envs`` environments; ``config`` holds its config fields."""
    cls = task_class(task)
    return cls(cls.Config(**config), num_envs)


def _draw_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(MAX_SEED + 1))


class ClothEnv(gym.Env):
    """One environment of a batched task.

    Args:
        task: The task class or ``"module:Class"``.
        render_mode: ``None`` or ``"rgb_array"``.
        **config: Fields of the task's config dataclass.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, task: str | type, render_mode: str | None = None, **config) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task = build_task(task, 1, config)
        self.render_mode = render_mode
        self.observation_space = self.task.observation_space
        self.action_space = self.task.action_space
        self._needs_reset = True

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            seed = check_seed(seed)
        super().reset(seed=seed)
        start = seed if seed is not None else _draw_seed(self.np_random)
        self.task.reset(np.array([0]), np.array([start]))
        self._needs_reset = False
        info = {k: info_value(v[0]) for k, v in self.task.episode_info().items()}
        return observation_row(self.task.observation(), 0), info

    def step(self, action):
        if self._needs_reset:
            raise ResetNeeded("call reset() before step()")
        shape = self.action_space.shape
        action = check_actions(action, shape)
        out = self.task.step(action[None])
        info = {k: info_value(v[0]) for k, v in out.info.items()}
        return (
            observation_row(self.task.observation(), 0),
            float(out.reward[0]),
            bool(out.terminated[0]),
            bool(out.truncated[0]),
            info,
        )

    def render(self):
        if self.render_mode == "rgb_array":
            return self.task.render()[0]
        return None


class ClothVectorEnv(VectorEnv):
    """``num_envs`` environments of a batched task, stepped together.

    Args:
        num_envs: Number of environments.
        task: The task class or ``"module:Class"``.
        autoreset_mode: ``NextStep`` (Gymnasium's default) or ``Disabled``.
        render_mode: ``None`` or ``"rgb_array"``.
        **config: Fields of the task's config dataclass.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 4,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        task: str | type = "",
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **config,
    ) -> None:
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            raise ValueError("ClothVectorEnv supports NEXT_STEP and DISABLED autoreset")
        self.task = build_task(task, int(num_envs), config)
        self.num_envs = int(num_envs)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = render_mode
        self.single_observation_space = self.task.observation_space
        self.single_action_space = self.task.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._started = np.zeros(self.num_envs, dtype=bool)
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Resets all environments, or those in ``options["reset_mask"]``.

        Args:
            seed: One seed (environment ``i`` gets ``seed + i``), one per environment, or one
                per environment being reset (with ``reset_mask``).
            options: ``{"reset_mask": bool array}`` to reset only some environments.
        """
        mask = np.ones(self.num_envs, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},)")
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            first = check_seed(seed)
            self._rng = np.random.default_rng(first)
            seeds = [check_seed(first + i) for i in range(self.num_envs)]
        elif isinstance(seed, list | tuple | np.ndarray):
            given = [check_seed(s) for s in seed]
            count = int(mask.sum())
            if len(given) == self.num_envs:
                seeds = given
            elif len(given) == count:  # one seed per environment being reset
                seeds = [None] * self.num_envs
                for env, value in zip(np.nonzero(mask)[0], given, strict=True):
                    seeds[env] = value
            else:
                raise ValueError(
                    f"give one seed, {self.num_envs} seeds or one per reset environment "
                    f"({count}), got {len(given)}"
                )
        else:
            seeds = [check_seed(seed)]  # raises: not an integer
        ids = np.nonzero(mask)[0]
        starts = [seeds[i] if seeds[i] is not None else _draw_seed(self._rng) for i in ids]
        self.task.reset(ids, np.array(starts, dtype=np.int64))
        self._needs_reset[ids] = False
        self._started[ids] = True
        return self.task.observation(), self.task.episode_info()

    def step(self, actions):
        if not np.all(self._started):
            raise ResetNeeded("call reset() for every environment before step()")
        actions = check_actions(actions, (self.num_envs, *self.single_action_space.shape))
        resetting = self._needs_reset.copy()
        out = self.task.step(actions, active=~resetting)
        info: dict[str, Any] = dict(out.info)
        if np.any(resetting):  # next-step autoreset: these envs ignore the action and restart
            ids = np.nonzero(resetting)[0]
            starts = np.array([_draw_seed(self._rng) for _ in ids], dtype=np.int64)
            self.task.reset(ids, starts)
            for key, values in self.task.episode_info().items():
                if key in info:
                    info[key][ids] = values[ids]
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._needs_reset = out.done & ~resetting
        return (
            self.task.observation(),
            out.reward.astype(np.float64),
            out.terminated,
            out.truncated,
            info,
        )

    def render(self):
        if self.render_mode == "rgb_array":
            return self.task.render()
        return None
