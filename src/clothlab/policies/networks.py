"""Small fully connected networks stored as ``.npz`` arrays, run in numpy (no torch).

Both learned policies (``bc``, the MDN; ``fling``, the PPO actor) save ``layer{i}_weight`` /
``layer{i}_bias`` in torch's layout, extra arrays, and a JSON ``meta`` entry naming the format.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

Layers = list[tuple[np.ndarray, np.ndarray]]


class StoredNetwork:
    """The contents of a stored network file.

    Args:
        path: The file.
        file_format: The ``meta["format"]`` it must have.
        what: What the file is, for errors (e.g. ``"MDN weight file"``).
        command: The command that (re-)creates it, for errors.
        extras: Names of further arrays to load.
        check: Optional validation ``check(meta, layers)`` that raises on a mismatch.
    """

    def __init__(
        self,
        path: Path | str,
        file_format: str,
        what: str,
        command: str,
        extras: tuple[str, ...] = (),
        check: Callable[[dict, Layers], None] | None = None,
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"no {what} at {self.path}; create it with `{command}`")
        try:
            with np.load(self.path, allow_pickle=False) as data:
                self.meta = json.loads(str(data["meta"]))
                count = sum(1 for k in data.files if k.endswith("_weight"))
                self.layers: Layers = [
                    (np.array(data[f"layer{i}_weight"]), np.array(data[f"layer{i}_bias"]))
                    for i in range(count)
                ]
                self.extras = {name: np.array(data[name]) for name in extras}
            if self.meta.get("format") != file_format or not self.layers:
                raise ValueError("unknown format")
            if check is not None:
                check(self.meta, self.layers)
        except Exception as error:  # zip, key, JSON and shape errors all mean "not valid"
            raise ValueError(
                f"{self.path} is not a valid clothlab {what} ({error}); re-create it with "
                f"`{command}`"
            ) from error

    @property
    def input_dim(self) -> int:
        return int(self.layers[0][0].shape[1])


def forward(x: np.ndarray, layers: Layers, activation: Callable[[np.ndarray], np.ndarray]):
    """The network's output: ``activation`` after every layer but the last."""
    for i, (weight, bias) in enumerate(layers):
        x = x @ weight.T + bias
        if i < len(layers) - 1:
            x = activation(x)
    return x
