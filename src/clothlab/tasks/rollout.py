"""Running seeded episodes of a policy on any batched task (benchmarks, recording, demos).

:func:`run_episodes` plays one episode per seed, ``task.num_envs`` at a time: a finished
environment starts the next seed (all environments that finished in a step are reset in one
call, so a task whose reset simulates, like the fling's probing, stays batched). Because an
episode depends only on its seed, the results do not depend on ``num_envs``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from clothlab.progress import progress_bar
from clothlab.tasks.base import Task, info_value, observation_row


@dataclass
class Transition:
    """One step of one episode, handed to ``on_step`` callbacks.

    Attributes:
        env: The environment (batch slot) that ran the step.
        episode: Index of the episode in the run (the position of its seed).
        seed: The episode's seed.
        step: Index of the step in the episode.
        observation: The observation the action was chosen from (this environment's).
        action: The action as the task executed it (clipped to [-1, 1]), shape (action_dim,).
        reward: The step's reward.
        terminated: Whether the task ended the episode.
        truncated: Whether a time limit ended it.
        info: The step's info entries of this environment.
        frames: What ``task.frame_record()`` returned after each simulated frame of the step,
            stacked, e.g. ``{"gripper": (F, 3)}``; empty unless asked for.
    """

    env: int
    episode: int
    seed: int
    step: int
    observation: Any
    action: np.ndarray
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]
    frames: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


@dataclass
class RolloutResult:
    """What :func:`run_episodes` measured.

    Attributes:
        episodes: Per episode, in seed order: ``seed``, ``return``, ``steps``, ``terminated``,
            ``truncated`` and the scalar info entries of its last step.
        env_steps: Environment steps taken in all.
        wall_seconds: Wall time of the episodes [s] (without building the task).
    """

    episodes: list[dict]
    env_steps: int
    wall_seconds: float


def run_episodes(
    task: Task,
    policy,
    seeds: list[int],
    *,
    label: str = "episodes",
    progress: bool = True,
    on_step: Callable[[Transition], None] | None = None,
    record_frames: bool = False,
) -> RolloutResult:
    """Runs one episode per seed, ``task.num_envs`` at a time, each from ``reset(seed)``.

    Args:
        task: Any task (:mod:`clothlab.tasks.base`).
        policy: A policy (``reset(env_ids, seeds)``, ``act(observation, env_ids)``).
        seeds: Episode seeds (the task's start and the policy's random generator).
        label: Progress bar text.
        progress: Show a progress bar.
        on_step: Called after every step of every episode, in environment order.
        record_frames: Collect ``task.frame_record()`` after every simulated frame into
            :attr:`Transition.frames`.

    Returns:
        The per-episode results, the step count and the wall time.
    """
    num_envs = task.num_envs
    action_shape = task.action_space.shape
    slot_episode = np.full(num_envs, -1)
    slot_step = np.zeros(num_envs, dtype=np.int64)
    returns = np.zeros(num_envs)
    results: list[dict | None] = [None] * len(seeds)
    next_episode = 0

    def start(slots: np.ndarray) -> None:
        nonlocal next_episode
        slots = slots[: max(0, len(seeds) - next_episode)]
        if not len(slots):
            return
        episodes = np.arange(next_episode, next_episode + len(slots))
        next_episode += len(slots)
        episode_seeds = np.array([seeds[e] for e in episodes], dtype=np.int64)
        slot_episode[slots], slot_step[slots], returns[slots] = episodes, 0, 0.0
        task.reset(slots, episode_seeds)
        policy.reset(slots, episode_seeds)

    start(np.arange(num_envs))
    steps = 0
    frames: list[dict[str, np.ndarray]] = []

    def collect_frame() -> None:
        frames.append(task.frame_record())

    wall = time.perf_counter()
    with progress_bar(progress, label, len(seeds)) as advance:
        while np.any(slot_episode >= 0):
            active = slot_episode >= 0
            ids = np.nonzero(active)[0]
            observation = task.observation()
            actions = np.zeros((num_envs, *action_shape))
            actions[ids] = policy.act(observation, ids)
            frames.clear()
            out = task.step(
                actions, active=active, on_frame=collect_frame if record_frames else None
            )
            steps += len(ids)
            returns[ids] += out.reward[ids]
            if on_step is not None:
                stacked = {
                    k: np.stack([f[k] for f in frames]) for k in (frames[0] if frames else {})
                }
                for slot in ids:
                    on_step(
                        Transition(
                            env=int(slot),
                            episode=int(slot_episode[slot]),
                            seed=int(seeds[slot_episode[slot]]),
                            step=int(slot_step[slot]),
                            observation=observation_row(observation, slot),
                            action=np.clip(actions[slot], -1.0, 1.0),
                            reward=float(out.reward[slot]),
                            terminated=bool(out.terminated[slot]),
                            truncated=bool(out.truncated[slot]),
                            info={k: info_value(v[slot]) for k, v in out.info.items()},
                            frames={k: v[:, slot] for k, v in stacked.items()},
                        )
                    )
            slot_step[ids] += 1
            finished = np.nonzero(active & out.done)[0]
            for slot in finished:
                episode = int(slot_episode[slot])
                results[episode] = {
                    "seed": int(seeds[episode]),
                    "return": float(returns[slot]),
                    "steps": int(slot_step[slot]),
                    "terminated": bool(out.terminated[slot]),
                    "truncated": bool(out.truncated[slot]),
                    **{k: info_value(v[slot]) for k, v in out.info.items()},
                }
                slot_episode[slot] = -1
            advance(len(finished))
            start(finished)
    return RolloutResult(results, steps, time.perf_counter() - wall)


def stack_frames(frames: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Per-frame records stacked along a leading frame axis."""
    return {k: np.stack([f[k] for f in frames]) for k in (frames[0] if frames else {})}
