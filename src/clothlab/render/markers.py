"""Colour markers painted on a cloth's corners and outline, as the fabric of seed
``002_6fc9697f4ebe333d.txt`` (III.E) was marked so that its corners and edges can be found by
colour.

Each corner gets its own saturated hue (so a detector also knows *which* corner it sees) and
the outline a near-black band; both sides of the cloth carry the marks. The hues avoid those
of the fabric colours in ``FABRIC_COLORS``.
"""

from __future__ import annotations

import numpy as np

from clothlab.cloth.mesh import ClothMesh

#: Marker colour of corner k (linear RGB), and the hue [deg] the detector looks for.
CORNER_MARKERS: tuple[tuple[float, float, float], ...] = (
    (0.92, 0.06, 0.06),  # red, 0 deg
    (0.06, 0.78, 0.12),  # green, 124 deg
    (0.10, 0.24, 0.96),  # blue, 229 deg
    (0.92, 0.08, 0.88),  # magenta, 303 deg
    (0.04, 0.82, 0.82),  # cyan, 180 deg
    (0.70, 0.92, 0.04),  # lime, 75 deg
)
CORNER_HUES: tuple[float, ...] = (0.0, 124.0, 229.0, 303.0, 180.0, 75.0)
EDGE_MARKER: tuple[float, float, float] = (0.03, 0.03, 0.03)

#: Fabric colours of seed 002's Table I (same colour on both sides).
FABRIC_COLORS: dict[str, tuple[float, float, float]] = {
    "white": (0.90, 0.90, 0.88),
    "purple": (0.46, 0.24, 0.62),
    "yellow": (0.95, 0.80, 0.22),
}


def marker_labels(mesh: ClothMesh, corner_radius: float | None = None) -> np.ndarray:
    """Which marker each vertex carries: ``k`` for corner k, ``-1`` for the outline band,
    ``-2`` for none.

    Args:
        mesh: The cloth.
        corner_radius: Radius of a corner mark on the unscaled cloth [m] (marks scale with
            the cloth); default: 7 % of the cloth's largest extent, at least 2.5 cm (so the
            mark stays a few pixels wide on a large garment).

    Returns:
        Labels, shape (num_particles,), int.
    """
    if len(mesh.corner_indices) > len(CORNER_MARKERS):
        raise ValueError(
            f"{len(mesh.corner_indices)} corners but only {len(CORNER_MARKERS)} marker colours"
        )
    rest = mesh.rest_positions
    if corner_radius is None:
        corner_radius = max(0.025, 0.07 * float(np.max(rest.max(axis=0) - rest.min(axis=0))))
    labels = np.full(mesh.num_particles, -2, dtype=np.int64)
    labels[mesh.boundary_indices] = -1
    for k, corner in enumerate(mesh.corner_indices):
        near = np.linalg.norm(rest - rest[corner], axis=1) <= corner_radius
        labels[near] = k
    return labels


def paint_markers(colors: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Per-vertex colours, shape (P, 3), with the marks of ``labels`` painted over."""
    colors = np.array(colors, dtype=float)
    colors[labels == -1] = EDGE_MARKER
    for k, marker in enumerate(CORNER_MARKERS):
        colors[labels == k] = marker
    return colors
