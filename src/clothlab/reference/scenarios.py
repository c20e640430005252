"""Scenarios shared by benchmarks and tests, defined once so both engines run the same one."""

from __future__ import annotations

import numpy as np


def tilted_drop(
    rest_positions: np.ndarray, angle_deg: float = 40.0, height: float = 0.6
) -> np.ndarray:
    """A flat cloth rotated about the x axis by ``angle_deg`` with its centre at ``height``.

    Args:
        rest_positions: Flat rest shape [m], shape (P, 2).
        angle_deg: Tilt [deg].
        height: Height of the centre [m].

    Returns:
        Positions [m], shape (P, 3).
    """
    angle = np.deg2rad(angle_deg)
    u, v = rest_positions[:, 0], rest_positions[:, 1]
    return np.stack([u, v * np.cos(angle), v * np.sin(angle) + height], axis=1)


def edge_strain(positions: np.ndarray, edges: np.ndarray, rest_lengths: np.ndarray) -> float:
    """Largest relative stretch of ``edges`` [-] (0 if none is stretched)."""
    lengths = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
    return float(max(0.0, np.max(lengths / rest_lengths - 1.0)))
