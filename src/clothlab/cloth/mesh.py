"""Meshing of cloth specs into triangle meshes and distance-constraint topology."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay

from clothlab.cloth.spec import ClothSpec, Polygon, Rectangle


@dataclass(frozen=True, eq=False)
class ClothMesh:
    """A cloth in its flat rest configuration, with the topology the solver needs.

    Attributes:
        rest_positions: Flat rest positions in the cloth plane [m], centred on the area centroid,
            shape (num_particles, 2).
        triangles: Vertex indices, counter-clockwise seen from +z (the front side),
            shape (num_triangles, 3).
        stretch_edges: Particle pairs of the edges along the weave, shape (num_stretch, 2).
        shear_edges: Particle pairs of grid diagonals, shape (num_shear, 2); empty for outlines.
        bend_pairs: Opposite vertices of adjacent triangles, shape (num_bend, 2).
        masses: Lumped particle masses [kg], shape (num_particles,).
        corner_indices: Particles at the cloth's corners, shape (num_corners,).
        boundary_indices: Particles on the outline, in order, shape (num_boundary,).
        area: Rest area [m^2].
        grid_shape: ``(nx, ny)`` for grid meshes (particle ``iy * nx + ix``), else ``None``.
        spec: The spec the mesh was built from.
    """

    rest_positions: np.ndarray
    triangles: np.ndarray
    stretch_edges: np.ndarray
    shear_edges: np.ndarray
    bend_pairs: np.ndarray
    masses: np.ndarray
    corner_indices: np.ndarray
    boundary_indices: np.ndarray
    area: float
    grid_shape: tuple[int, int] | None
    spec: ClothSpec

    @property
    def num_particles(self) -> int:
        return int(self.rest_positions.shape[0])

    @property
    def num_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def mean_edge_length(self) -> float:
        """Mean rest length of the stretch edges [m]."""
        e = self.stretch_edges
        return float(
            np.linalg.norm(
                self.rest_positions[e[:, 0]] - self.rest_positions[e[:, 1]], axis=1
            ).mean()
        )

    def edges(self) -> np.ndarray:
        """All mesh edges (stretch and shear), shape (num_edges, 2)."""
        return np.concatenate([self.stretch_edges, self.shear_edges])

    def geodesic_distances(self, source: int) -> np.ndarray:
        """Shortest distances within the flat cloth from particle ``source`` [m].

        Exact for simple polygons: the straight distance where the segment stays inside the
        outline (always, for convex outlines), otherwise the shortest path that bends around
        reflex outline vertices (a visibility-graph search over those few vertices).

        Returns:
            Distances [m], shape (num_particles,).
        """
        if not 0 <= source < self.num_particles:
            raise ValueError(f"source must index a particle (0..{self.num_particles - 1})")
        rest = self.rest_positions
        outline = self.spec.shape.outline()
        straight = np.linalg.norm(rest - rest[source], axis=1)
        reflex = outline[_reflex_vertices(outline)]
        if len(reflex) == 0:
            return straight
        # Geodesic distance from the source to every reflex vertex (Dijkstra on visibility).
        nodes = np.concatenate([rest[source][None], reflex])
        count = len(nodes)
        visible = np.stack(
            [~_segments_leave_outline(nodes[k], nodes, outline) for k in range(count)]
        )
        weights = np.linalg.norm(nodes[:, None] - nodes[None], axis=2)
        best = np.full(count, np.inf)
        best[0] = 0.0
        done = np.zeros(count, dtype=bool)
        for _ in range(count):
            k = int(np.argmin(np.where(done, np.inf, best)))
            if not np.isfinite(best[k]):
                break
            done[k] = True
            best = np.minimum(best, np.where(visible[k], best[k] + weights[k], np.inf))
        distances = np.where(
            visible[0][0] & ~_segments_leave_outline(rest[source], rest, outline), straight, np.inf
        )
        for r, corner in enumerate(reflex, start=1):
            if not np.isfinite(best[r]):
                continue
            seen = ~_segments_leave_outline(corner, rest, outline)
            via = best[r] + np.linalg.norm(rest - corner, axis=1)
            distances = np.where(seen, np.minimum(distances, via), distances)
        return np.where(np.isfinite(distances), distances, straight)


def build_mesh(spec: ClothSpec) -> ClothMesh:
    """Meshes a cloth spec.

    Rectangles become regular grids with alternating diagonals (axis-aligned edges stretch, the
    diagonals shear). Polygons become a Delaunay triangulation of a hexagonal point lattice plus
    points sampled along the outline, so that triangles are near-equilateral and every outline
    vertex is a mesh vertex.

    Args:
        spec: The cloth to mesh.

    Returns:
        The rest mesh with constraint topology and lumped masses.
    """
    if isinstance(spec.shape, Rectangle):
        rest, triangles, stretch, shear, corners, boundary, grid = _grid(spec.shape)
    elif isinstance(spec.shape, Polygon):
        rest, triangles, corners, boundary = _polygon(spec.shape)
        stretch, shear, grid = _unique_edges(triangles), np.zeros((0, 2), np.int32), None
    else:  # pragma: no cover - ClothSpec validates the shape type
        raise ValueError(f"unsupported shape {spec.shape!r}")
    triangle_areas = _triangle_areas(rest, triangles)
    area = float(triangle_areas.sum())
    masses = np.zeros(len(rest))
    for k in range(3):
        np.add.at(masses, triangles[:, k], triangle_areas / 3.0)
    total_mass = spec.material.total_mass or spec.material.areal_density * area
    masses *= total_mass / masses.sum()
    return ClothMesh(
        rest_positions=rest,
        triangles=triangles.astype(np.int32),
        stretch_edges=stretch.astype(np.int32),
        shear_edges=shear.astype(np.int32),
        bend_pairs=_bend_pairs(triangles).astype(np.int32),
        masses=masses,
        corner_indices=np.asarray(corners, dtype=np.int32),
        boundary_indices=np.asarray(boundary, dtype=np.int32),
        area=area,
        grid_shape=grid,
        spec=spec,
    )


def _grid(shape: Rectangle):
    nx, ny = (int(n) for n in shape.resolution)
    xs = np.linspace(-0.5 * shape.width, 0.5 * shape.width, nx)
    ys = np.linspace(-0.5 * shape.height, 0.5 * shape.height, ny)
    gx, gy = np.meshgrid(xs, ys)  # index [iy, ix]
    rest = np.stack([gx.ravel(), gy.ravel()], axis=1)

    def index(ix, iy):
        return iy * nx + ix

    triangles, shear = [], []
    for iy in range(ny - 1):
        for ix in range(nx - 1):
            a, b = index(ix, iy), index(ix + 1, iy)
            c, d = index(ix + 1, iy + 1), index(ix, iy + 1)
            if (ix + iy) % 2 == 0:  # alternate diagonals so the grid has no preferred shear
                triangles += [(a, b, c), (a, c, d)]
                shear.append((a, c))
            else:
                triangles += [(a, b, d), (b, c, d)]
                shear.append((b, d))
    stretch = [(index(ix, iy), index(ix + 1, iy)) for iy in range(ny) for ix in range(nx - 1)]
    stretch += [(index(ix, iy), index(ix, iy + 1)) for iy in range(ny - 1) for ix in range(nx)]
    corners = [index(0, 0), index(nx - 1, 0), index(nx - 1, ny - 1), index(0, ny - 1)]
    boundary = (
        [index(ix, 0) for ix in range(nx - 1)]
        + [index(nx - 1, iy) for iy in range(ny - 1)]
        + [index(ix, ny - 1) for ix in range(nx - 1, 0, -1)]
        + [index(0, iy) for iy in range(ny - 1, 0, -1)]
    )
    return (
        rest,
        np.array(triangles),
        np.array(stretch),
        np.array(shear),
        corners,
        boundary,
        (nx, ny),
    )


def _polygon(shape: Polygon):
    outline = shape.outline()
    h = shape.edge_length
    boundary_points, corner_rows = [], []
    for i in range(len(outline)):
        a, b = outline[i], outline[(i + 1) % len(outline)]
        n = max(1, int(round(np.linalg.norm(b - a) / h)))
        corner_rows.append(len(boundary_points))
        boundary_points += [a + (b - a) * t for t in np.arange(n) / n]
    boundary_points = np.array(boundary_points)

    lo, hi = outline.min(axis=0), outline.max(axis=0)
    row_step = h * np.sqrt(3.0) / 2.0
    lattice = []
    for row, y in enumerate(np.arange(lo[1], hi[1] + row_step, row_step)):
        offset = 0.5 * h * (row % 2)
        lattice += [(x, y) for x in np.arange(lo[0] + offset, hi[0] + h, h)]
    lattice = np.array(lattice)
    inside = _points_in_polygon(lattice, outline)
    far_from_outline = _distance_to_outline(lattice, outline) > 0.6 * h
    interior = lattice[inside & far_from_outline]

    points = np.concatenate([boundary_points, interior])
    triangles = Delaunay(points).simplices
    centroids = points[triangles].mean(axis=1)
    triangles = triangles[_points_in_polygon(centroids, outline)]
    triangles = triangles[_triangle_areas(points, triangles) > 1e-4 * h * h]
    # Counter-clockwise orientation, seen from +z (front).
    flip = _signed_triangle_areas(points, triangles) < 0
    triangles[flip] = triangles[flip][:, [0, 2, 1]]
    corners = corner_rows if shape.corners is None else [corner_rows[c] for c in shape.corners]
    used = np.unique(triangles)
    if len(used) != len(points):  # drop points no triangle uses (can happen on thin features)
        remap = -np.ones(len(points), dtype=np.int64)
        remap[used] = np.arange(len(used))
        points, triangles = points[used], remap[triangles]
        corners = [int(remap[c]) for c in corners if remap[c] >= 0]
        boundary = [int(remap[b]) for b in range(len(boundary_points)) if remap[b] >= 0]
    else:
        boundary = list(range(len(boundary_points)))
    return points, triangles, corners, boundary


def _triangle_areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    return np.abs(_signed_triangle_areas(points, triangles))


def _signed_triangle_areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = (points[triangles[:, k]] for k in range(3))
    return 0.5 * (
        (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    )


def _unique_edges(triangles: np.ndarray) -> np.ndarray:
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    return np.unique(np.sort(edges, axis=1), axis=0)


def _bend_pairs(triangles: np.ndarray) -> np.ndarray:
    """Opposite vertices of every pair of triangles sharing an edge."""
    opposite: dict[tuple[int, int], int] = {}
    pairs = []
    for tri in triangles:
        for k in range(3):
            a, b, c = int(tri[k]), int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3])
            key = (min(a, b), max(a, b))
            if key in opposite:
                pairs.append((opposite.pop(key), c))
            else:
                opposite[key] = c
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def _points_in_polygon(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """Even-odd rule, vectorized over points."""
    x, y = points[:, 0][:, None], points[:, 1][:, None]
    ax, ay = outline[:, 0][None, :], outline[:, 1][None, :]
    bx, by = np.roll(outline[:, 0], -1)[None, :], np.roll(outline[:, 1], -1)[None, :]
    straddles = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (y - ay) * (bx - ax) / (by - ay)
    return (np.sum(straddles & (x < x_cross), axis=1) % 2) == 1


def _distance_to_outline(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    a = outline[None, :, :]
    b = np.roll(outline, -1, axis=0)[None, :, :]
    p = points[:, None, :]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=2) / np.sum(ab * ab, axis=2), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=2).min(axis=1)


def _segments_leave_outline(start: np.ndarray, ends: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """Whether the segment from ``start`` to each of ``ends`` crosses the outline properly."""
    a, b = outline, np.roll(outline, -1, axis=0)

    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    p, q = start[None, None, :], ends[:, None, :]
    d1 = orient(a[None], b[None], p)
    d2 = orient(a[None], b[None], q)
    d3 = orient(p, q, a[None])
    d4 = orient(p, q, b[None])
    eps = 1e-12
    crosses = (d1 * d2 < -eps) & (d3 * d4 < -eps)
    return crosses.any(axis=1)


def _reflex_vertices(outline: np.ndarray) -> np.ndarray:
    """Indices of the vertices of a counter-clockwise outline where it turns clockwise."""
    previous, following = np.roll(outline, 1, axis=0), np.roll(outline, -1, axis=0)
    a, b = outline - previous, following - outline
    return np.nonzero(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] < -1e-12)[0]
