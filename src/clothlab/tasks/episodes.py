"""Running seeded flattening episodes of a policy on a batched task (bench and recorder)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from clothlab.progress import progress_bar

#: A step counts as a wrong strategy step (seed 002, Table I) when it loses this much coverage.
WRONG_STEP_LOSS = 0.02


@dataclass
class StepRecord:
    """One pick-and-place of one episode, handed to ``on_step`` callbacks.

    Attributes:
        env: The environment (batch slot) that ran the step.
        episode: Index of the episode in the run.
        observation: The observation the action was chosen from (one environment's).
        action: The normalized pick-and-place action, shape (4,).
        gripper_path: Gripper positions of every simulated frame of the step [m], shape (F, 3).
        coverage_before: Coverage before the step.
        coverage_after: Coverage after it.
        grasped: Particles the gripper held.
        done: Whether the episode ended with this step.
    """

    env: int
    episode: int
    observation: dict[str, np.ndarray]
    action: np.ndarray
    gripper_path: np.ndarray
    coverage_before: float
    coverage_after: float
    grasped: int
    done: bool


def run_episodes(
    task,
    policy,
    seeds: list[int],
    *,
    label: str = "episodes",
    progress: bool = True,
    on_step: Callable[[StepRecord], None] | None = None,
) -> tuple[list[dict], int, float]:
    """Runs one episode per seed, ``task.num_envs`` at a time, each with ``reset(seed)``.

    Args:
        task: A ``FlattenTask``.
        policy: The acting policy.
        seeds: Episode seeds (the start index and the policy's random generator).
        label: Progress bar text.
        progress: Show a progress bar.
        on_step: Called after every step of every episode (e.g. a recorder).

    Returns:
        Per-episode results, the number of environment steps and the wall time [s].
    """
    num_envs = task.num_envs
    slot_episode = np.full(num_envs, -1)
    wrong = np.zeros(num_envs, dtype=np.int64)
    results: list[dict | None] = [None] * len(seeds)
    next_episode = 0

    def start(slot: int) -> None:
        nonlocal next_episode
        slot_episode[slot] = next_episode
        wrong[slot] = 0
        task.reset(np.array([slot]), np.array([seeds[next_episode]]))
        policy.reset(np.array([slot]), np.array([seeds[next_episode]]))
        next_episode += 1

    for slot in range(min(num_envs, len(seeds))):
        start(slot)
    steps = 0
    frames: list[np.ndarray] = []

    def record_frame() -> None:
        frames.append(task.sim.gripper_positions[:, 0].copy())

    wall = time.perf_counter()
    with progress_bar(progress, label, len(seeds)) as advance:
        while np.any(slot_episode >= 0):
            active = slot_episode >= 0
            ids = np.nonzero(active)[0]
            observation = task.observation()
            before = task.coverage.copy()
            actions = np.zeros((num_envs, 4))
            actions[ids] = policy.act(observation, ids)
            frames.clear()
            out = task.step(actions, active=active, on_frame=record_frame if on_step else None)
            steps += len(ids)
            lost = before - out["coverage"] > WRONG_STEP_LOSS
            wrong += active & (lost | (out["grasped_particles"] == 0))
            done = active & (out["terminated"] | out["truncated"])
            if on_step is not None:
                path = np.stack(frames) if frames else np.zeros((0, num_envs, 3))
                for slot in ids:
                    on_step(
                        StepRecord(
                            env=int(slot),
                            episode=int(slot_episode[slot]),
                            observation={k: v[slot] for k, v in observation.items()},
                            action=np.clip(actions[slot], -1, 1),
                            gripper_path=path[:, slot],
                            coverage_before=float(before[slot]),
                            coverage_after=float(out["coverage"][slot]),
                            grasped=int(out["grasped_particles"][slot]),
                            done=bool(done[slot]),
                        )
                    )
            for slot in np.nonzero(done)[0]:
                episode = int(slot_episode[slot])
                results[episode] = {
                    "seed": seeds[episode],
                    "initial_coverage": float(out["initial_coverage"][slot]),
                    "coverage": float(out["coverage"][slot]),
                    "actions": int(out["actions"][slot]),
                    "success": bool(out["coverage"][slot] > task.config.success_coverage),
                    "wrong_steps": int(wrong[slot]),
                    "diverged": bool(out["diverged"][slot]),
                }
                slot_episode[slot] = -1
                advance(1)
                if next_episode < len(seeds):
                    start(int(slot))
    return results, steps, time.perf_counter() - wall
