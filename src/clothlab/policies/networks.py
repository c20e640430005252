"""Small fully connected networks stored as ``.npz`` arrays, run in numpy (no torch).

Both learned policies (``bc``, the MDN; ``fling``, the PPO actor) save ``layer{i}_weight`` /
``layer{i}_bias`` in torch's layout, extra arrays, and a JSON ``meta`` entry naming the format.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from clothlab import numerics

Layers = list[tuple[np.ndarray, np.ndarray]]


class StoredNetwork:
    """The contents of a stored network file.

    Args:
        path: The file.
        file_format: The ``meta["format"]`` it must have.
        what: What the file is, for errors (e.g. ``"MDN weight file"``).
        command: The command that (re-)creates it, for errors.
        extras: Names of further arrays to load.
        check: Optional validation ``check(meta, layers, extras)`` that raises on a mismatch.

    Raises:
        FileNotFoundError: If there is no file at ``path``.
        ValueError: Naming the file, if it is not a valid file of this format: unreadable,
            another format, layer shapes that do not chain, NaN or infinite values, or a
            failed ``check``.
    """

    def __init__(
        self,
        path: Path | str,
        file_format: str,
        what: str,
        command: str,
        extras: tuple[str, ...] = (),
        check: Callable[[dict, Layers, dict], None] | None = None,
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
                raise ValueError(f"format {self.meta.get('format')!r}, expected {file_format!r}")
            _check_layers(self.layers)
            for name, array in self.extras.items():
                if not np.all(np.isfinite(array)):
                    raise ValueError(f"{name} holds NaN or infinite values")
            if check is not None:
                check(self.meta, self.layers, self.extras)
        except Exception as error:  # zip, key, JSON and shape errors all mean "not valid"
            raise ValueError(
                f"{self.path} is not a valid clothlab {what} ({error}); re-create it with "
                f"`{command}`"
            ) from error

    @property
    def input_dim(self) -> int:
        return int(self.layers[0][0].shape[1])


def _check_layers(layers: Layers) -> None:
    """Raises ``ValueError`` unless the layers chain and hold finite numbers."""
    for i, (weight, bias) in enumerate(layers):
        if weight.ndim != 2 or bias.shape != (weight.shape[0],):
            raise ValueError(f"layer {i}: weight {weight.shape} and bias {bias.shape} do not match")
        if i and weight.shape[1] != layers[i - 1][0].shape[0]:
            raise ValueError(
                f"layer {i} takes {weight.shape[1]} inputs but layer {i - 1} gives "
                f"{layers[i - 1][0].shape[0]}"
            )
        if not (np.all(np.isfinite(weight)) and np.all(np.isfinite(bias))):
            raise ValueError(f"layer {i} holds NaN or infinite weights")


def forward(x: np.ndarray, layers: Layers, activation: Callable[[np.ndarray], np.ndarray]):
    """The network's output: ``activation`` after every layer but the last, in float64.

    Each layer is :func:`clothlab.numerics.linear`, not a BLAS matmul: the same observation
    must give the same action on every CPU, or benchmark episodes diverge.
    """
    for i, (weight, bias) in enumerate(layers):
        x = numerics.linear(x, weight, bias)
        if i < len(layers) - 1:
            x = activation(x)
    return x
