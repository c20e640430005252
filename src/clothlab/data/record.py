"""``clothlab record``: record flattening demonstrations into a dataset.

The demonstrator (``policies.DemonstratorPolicy``) acts on marked fabric (seed 002's
colour-marked corners and edges); every step stores the RGB-D observation, the fabric feature
detected from it, the pick and place pixels, the coverage before and after and the gripper's
path. With ``--labeler demonstrator`` another policy acts (e.g. ``bc``) while the
demonstrator labels the states it visits (DAgger-style data aggregation).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.data.dataset import DatasetWriter
from clothlab.perception import fabric_features
from clothlab.serialization import jsonable


@dataclass
class RecordConfig:
    """Record flattening episodes (observations, features, pick/place labels, gripper paths)."""

    out: Path = Path("data/pentagon-demos")
    """Dataset directory (created; appending needs the same settings)."""
    policy: str = "demonstrator"
    """The policy that acts."""
    weights: Path | None = None
    """Weights of a learned actor (default: the shipped ones)."""
    labeler: str | None = None
    """A policy that labels the visited states instead of the actor (DAgger); default: the
    actor's own actions are the labels."""
    cloth: str = "pentagon-0.35"
    """Registered cloth."""
    init: str = "wrapped"
    """Start kind."""
    episodes: int = 60
    """Episodes to record; the seed recorded ~300 states (about 60 episodes of 5 steps)."""
    start_seed: int = 1
    """Seed of the start set (the benchmark uses set 0, so recordings are held out from it)."""
    first_episode: int = 0
    """Seed of the first episode (start ``first_episode`` of the set)."""
    num_envs: int = 8
    """Episodes simulated at once."""
    color: str | None = "white"
    """Fabric colour (white, purple, yellow)."""
    progress: bool = True
    """Show a progress bar."""


class _LabelingPolicy:
    """Acts with one policy and remembers another's actions as labels."""

    def __init__(self, actor, labeler) -> None:
        self.actor, self.labeler = actor, labeler
        self.labels: dict[int, np.ndarray] = {}

    def reset(self, env_ids, seeds) -> None:
        self.actor.reset(env_ids, seeds)
        self.labeler.reset(env_ids, seeds)

    def act(self, observation, env_ids):
        labels = self.labeler.act(observation, env_ids)
        for env, label in zip(env_ids, labels, strict=True):
            self.labels[int(env)] = np.clip(label, -1.0, 1.0)
        return self.actor.act(observation, env_ids)


def record(config: RecordConfig) -> dict:
    """Records ``config.episodes`` episodes; returns a summary (states, mean coverage)."""
    from clothlab.policies import POLICIES, make_policy
    from clothlab.tasks.episodes import run_episodes
    from clothlab.tasks.flatten import FlattenConfig, FlattenTask

    for name in filter(None, (config.policy, config.labeler)):
        if name not in POLICIES:
            raise ValueError(f"unknown policy {name!r}; choose one of {sorted(POLICIES)}")
    actor_type = POLICIES[config.policy]
    env_config = FlattenConfig(
        cloth=config.cloth,
        init=config.init,
        obs_mode="rgbd+state",
        markers=True,
        color=config.color,
        motion=getattr(actor_type, "motion", "straight"),
        start_seed=config.start_seed,
        start_pool=config.first_episode + config.episodes,
    )
    task = FlattenTask(env_config, min(config.num_envs, config.episodes))
    task.starts()
    context = task.policy_context()
    actor = make_policy(
        config.policy, context, **({"weights": config.weights} if config.weights else {})
    )
    policy = actor
    if config.labeler is not None:
        policy = _LabelingPolicy(actor, make_policy(config.labeler, context))
    num_corners = len(task.mesh.corner_indices)
    table_depth = task.camera.plane_depth(float(task.sim.table_heights[0]))
    writer = DatasetWriter(
        config.out,
        {
            "cloth": config.cloth,
            "init": config.init,
            "num_corners": num_corners,
            "image_size": env_config.image_size,
            "camera": {"extent": task.camera_extent, "resolution": env_config.image_size},
            "feature_dim": 3 * (num_corners + 1),
        },
    )
    pending: dict[int, list[dict]] = {}
    states = 0

    def on_step(step) -> None:
        nonlocal states
        obs = step.observation
        label = policy.labels[step.env] if config.labeler is not None else step.action
        pending.setdefault(step.episode, []).append(
            {
                "rgb": obs["rgb"],
                "depth": obs["depth"],
                "features": fabric_features(
                    obs["rgb"][None], obs["depth"][None], table_depth, num_corners
                )[0],
                "pick": label[:2],
                "place": label[2:],
                "coverage_before": step.coverage_before,
                "coverage_after": step.coverage_after,
                "grasped": step.grasped,
                "path": step.gripper_path,
            }
        )
        if step.done:
            steps = pending.pop(step.episode)
            seed = config.first_episode + step.episode
            writer.write_episode(
                steps,
                {
                    "seed": seed,
                    "start_seed": config.start_seed,
                    "policy": config.policy,
                    "labeler": config.labeler,
                    "config": jsonable(asdict(config)),
                },
            )
            states += len(steps)

    seeds = list(range(config.first_episode, config.first_episode + config.episodes))
    results, _, wall = run_episodes(
        task,
        policy,
        seeds,
        label=f"recording {config.policy}",
        progress=config.progress,
        on_step=on_step,
    )
    return {
        "episodes": len(results),
        "states": states,
        "coverage_mean": float(np.mean([r["coverage"] for r in results])),
        "wall_seconds": wall,
        "out": str(config.out),
    }
