"""The evaluator's judgements of seed 003's towel pipeline, made from the simulator's state
(seed ``003_6657a2c65b0f0622.txt``, Table 1).

The seed's authors judged some rows of its Table 1 by eye ("edge visible after tracing",
"corner keypoints detected"). Here the same judgements are made from what the simulator knows
and a robot does not: which particles are the towel's corners and outline, where they lie and
whether the top camera sees them. The pipeline's own decisions never read these.
"""

from __future__ import annotations

import numpy as np

from clothlab.cloth.mesh import ClothMesh
from clothlab.pipeline.towel_scene import TowelCell


def towel_edges(mesh: ClothMesh) -> list[tuple[int, int, np.ndarray]]:
    """The rectangle's four edges: ``(corner_a, corner_b, outline)``, the particles of the
    two corners and of the outline between them, both corners included."""
    rest = mesh.rest_positions
    corners = [int(c) for c in mesh.corner_indices]
    boundary = np.asarray(mesh.boundary_indices)
    edges = []
    for i, a in enumerate(corners):
        for b in corners[i + 1 :]:
            if np.min(np.abs(rest[a, :2] - rest[b, :2])) > 1e-6:
                continue  # diagonal
            segment = rest[b] - rest[a]
            length = float(np.linalg.norm(segment))
            along = (rest[boundary] - rest[a]) @ segment / length
            off = np.linalg.norm(
                rest[boundary] - rest[a] - np.outer(along / length, segment), axis=1
            )
            on = (off < 1e-6) & (along > -1e-6) & (along < length + 1e-6)
            edges.append((a, b, boundary[on]))
    return edges


def adjacent(mesh: ClothMesh, a: int, b: int) -> bool:
    """Whether corner particles ``a`` and ``b`` are the two ends of one edge."""
    return any({a, b} == {first, second} for first, second, _ in towel_edges(mesh))


def held_corner(mesh: ClothMesh, particles: np.ndarray, reach: float) -> int:
    """The corner within ``reach`` [m] (rest shape) of the held ``particles``, or -1."""
    if len(particles) == 0:
        return -1
    rest = mesh.rest_positions
    distance = np.linalg.norm(
        rest[particles][:, None] - rest[mesh.corner_indices][None], axis=2
    ).min(axis=0)
    best = int(np.argmin(distance))
    return int(mesh.corner_indices[best]) if distance[best] <= reach else -1


def exposed_edges(cell: TowelCell, min_outline: float) -> list[tuple[int, int]]:
    """Edges of the towel lying on the table that the top camera sees: both corners and at
    least the fraction ``min_outline`` of the outline between them [-]."""
    edges = towel_edges(cell.sim.mesh)
    particles = np.unique(np.concatenate([outline for _, _, outline in edges]))
    seen = dict(zip(particles.tolist(), cell.visible_corners(particles).tolist(), strict=True))
    return [
        (a, b)
        for a, b, outline in edges
        if seen[a] and seen[b] and np.mean([seen[p] for p in outline.tolist()]) >= min_outline
    ]


def corner_at(cell: TowelCell, point: np.ndarray, reach: float) -> int:
    """The corner particle lying within ``reach`` [m] of table point ``point`` ``(x, y)``
    (the nearest), or -1."""
    corners = cell.sim.mesh.corner_indices
    distance = np.linalg.norm(cell.positions[corners, :2] - np.asarray(point)[:2], axis=1)
    best = int(np.argmin(distance))
    return int(corners[best]) if distance[best] <= reach else -1


__all__ = ["adjacent", "corner_at", "exposed_edges", "held_corner", "towel_edges"]
