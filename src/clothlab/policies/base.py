"""The policy interface shared by every task's policies."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from clothlab.tasks.base import observation_row

#: Salt of each environment's random generator (seeded with the episode seed).
POLICY_SEED_SALT = 7


class Policy(ABC):
    """Maps a batch of observations to a batch of actions.

    Each environment has its own random generator, reset with the episode seed, so an
    episode's actions do not depend on the other environments of the batch.

    Args:
        context: What the task lets policies know besides the observation
            (``task.policy_context()``; ``None`` for most tasks).
        num_envs: Number of environments the policy acts in.
    """

    name: ClassVar[str] = "policy"

    def __init__(self, context: Any, num_envs: int) -> None:
        self.context = context
        self.num_envs = int(num_envs)
        self._rngs = [np.random.default_rng(0) for _ in range(self.num_envs)]

    @classmethod
    def env_settings(cls) -> dict[str, Any]:
        """Settings of the task's config the policy needs (e.g. a state observation)."""
        return {}

    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        """Called when the episodes of ``env_ids`` start from ``seeds``."""
        for env, seed in zip(env_ids, seeds, strict=True):
            sequence = np.random.SeedSequence([int(seed), POLICY_SEED_SALT])
            self._rngs[int(env)] = np.random.default_rng(sequence)

    @abstractmethod
    def act(self, observation: Any, env_ids: np.ndarray) -> np.ndarray:
        """Actions for environments ``env_ids`` (rows of the batched observation), shape
        (len(env_ids), action_dim)."""

    def rng(self, env: int) -> np.random.Generator:
        """The random generator of environment ``env``."""
        return self._rngs[env]


class PerEnvPolicy(Policy):
    """A policy that decides for one environment at a time (``act_one``)."""

    def act(self, observation: Any, env_ids: np.ndarray) -> np.ndarray:
        return np.stack(
            [self.act_one(int(e), observation_row(observation, int(e))) for e in env_ids]
        )

    @abstractmethod
    def act_one(self, env: int, observation: Any) -> np.ndarray:
        """The action of environment ``env`` given its own observation."""
