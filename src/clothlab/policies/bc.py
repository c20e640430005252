"""The learned unfolding policy of seed ``002_6fc9697f4ebe333d.txt`` and its ablations.

From the RGB-D observation the policy detects the colour-marked corner and edge regions
(``clothlab.perception``), feeds the fabric feature to the mixture density network and takes
the mean of the most probable Gaussian as pick and place (``sample=True`` draws from the
mixture instead). If the cloth did not change since its last action in an environment (a
missed pick), it tries the next most probable mode. The pick is snapped to the nearest cloth
pixel of the segmentation mask (a gripper cannot pick air). The carry motion is a property of
the environment (``FlattenConfig.motion``), named by each policy class:

- ``bc``: M = 7 Gaussians, demonstrated (task-weighted DMP) motion: the seed's method;
- ``bc-single``: one Gaussian (the seed's Ours\\mdn), demonstrated motion;
- ``bc-straight``: M = 7, straight grasp-move-place (the seed's Ours\\dmp).

The network runs in numpy from the ``.npz`` weights, so no torch is needed at inference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clothlab import numerics
from clothlab.perception import fabric_features, relative_to_edge
from clothlab.policies.flatten import FlattenPolicy
from clothlab.policies.networks import StoredNetwork, forward

ASSETS = Path(__file__).resolve().parents[1] / "assets"


class MDNWeights:
    """A trained MDN loaded from ``.npz`` for numpy inference.

    Args:
        path: The weight file (``clothlab train bc`` writes them).
    """

    def __init__(self, path: Path | str) -> None:
        def check(meta: dict, layers, extras) -> None:
            model = meta["model"]
            if layers[0][0].shape[1] != int(model["input_dim"]) or layers[-1][0].shape[0] != (
                int(model["num_components"]) * 6
            ):
                raise ValueError("layer shapes do not match the stored model settings")

        stored = StoredNetwork(
            path, "clothlab-mdn-1", "MDN weight file", "clothlab train bc", check=check
        )
        self.path, self.meta, self.layers = stored.path, stored.meta, stored.layers
        self.num_components = int(self.meta["model"]["num_components"])
        self.input_dim = int(self.meta["model"]["input_dim"])

    def mixture(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mixture weights (B, M), means (B, M, 4) and standard deviations (B, M)."""
        x = np.asarray(features, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != self.input_dim:
            raise ValueError(f"features must have shape (B, {self.input_dim}), got {x.shape}")
        centre = np.zeros((len(x), 2), dtype=np.float32)
        if self.meta["model"].get("relative", False):
            x, centre = relative_to_edge(x)
        x = forward(x, self.layers, lambda h: np.maximum(h, 0.0))
        m = self.num_components
        logits = x[:, :m] - x[:, :m].max(axis=1, keepdims=True)
        weights = numerics.exp(logits)  # not np.exp: the same weights on every CPU
        alpha = (weights / weights.sum(axis=1, keepdims=True)).astype(np.float32)
        mu = x[:, m : 5 * m].reshape(-1, m, 4) + np.tile(centre, 2)[:, None, :]
        sigma = numerics.exp(np.clip(x[:, 5 * m :], -6.0, 1.0)).astype(np.float32)
        return alpha, mu, sigma


class BCPolicy(FlattenPolicy):
    """MDN behaviour cloning from the fabric feature (see the module docstring)."""

    name = "bc"
    motion = "demonstrated"
    num_components = 7
    sample = False

    def __init__(self, context, num_envs: int, weights: Path | str | None = None) -> None:
        super().__init__(context, num_envs)
        cloth = context.cloth or "pentagon-0.35"
        self.weights = MDNWeights(weights or ASSETS / f"bc_{cloth}_m{self.num_components}.npz")
        self.num_corners = len(context.corner_indices)
        if self.weights.input_dim != 3 * (self.num_corners + 1):
            raise ValueError(
                f"{self.weights.path} expects {self.weights.input_dim} features but this cloth "
                f"has {self.num_corners} corners; train weights for it with `clothlab train bc "
                f"--cloth {cloth}`"
            )
        self._last = [None] * self.num_envs
        self._attempt = np.zeros(self.num_envs, dtype=np.int64)

    def reset(self, env_ids, seeds) -> None:
        super().reset(env_ids, seeds)
        for env in env_ids:
            self._last[int(env)] = None
            self._attempt[int(env)] = 0

    def act_one(self, env, observation):
        features = fabric_features(
            observation["rgb"][None],
            observation["depth"][None],
            self.context.camera.plane_depth(float(self.context.table_heights[env])),
            self.num_corners,
        )
        alpha, mu, sigma = (a[0] for a in self.weights.mixture(features))
        mask = observation["mask"].astype(bool)
        last = self._last[env]
        unchanged = last is not None and np.array_equal(last, mask)
        self._attempt[env] = self._attempt[env] + 1 if unchanged else 0
        self._last[env] = mask.copy()
        if self.sample:
            rng = self.rng(env)
            k = int(rng.choice(len(alpha), p=alpha))
            action = mu[k] + sigma[k] * rng.normal(size=4)
        else:
            order = np.argsort(-alpha, kind="stable")
            action = mu[order[self._attempt[env] % len(order)]]
        action = np.clip(action, -1.0, 1.0)
        action[:2] = _snap_to_mask(action[:2], mask)
        return action


class BCSinglePolicy(BCPolicy):
    name = "bc-single"
    num_components = 1


class BCStraightPolicy(BCPolicy):
    name = "bc-straight"
    motion = "straight"


def _snap_to_mask(pick: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Moves a normalized pixel onto the nearest cloth pixel of ``mask`` (if any)."""
    if not mask.any():
        return pick
    size = mask.shape[0]
    pixel = (pick + 1.0) * 0.5 * (size - 1)
    u, v = np.clip(np.rint(pixel).astype(int), 0, size - 1)
    if mask[v, u]:
        return pick
    rows, cols = np.nonzero(mask)
    k = int(np.argmin((rows - v) ** 2 + (cols - u) ** 2))
    return np.array([cols[k], rows[k]], dtype=float) / (size - 1) * 2.0 - 1.0
