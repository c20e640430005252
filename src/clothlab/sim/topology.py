"""Distance-constraint topology of a mesh, ordered for fast Gauss-Seidel sweeps."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from clothlab.cloth.mesh import ClothMesh
from clothlab.sim.bending import banded_hessian
from clothlab.sim.layout import SHEAR, STRETCH


@dataclass(frozen=True, eq=False)
class ConstraintTopology:
    """Distance constraints in sweep order and the bending stencils.

    Attributes:
        pairs: Particle pairs of the mesh edges, shape (C, 2), int32.
        kinds: ``STRETCH`` or ``SHEAR`` per constraint, shape (C,), int32.
        rest_lengths: Rest lengths of the unscaled mesh [m], shape (C,).
        num_edges: Number of strain-limited constraints (all of them).
        bend_quads: Per interior edge ``(i, j, k, l)``: the edge and its two opposite
            vertices, shape (B, 4), int32.
        bend_weights: Weights ``K / sqrt(A0 + A1)`` of the discrete mean-curvature vector
            ``sum_n K_n x_n`` of each stencil on the unscaled mesh [1/m], shape (B, 4).
        bend_order: Particle of each row of the banded bending Hessian, shape (P,).
        bend_band: The bending Hessian in lower band storage (:mod:`clothlab.sim.bending`),
            shape (P, D + 1) [1/m^2].
    """

    pairs: np.ndarray
    kinds: np.ndarray
    rest_lengths: np.ndarray
    num_edges: int
    bend_quads: np.ndarray
    bend_weights: np.ndarray
    bend_order: np.ndarray
    bend_band: np.ndarray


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
    pairs = np.concatenate([mesh.stretch_edges, mesh.shear_edges]).astype(np.int64)
    middle = rest[pairs].mean(axis=1)
    order = np.lexsort((middle[:, 0], np.floor(middle[:, 1] / row_height)))
    order = _interleave(pairs, order, window, spacing)
    kinds = np.where(np.arange(len(pairs)) < len(mesh.stretch_edges), STRETCH, SHEAR)
    pairs, kinds = pairs[order], kinds[order].astype(np.int32)
    rest_lengths = np.linalg.norm(rest[pairs[:, 0]] - rest[pairs[:, 1]], axis=1)
    quads, weights = bending_stencils(rest, mesh.triangles)
    if mesh.grid_shape is not None:
        lines, line_weights = grid_line_stencils(rest, mesh.grid_shape)
        quads = np.concatenate([quads, lines])
        weights = np.concatenate([weights * np.sqrt(0.5), line_weights * np.sqrt(0.5)])
    order, band = banded_hessian(mesh.num_particles, quads, weights)
    return ConstraintTopology(
        pairs.astype(np.int32), kinds, rest_lengths, len(pairs), quads, weights, order, band
    )


def bending_stencils(rest: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The isometric bending stencils of a flat mesh (Bergou et al., SGP 2006).

    For an interior edge ``(x0, x1)`` with opposite vertices ``x2`` and ``x3`` the discrete
    mean-curvature vector is ``y = sum_n K_n x_n`` with cotangent weights
    ``K = (c03 + c04, c01 + c02, -c01 - c03, -c02 - c04)`` and the bending energy is
    ``B / 2 * |y|^2 / (A0 + A1)``, which for a cylinder of radius R sums to ``B / 2 * A / R^2``
    (checked by a test). ``y`` vanishes on the flat rest shape, so the energy is quadratic with
    a constant Hessian: bending is as costly as one distance constraint per edge.

    Args:
        rest: Flat rest positions [m], shape (P, 2).
        triangles: Triangles, shape (T, 3).

    Returns:
        ``(quads, weights)`` with shapes (B, 4) int32 and (B, 4) [1/m].
    """
    opposite: dict[tuple[int, int], list[int]] = {}
    for a, b, c in triangles:
        for i, j, k in ((a, b, c), (b, c, a), (c, a, b)):
            opposite.setdefault((min(i, j), max(i, j)), []).append(int(k))
    quads = np.array(
        [(i, j, o[0], o[1]) for (i, j), o in sorted(opposite.items()) if len(o) == 2],
        dtype=np.int64,
    ).reshape(-1, 4)
    x = np.concatenate([rest, np.zeros((len(rest), 1))], axis=1)
    x0, x1, x2, x3 = (x[quads[:, n]] for n in range(4))
    e0 = x1 - x0

    def cot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", u, v) / np.linalg.norm(np.cross(u, v), axis=1)

    c01, c02 = cot(e0, x2 - x0), cot(e0, x3 - x0)
    c03, c04 = cot(-e0, x2 - x1), cot(-e0, x3 - x1)
    first = np.linalg.norm(np.cross(e0, x2 - x0), axis=1)
    second = np.linalg.norm(np.cross(e0, x3 - x0), axis=1)
    areas = 0.5 * (first + second)
    weights = np.stack([c03 + c04, c01 + c02, -c01 - c03, -c02 - c04], axis=1)
    weights /= np.sqrt(areas)[:, None]
    return quads.astype(np.int32), weights


def grid_line_stencils(
    rest: np.ndarray, grid_shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Second differences along the rows and columns of a grid mesh, as bending stencils.

    Why: on a grid of right triangles the isometric energy is anisotropic, 1.5 times stiffer
    for a bend along a diagonal than along a grid line; second differences along grid lines
    are 0.5 times as stiff along a diagonal. Half of each (:func:`build_topology`) bends a
    grid cloth into a cylinder with the energy ``B / 2 * A / R^2`` in every direction (a
    test checks 0, 45 and 90 degrees).

    Each stencil ``(i, j, k, i)`` holds three consecutive particles of a line with weights
    ``(1, -2, 1) * sqrt(h_a * h_b) / h^2`` (the fourth weight is 0), ``h`` the spacing
    along the line and ``h_a * h_b`` the area per particle.

    Returns:
        ``(stencils, weights)`` with shapes (S, 4) int32 and (S, 4) [1/m].
    """
    nx, ny = grid_shape
    hx = float(rest[1, 0] - rest[0, 0])
    hy = float(rest[nx, 1] - rest[0, 1])
    index = np.arange(nx * ny).reshape(ny, nx)
    rows = np.stack([index[:, :-2].ravel(), index[:, 1:-1].ravel(), index[:, 2:].ravel()], axis=1)
    cols = np.stack([index[:-2, :].ravel(), index[1:-1, :].ravel(), index[2:, :].ravel()], axis=1)
    stencils = np.concatenate([rows, cols])
    stencils = np.concatenate([stencils, stencils[:, :1]], axis=1)
    root_area = np.sqrt(hx * hy)
    row_weights = np.array([1.0, -2.0, 1.0, 0.0]) * root_area / hx**2
    col_weights = np.array([1.0, -2.0, 1.0, 0.0]) * root_area / hy**2
    weights = np.concatenate(
        [np.tile(row_weights, (len(rows), 1)), np.tile(col_weights, (len(cols), 1))]
    )
    return stencils.astype(np.int32), weights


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
