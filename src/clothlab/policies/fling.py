"""Fling policies: the shipped PPO policies (numpy, no torch), a checkpoint of ``clothlab train
fling`` (torch), and the baselines every fling benchmark reports next to them.

- ``full``, ``static-start``, ``single-length``: the deterministic PPO policies of seed
  ``000_d62a6d0bedc103ee.txt``'s three training regimes exported by ``clothlab train fling``
  (``PPO.export_policy``), run in numpy;
- ``demonstrated``: the scripted fling the PPO policies start from (one fixed action);
- ``zero``: the all-zero action (DMP parameters at the centre of their ranges);
- ``random``: uniform random actions in [-1, 1]^55;
- ``checkpoint``: any ``clothlab train fling`` checkpoint (``weights=`` the ``.pt``; needs
  the ``[learn]`` extra; ``clothlab.learning.train_fling.CheckpointPolicy``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clothlab.policies.base import Policy
from clothlab.policies.networks import StoredNetwork, forward
from clothlab.tasks.fling import REGIMES
from clothlab.tasks.fling_action import ACTION_DIM, demonstrated_action

ASSETS = Path(__file__).resolve().parents[1] / "assets"


class FlingNetwork:
    """The exported deterministic PPO policy: observations (B, 64) -> actions (B, 55).

    Args:
        path: An exported policy (``fling_<regime>.npz``).
    """

    def __init__(self, path: Path | str) -> None:
        def check(meta: dict, layers, extras: dict) -> None:
            inputs, outputs = layers[0][0].shape[1], layers[-1][0].shape[0]
            expected = {"mean_offset": outputs, "obs_mean": inputs, "obs_var": inputs}
            for name, size in expected.items():
                if extras[name].shape != (size,):
                    raise ValueError(f"{name} has shape {extras[name].shape}, expected ({size},)")
            if np.any(extras["obs_var"] < 0):
                raise ValueError("obs_var holds negative variances")
            if "normalize_observations" not in meta.get("config", {}):
                raise ValueError("meta lacks config.normalize_observations")

        stored = StoredNetwork(
            path,
            "clothlab-ppo-policy-1",
            "fling policy",
            "clothlab train fling",
            extras=("mean_offset", "obs_mean", "obs_var"),
            check=check,
        )
        self.path, self.meta, self.layers = stored.path, stored.meta, stored.layers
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


class FlingPPOPolicy(Policy):
    """A shipped PPO policy of one regime (``weights=`` another exported ``.npz``)."""

    name = "full"

    def __init__(self, context, num_envs: int, weights: Path | str | None = None) -> None:
        super().__init__(context, num_envs)
        self.network = FlingNetwork(weights or ASSETS / f"fling_{self.name}.npz")

    @classmethod
    def env_settings(cls) -> dict:
        # Evaluation cloths always span the full size range; only probing is the policy's.
        return {"probing": REGIMES[cls.name].get("probing", True)}

    def act(self, observation, env_ids):
        return self.network(np.asarray(observation)[np.asarray(env_ids)])


class FlingStaticStartPolicy(FlingPPOPolicy):
    name = "static-start"


class FlingSingleLengthPolicy(FlingPPOPolicy):
    name = "single-length"


class FixedActionPolicy(Policy):
    """The same action in every environment."""

    name = "demonstrated"

    def fixed_action(self) -> np.ndarray:
        return demonstrated_action()

    def act(self, observation, env_ids):
        return np.tile(self.fixed_action(), (len(env_ids), 1))


class ZeroActionPolicy(FixedActionPolicy):
    name = "zero"

    def fixed_action(self) -> np.ndarray:
        return np.zeros(ACTION_DIM)


class RandomFlingPolicy(Policy):
    """Uniform random actions, from each environment's own generator."""

    name = "random"

    def act(self, observation, env_ids):
        return np.stack([self.rng(int(e)).uniform(-1.0, 1.0, ACTION_DIM) for e in env_ids])
