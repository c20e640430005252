"""The recorder: a task wrapper that writes every finished episode to a dataset.

``EpisodeRecorder(task, writer)`` behaves like ``task`` (it implements the task contract by
delegation), so any runner, policy or environment can drive it; each step of each
environment is kept, and an episode is written (:class:`clothlab.data.DatasetWriter`) the
moment it ends. It works for any task and action size. A ``labeler`` policy labels the same
states with its own actions (DAgger-style data aggregation), and ``features`` derives per-step
features from the observation at record time (seed 002's fabric feature, say).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from clothlab.data.dataset import DatasetWriter
from clothlab.tasks.base import observation_row
from clothlab.tasks.rollout import stack_frames

Features = Callable[[Any, np.ndarray], dict[str, np.ndarray]]


class EpisodeRecorder:
    """Wraps a task and records its episodes.

    Args:
        task: The task (:mod:`clothlab.tasks.base`).
        writer: Where finished episodes go.
        labeler: Optional policy whose actions for the visited states are stored as
            ``label``.
        features: Optional ``features(observation, env_ids) -> {name: (len(env_ids), ...)}``
            computed before each step and stored as ``feature.<name>``.
        record_frames: Store ``task.frame_record()`` after every simulated frame.
        episode_meta: Added to every episode's metadata.
    """

    def __init__(
        self,
        task,
        writer: DatasetWriter,
        *,
        labeler=None,
        features: Features | None = None,
        record_frames: bool = True,
        episode_meta: dict | None = None,
    ) -> None:
        self.task, self.writer, self.labeler = task, writer, labeler
        self.features, self.record_frames = features, record_frames
        self.episode_meta = dict(episode_meta or {})
        self._steps: list[list[dict]] = [[] for _ in range(task.num_envs)]
        self._seeds = np.zeros(task.num_envs, dtype=np.int64)
        self.episodes_written = 0
        self.steps_written = 0

    def __getattr__(self, name: str):  # the task contract's other members, by delegation
        return getattr(self.task, name)

    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        self.task.reset(env_ids, seeds)
        if self.labeler is not None:
            self.labeler.reset(env_ids, seeds)
        for env, seed in zip(env_ids, seeds, strict=True):
            self._steps[int(env)] = []
            self._seeds[int(env)] = int(seed)

    def step(self, actions, active=None, on_frame=None):
        num_envs = self.task.num_envs
        mask = np.ones(num_envs, bool) if active is None else np.asarray(active, bool)
        ids = np.nonzero(mask)[0]
        observation = self.task.observation()
        labels = self.labeler.act(observation, ids) if self.labeler is not None else None
        features = self.features(observation, ids) if self.features is not None else {}
        frames: list[dict[str, np.ndarray]] = []

        def frame() -> None:
            if self.record_frames:
                frames.append(self.task.frame_record())
            if on_frame is not None:
                on_frame()

        out = self.task.step(actions, active=mask, on_frame=frame)
        executed = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        stacked = stack_frames(frames)
        for k, env in enumerate(ids):
            record = {
                "observation": observation_row(observation, env, copy=True),
                "action": executed[env],
                "reward": float(out.reward[env]),
                "info": {key: value[env] for key, value in out.info.items()},
                "features": {name: value[k] for name, value in features.items()},
                "frames": {name: value[:, env] for name, value in stacked.items()},
            }
            if labels is not None:
                record["label"] = np.clip(labels[k], -1.0, 1.0)
            self._steps[env].append(record)
            if out.done[env]:
                self._write(int(env))
        return out

    def _write(self, env: int) -> None:
        steps = self._steps[env]
        self._steps[env] = []
        arrays: dict[str, np.ndarray] = {}
        first = steps[0]["observation"]
        if isinstance(first, dict):
            for key in first:
                arrays[f"observation.{key}"] = np.stack([s["observation"][key] for s in steps])
        else:
            arrays["observation"] = np.stack([s["observation"] for s in steps])
        arrays["action"] = np.stack([s["action"] for s in steps]).astype(np.float32)
        if "label" in steps[0]:
            arrays["label"] = np.stack([s["label"] for s in steps]).astype(np.float32)
        arrays["reward"] = np.array([s["reward"] for s in steps], dtype=np.float32)
        for key, value in steps[0]["info"].items():
            if np.ndim(value) == 0 and np.asarray(value).dtype.kind in "biuf":
                arrays[f"info.{key}"] = np.array([s["info"][key] for s in steps])
        for key in steps[0]["features"]:
            arrays[f"feature.{key}"] = np.stack([s["features"][key] for s in steps])
        if steps[0]["frames"]:
            lengths = [len(next(iter(s["frames"].values()))) for s in steps]
            arrays["frame_offsets"] = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
            for key in steps[0]["frames"]:
                parts = [s["frames"][key] for s in steps]
                arrays[f"frames.{key}"] = np.concatenate(parts).astype(np.float32)
        self.writer.write_episode(arrays, {"seed": int(self._seeds[env]), **self.episode_meta})
        self.episodes_written += 1
        self.steps_written += len(steps)
