"""Fling policies without torch: the deterministic PPO policy exported by ``clothlab train
fling`` (``PPO.export_policy``), run in numpy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).resolve().parents[1] / "assets"


class FlingPolicy:
    """Maps Fling-v0 observations (B, 64) to actions (B, 55).

    Args:
        path: An exported policy (``fling_<regime>.npz``).
    """

    def __init__(self, path: Path | str) -> None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"no fling policy at {path}; train one with `clothlab train fling`"
            )
        try:
            with np.load(path, allow_pickle=False) as data:
                self.meta = json.loads(str(data["meta"]))
                count = sum(1 for k in data.files if k.endswith("_weight"))
                self.layers = [
                    (np.array(data[f"layer{i}_weight"]), np.array(data[f"layer{i}_bias"]))
                    for i in range(count)
                ]
                self.offset = np.array(data["mean_offset"])
                self.obs_mean, self.obs_var = np.array(data["obs_mean"]), np.array(data["obs_var"])
            if self.meta.get("format") != "clothlab-ppo-policy-1" or not self.layers:
                raise ValueError("unknown format")
        except Exception as error:
            raise ValueError(
                f"{path} is not a valid clothlab fling policy ({error}); re-create it with "
                "`clothlab train fling`"
            ) from error
        self.normalize = bool(self.meta["config"]["normalize_observations"])

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        x = np.asarray(observation, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.layers[0][0].shape[1]:
            raise ValueError(
                f"observations must have shape (B, {self.layers[0][0].shape[1]}), got {x.shape}"
            )
        if self.normalize:
            x = np.clip((x - self.obs_mean) / np.sqrt(self.obs_var + 1e-8), -10.0, 10.0)
        x = x.astype(np.float32).astype(np.float64)  # the network saw float32 inputs
        for i, (weight, bias) in enumerate(self.layers):
            x = x @ weight.T + bias
            if i < len(self.layers) - 1:
                x = np.tanh(x)
        return np.clip(x + self.offset, -1.0, 1.0)
