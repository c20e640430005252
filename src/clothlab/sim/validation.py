"""Argument checks shared by the public API: clear ``ValueError``s before any kernel runs."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def check_array(name: str, value, shape: tuple[int | None, ...]) -> np.ndarray:
    """Returns ``value`` as a finite float64 array of ``shape`` (``None`` matches any size).

    Raises:
        ValueError: Naming ``name`` if the shape is wrong or a value is NaN or infinite.
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from error
    if array.ndim != len(shape) or any(
        want is not None and have != want for have, want in zip(array.shape, shape, strict=True)
    ):
        expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {expected}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return array


def broadcast_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """Like :func:`check_array`, but a value that broadcasts to ``shape`` is accepted."""
    try:
        array = np.broadcast_to(np.asarray(value, dtype=np.float64), shape)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"{name} must broadcast to shape {shape}, got {np.shape(value)}"
        ) from error
    return check_array(name, array, shape).copy()


def as_env_ids(env_ids: Sequence[int] | np.ndarray | None, num_envs: int) -> np.ndarray:
    """Environment indices as an int array, all environments for ``None``."""
    if env_ids is None:
        return np.arange(num_envs)
    ids = np.atleast_1d(np.asarray(env_ids))
    if ids.dtype == bool:
        if ids.shape != (num_envs,):
            raise ValueError(f"env_ids mask must have shape ({num_envs},), got {ids.shape}")
        return np.nonzero(ids)[0]
    if not np.issubdtype(ids.dtype, np.integer) or ids.ndim != 1:
        raise ValueError(f"env_ids must be integers, got {env_ids!r}")
    if np.any((ids < 0) | (ids >= num_envs)):
        raise ValueError(f"env_ids must lie in [0, {num_envs}), got {ids.tolist()}")
    return ids


def as_gripper_mask(grippers, num_envs: int, num_grippers: int) -> np.ndarray:
    """A boolean mask (num_envs, num_grippers) from an index, indices, a mask or ``None``."""
    if grippers is None:
        return np.ones((num_envs, num_grippers), dtype=bool)
    selection = np.asarray(grippers)
    if selection.dtype == bool:
        if selection.shape != (num_envs, num_grippers):
            raise ValueError(
                f"grippers mask must have shape ({num_envs}, {num_grippers}), got {selection.shape}"
            )
        return selection
    indices = np.atleast_1d(selection)
    if not np.issubdtype(indices.dtype, np.integer):
        raise ValueError(f"grippers must be gripper indices or a boolean mask, got {grippers!r}")
    if np.any((indices < 0) | (indices >= num_grippers)):
        raise ValueError(
            f"gripper index out of range: got {indices.tolist()}, have {num_grippers} grippers"
        )
    mask = np.zeros((num_envs, num_grippers), dtype=bool)
    mask[:, indices] = True
    return mask
