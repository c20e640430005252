"""The policy interface and what a policy may know about the scene."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from clothlab.render import Camera


@dataclass(frozen=True, eq=False)
class SceneContext:
    """What scripted policies may use besides the observation.

    Attributes:
        camera: The top-down camera that made the images.
        rest_positions: Flat rest shape per environment [m], shape (E, P, 2).
        corner_indices: Particles at the cloth's corners, shape (K,).
        table_heights: Table height per environment [m], shape (E,).
        thickness: Cloth thickness per environment [m], shape (E,).
        cloth: Registered name of the cloth (learned policies pick their weights by it).
    """

    camera: Camera
    rest_positions: np.ndarray
    corner_indices: np.ndarray
    table_heights: np.ndarray
    thickness: np.ndarray
    cloth: str | None = None

    def pixels_to_action(self, pixels: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) to the [-1, 1] action convention."""
        return np.asarray(pixels, dtype=float) / (self.camera.width - 1) * 2.0 - 1.0

    def keep_in_view(self, shape_xy: np.ndarray, margin: float = 0.04) -> np.ndarray:
        """Shifts a planar shape [m], shape (P, 2), so that it lies inside the camera's view of
        the table with ``margin`` [m] to spare (when it fits)."""
        corners = self.camera.deproject(
            np.array([[0.0, 0.0], [self.camera.width - 1.0, self.camera.height - 1.0]]),
            np.full(2, self.camera.position[2] - float(self.table_heights.mean())),
        )[:, :2]
        low = corners.min(axis=0) + margin
        high = corners.max(axis=0) - margin
        shift = np.maximum(low - shape_xy.min(axis=0), 0.0) + np.minimum(
            high - shape_xy.max(axis=0), 0.0
        )
        return shape_xy + shift

    def world_to_pixels(self, points: np.ndarray) -> np.ndarray:
        pixels, _ = self.camera.project(points)
        return pixels


class Policy(ABC):
    """Maps a batch of observations to a batch of actions.

    Each environment has its own random generator, reset with the episode seed, so an
    episode's actions do not depend on the other environments of the batch.
    """

    name = "policy"
    needs_state = False
    motion = "straight"  # the carry motion the policy is evaluated with (FlattenConfig.motion)

    def __init__(self, context: SceneContext) -> None:
        self.context = context
        self._rngs = [np.random.default_rng(0) for _ in range(len(context.table_heights))]

    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        for env, seed in zip(env_ids, seeds, strict=True):
            self._rngs[int(env)] = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))

    def act(self, observation: dict[str, np.ndarray], env_ids: np.ndarray) -> np.ndarray:
        """Actions for environments ``env_ids`` (rows of the batched observation), shape
        (len(env_ids), action_dim)."""
        return np.stack(
            [self.act_one(int(e), {k: v[e] for k, v in observation.items()}) for e in env_ids]
        )

    @abstractmethod
    def act_one(self, env: int, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The action of environment ``env`` given its own observation."""

    def rng(self, env: int) -> np.random.Generator:
        return self._rngs[env]
