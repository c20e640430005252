"""Fling policies without torch: the deterministic PPO policy exported by ``clothlab train
fling`` (``PPO.export_policy``), run in numpy."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clothlab.policies.networks import StoredNetwork, forward

ASSETS = Path(__file__).resolve().parents[1] / "assets"


class FlingPolicy:
    """Maps Fling-v0 observations (B, 64) to actions (B, 55).

    Args:
        path: An exported policy (``fling_<regime>.npz``).
    """

    def __init__(self, path: Path | str) -> None:
        stored = StoredNetwork(
            path,
            "clothlab-ppo-policy-1",
            "fling policy",
            "clothlab train fling",
            extras=("mean_offset", "obs_mean", "obs_var"),
        )
        self.meta, self.layers = stored.meta, stored.layers
        self.offset = stored.extras["mean_offset"]
        self.obs_mean, self.obs_var = stored.extras["obs_mean"], stored.extras["obs_var"]
        self.input_dim = stored.input_dim
        self.normalize = bool(self.meta["config"]["normalize_observations"])

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        x = np.asarray(observation, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.input_dim:
            raise ValueError(f"observations must have shape (B, {self.input_dim}), got {x.shape}")
        if self.normalize:
            x = np.clip((x - self.obs_mean) / np.sqrt(self.obs_var + 1e-8), -10.0, 10.0)
        x = x.astype(np.float32).astype(np.float64)  # the network saw float32 inputs
        return np.clip(forward(x, self.layers, np.tanh) + self.offset, -1.0, 1.0)
