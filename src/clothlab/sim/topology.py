"""Distance-constraint topology of a mesh, ordered for fast Gauss-Seidel sweeps."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from clothlab.cloth.mesh import ClothMesh
from clothlab.sim.layout import BEND, SHEAR, STRETCH


@dataclass(frozen=True, eq=False)
class ConstraintTopology:
    """Distance constraints in sweep order: the mesh edges first, then the bend pairs.

    Attributes:
        pairs: Particle pairs, shape (C, 2), int32.
        kinds: ``STRETCH``, ``SHEAR`` or ``BEND`` per constraint, shape (C,), int32.
        rest_lengths: Rest lengths of the unscaled mesh [m], shape (C,).
        num_edges: Number of leading stretch/shear constraints (the strain-limited ones).
    """

    pairs: np.ndarray
    kinds: np.ndarray
    rest_lengths: np.ndarray
    num_edges: int


def build_topology(mesh: ClothMesh, window: int = 16, spacing: int = 3) -> ConstraintTopology:
    """Collects stretch, shear and bend constraints of ``mesh`` in sweep order.

    Within each group constraints are sorted like a raster scan of the rest shape, so one
    sweep carries a correction across the whole cloth, and then locally reordered so that
    consecutive constraints share no particle: the CPU can then overlap their (long) chains of
    dependent square roots and divisions instead of waiting for each one.

    Args:
        mesh: The rest mesh.
        window: How far ahead the local reordering may look for an independent constraint.
        spacing: How many preceding constraints a chosen one must not share a particle with.
    """
    rest = mesh.rest_positions
    row_height = mesh.mean_edge_length
    groups = []
    for pairs, kind in (
        (np.concatenate([mesh.stretch_edges, mesh.shear_edges]), None),
        (mesh.bend_pairs, BEND),
    ):
        pairs = pairs.astype(np.int64)
        middle = rest[pairs].mean(axis=1)
        order = np.lexsort((middle[:, 0], np.floor(middle[:, 1] / row_height)))
        order = _interleave(pairs, order, window, spacing)
        if kind is None:
            kinds = np.where(np.arange(len(pairs)) < len(mesh.stretch_edges), STRETCH, SHEAR)
        else:
            kinds = np.full(len(pairs), kind)
        groups.append((pairs[order], kinds[order]))
    pairs = np.concatenate([g[0] for g in groups])
    kinds = np.concatenate([g[1] for g in groups]).astype(np.int32)
    rest_lengths = np.linalg.norm(rest[pairs[:, 0]] - rest[pairs[:, 1]], axis=1)
    return ConstraintTopology(pairs.astype(np.int32), kinds, rest_lengths, len(groups[0][0]))


def _interleave(pairs: np.ndarray, order: np.ndarray, window: int, spacing: int) -> np.ndarray:
    pending = deque(int(k) for k in order)
    recent: deque[tuple[int, int]] = deque(maxlen=spacing)
    out = []
    while pending:
        busy = {p for pair in recent for p in pair}
        chosen = 0
        for offset in range(min(window, len(pending))):
            i, j = pairs[pending[offset]]
            if i not in busy and j not in busy:
                chosen = offset
                break
        pending.rotate(-chosen)
        k = pending.popleft()
        pending.rotate(chosen)
        recent.append((int(pairs[k, 0]), int(pairs[k, 1])))
        out.append(k)
    return np.asarray(out, dtype=np.int64)
