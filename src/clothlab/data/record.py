"""``clothlab record``: record flattening demonstrations into a dataset.

The demonstrator (``policies.flatten.DemonstratorPolicy``) acts on marked fabric (seed 002's
colour-marked corners and edges); every step stores the RGB-D observation (and the particle
state), the fabric feature detected from it (``feature.fabric``), the action (pick and place
pixels), the reward and info terms (coverage, grasped particles) and the gripper's path
(``frames.gripper``). With ``--labeler demonstrator`` another policy acts (e.g. ``bc``) while
the demonstrator labels the states it visits (``label``; DAgger-style data aggregation).

Recording is the generic :class:`clothlab.data.recorder.EpisodeRecorder` around the task,
driven by the generic episode runner; this module only chooses the settings.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.checks import CommandConfig, require_flag
from clothlab.serialization import jsonable


@dataclass
class RecordConfig(CommandConfig):
    """Record flattening episodes (observations, features, actions, labels, gripper paths).
    Image datasets: `clothlab record unfold-air --help`, `clothlab record keypoints --help`."""

    out: Path = Path("data/pentagon-demos")
    """Dataset directory (created; adding to it needs the same settings and --resume)."""
    policy: str = "demonstrator"
    """The policy that acts (a flatten policy: demonstrator, oracle, bc, ...)."""
    weights: Path | None = None
    """Weights of a learned actor (default: the shipped ones)."""
    labeler: str | None = None
    """A policy that labels the visited states instead of the actor (DAgger; or motion-demo:
    grab-drop DMP motions for the image-to-motion network); default: the actor's own actions
    are the labels."""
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
    """Episodes simulated at once; a killed recording loses at most this many episodes."""
    color: str | None = "white"
    """Fabric colour (white, purple, yellow)."""
    resume: bool = False
    """Continue a recording in --out: record only the seeds it does not hold yet."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        require_flag("episodes", self.episodes >= 1, "must be >= 1", self.episodes)
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_flag("first-episode", self.first_episode >= 0, "must be >= 0", self.first_episode)
        require_flag("start-seed", self.start_seed >= 0, "must be >= 0", self.start_seed)


def _labeler_class(name: str):
    """A flatten policy, or a ``FlattenMotion-v0`` one (``motion-demo`` labels the visited
    states with grab-drop DMP motions, the image-to-motion network's targets)."""
    from clothlab.policies import POLICIES, policy_class

    return policy_class("flatten-motion" if name in POLICIES["flatten-motion"] else "flatten", name)


def _file_sha256(path: Path | None) -> str | None:
    return None if path is None else hashlib.sha256(Path(path).read_bytes()).hexdigest()


def record(config: RecordConfig) -> dict:
    """Records the episodes of ``config``; returns a summary (states, mean coverage).

    Every setting that changes the data (environment config, policy, labeler, weights) is
    checked against an existing dataset before anything is simulated.
    """
    from clothlab.data.dataset import DatasetWriter
    from clothlab.data.recorder import EpisodeRecorder
    from clothlab.perception import fabric_features
    from clothlab.policies import make_policy, policy_class
    from clothlab.tasks.flatten import FlattenConfig, FlattenTask
    from clothlab.tasks.rollout import run_episodes

    actor_type = policy_class("flatten", config.policy)
    labeler_type = _labeler_class(config.labeler) if config.labeler is not None else None
    if config.weights is not None and not Path(config.weights).is_file():
        raise FileNotFoundError(f"--weights {config.weights} does not exist")
    env_config = FlattenConfig(
        cloth=config.cloth,
        init=config.init,
        obs_mode="rgbd+state",
        markers=True,
        color=config.color,
        motion=actor_type.motion,
        start_seed=config.start_seed,
        start_pool=None,
    )
    writer = DatasetWriter(
        config.out,
        {
            "task": "flatten",
            "env": jsonable(asdict(env_config)),
            "policy": config.policy,
            "weights_sha256": _file_sha256(config.weights),
            "labeler": config.labeler,
            "features": ["fabric"],
        },
        resume=config.resume,
    )
    wanted = range(config.first_episode, config.first_episode + config.episodes)
    done = writer.recorded_seeds() if config.resume else set()
    seeds = [s for s in wanted if s not in done]
    if not seeds:
        return {
            "episodes": 0,
            "states": 0,
            "coverage_mean": float("nan"),
            "wall_seconds": 0.0,
            "out": str(config.out),
            "skipped": len(done),
        }
    task = FlattenTask(env_config, min(config.num_envs, len(seeds)))
    num_corners = len(task.mesh.corner_indices)
    table_depth = task.camera.plane_depth(float(task.sim.table_heights[0]))

    def features(observation, env_ids) -> dict[str, np.ndarray]:
        rgb, depth = observation["rgb"][env_ids], observation["depth"][env_ids]
        return {"fabric": fabric_features(rgb, depth, table_depth, num_corners)}

    weights = {"weights": config.weights} if config.weights else {}
    actor = make_policy(task, config.policy, **weights)
    labeler = None
    if labeler_type is not None:
        labeler = labeler_type(task.policy_context(), task.num_envs)
    recorder = EpisodeRecorder(
        task,
        writer,
        labeler=labeler,
        features=features,
        episode_meta={"policy": config.policy, "labeler": config.labeler},
    )
    task.prepare_starts(seeds)
    result = run_episodes(
        recorder, actor, seeds, label=f"recording {config.policy}", progress=config.progress
    )
    return {
        "episodes": len(result.episodes),
        "states": recorder.steps_written,
        "coverage_mean": float(np.mean([r["coverage"] for r in result.episodes])),
        "wall_seconds": result.wall_seconds,
        "out": str(config.out),
        "skipped": len(done),
    }
