"""Self-collision: spatial hash, Verlet pair list and particle-particle contact (compiled).

Why particle-particle contact at a distance near the particle spacing: a particle of one layer
can only slip through another layer through the gaps between that layer's particles. With a
contact distance ``d`` and particle spacing ``s`` the widest gap (the centre of a grid cell) is
``s / sqrt(2)`` from its four corners, so for ``d > s / sqrt(2)`` no particle can pass and a
folded cloth keeps its layers, ``d * sqrt(1 - s^2 / (2 d^2))`` apart. Vertex-triangle contact
would allow thinner layers but costs several times more per substep.

Pairs within ``d + skin`` are listed once and reused until particles have moved relative to
each other by more than the skin (a Verlet list), so the hash is rebuilt only when the cloth
deforms, not when it merely translates (a falling or carried cloth).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

FASTMATH = False  # strict IEEE: results must not depend on the CPU's vector width


@nb.njit(cache=True, inline="always")
def _cell_hash(ix: int, iy: int, iz: int, mask: int) -> int:
    return ((ix * 92837111) ^ (iy * 689287499) ^ (iz * 283923481)) & mask


@nb.njit(cache=True, fastmath=FASTMATH)
def bucket_particles(x, inv_cell, cell_start, cell_items, cell_coords):
    """Sorts particles into hash buckets of cells of size ``1 / inv_cell`` [m] (counting sort).

    Afterwards the particles of bucket ``h`` are ``cell_items[cell_start[h]:cell_start[h + 1]]``
    and ``cell_coords[i]`` holds particle ``i``'s integer cell coordinates.

    Args:
        x: Particle positions [m], shape (P, 3).
        inv_cell: Inverse cell size [1/m].
        cell_start: Output bucket starts, shape (H + 1,) with H a power of two.
        cell_items: Output particles by bucket, shape (P,).
        cell_coords: Output integer cell coordinates, shape (P, 3).
    """
    num_particles = x.shape[0]
    table_size = cell_start.shape[0] - 1
    mask = table_size - 1
    cell_start[:] = 0
    for i in range(num_particles):
        for k in range(3):
            cell_coords[i, k] = int(math.floor(x[i, k] * inv_cell))
        h = _cell_hash(cell_coords[i, 0], cell_coords[i, 1], cell_coords[i, 2], mask)
        cell_start[h + 1] += 1
    for k in range(1, table_size + 1):
        cell_start[k] += cell_start[k - 1]
    for i in range(num_particles):
        h = _cell_hash(cell_coords[i, 0], cell_coords[i, 1], cell_coords[i, 2], mask)
        cell_items[cell_start[h]] = i
        cell_start[h] += 1
    for k in range(table_size, 0, -1):  # undo the fill cursor: cell_start[h] is h's start again
        cell_start[k] = cell_start[k - 1]
    cell_start[0] = 0


@nb.njit(cache=True, inline="always")
def column_hash(ix: int, iy: int, mask: int) -> int:
    """Hash bucket of the vertical column of cells ``(ix, iy, *)``."""
    return ((ix * 92837111) ^ (iy * 689287499)) & mask


@nb.njit(cache=True, fastmath=FASTMATH)
def bucket_columns(x, inv_cell, cell_start, cell_items, cell_coords):
    """Sorts particles into hash buckets of vertical columns of cells of size ``1 / inv_cell``
    [m], each bucket in order of height cell, then index.

    Afterwards the particles of bucket ``h`` are ``cell_items[cell_start[h]:cell_start[h + 1]]``
    and ``cell_coords[i]`` holds particle ``i``'s integer cell coordinates. Why columns: a
    scan of the cells ``(ix, iy, iz0..iz1)`` is one bucket lookup instead of one per cell, and
    the bucket's particles of that column come in the order a cell-by-cell scan would visit
    them, so it may stop at the first one above ``iz1``.

    Args: as :func:`bucket_particles`.
    """
    num_particles = x.shape[0]
    table_size = cell_start.shape[0] - 1
    mask = table_size - 1
    for i in range(num_particles):
        for k in range(3):
            cell_coords[i, k] = int(math.floor(x[i, k] * inv_cell))
    by_height = np.argsort(cell_coords[:, 2], kind="mergesort")  # stable: ties by index
    cell_start[:] = 0
    for i in range(num_particles):
        cell_start[column_hash(cell_coords[i, 0], cell_coords[i, 1], mask) + 1] += 1
    for k in range(1, table_size + 1):
        cell_start[k] += cell_start[k - 1]
    for i in by_height:
        h = column_hash(cell_coords[i, 0], cell_coords[i, 1], mask)
        cell_items[cell_start[h]] = i
        cell_start[h] += 1
    for k in range(table_size, 0, -1):  # undo the fill cursor: cell_start[h] is h's start again
        cell_start[k] = cell_start[k - 1]
    cell_start[0] = 0


@nb.njit(cache=True, fastmath=FASTMATH)
def build_pair_list(x, rest_uv, radius, exclusion, cell_start, cell_items, cell_coords, pairs):
    """Lists the particle pairs closer than ``radius`` that are not rest-shape neighbours.

    Particles are bucketed by a hash of their grid cell (cell size ``radius``); each particle
    then scans the buckets of the 27 cells around it. Two cells may share a bucket, so a
    candidate is accepted only from the cell being scanned, which also keeps pairs unique.

    Args:
        x: Particle positions [m], shape (P, 3).
        rest_uv: Flat rest positions [m], shape (P, 2).
        radius: Listing radius (contact distance plus skin) [m].
        exclusion: Pairs closer than this in the rest shape are skipped [m].
        cell_start: Scratch, shape (H + 1,) with H a power of two.
        cell_items: Scratch, shape (P,).
        cell_coords: Scratch for integer cell coordinates, shape (P, 3).
        pairs: Output pairs ``(i, j)`` with ``i < j``, shape (max_pairs, 2).

    Returns:
        ``(num_pairs, num_dropped)``; pairs beyond the capacity are dropped and counted.
    """
    num_particles = x.shape[0]
    mask = cell_start.shape[0] - 2
    inv_cell = 1.0 / radius
    bucket_particles(x, inv_cell, cell_start, cell_items, cell_coords)

    radius_sq = radius * radius
    exclusion_sq = exclusion * exclusion
    max_pairs = pairs.shape[0]
    num_pairs = 0
    num_dropped = 0
    for i in range(num_particles):
        for dx in range(-1, 2):
            cx = cell_coords[i, 0] + dx
            for dy in range(-1, 2):
                cy = cell_coords[i, 1] + dy
                for dz in range(-1, 2):
                    cz = cell_coords[i, 2] + dz
                    h = _cell_hash(cx, cy, cz, mask)
                    for k in range(cell_start[h], cell_start[h + 1]):
                        j = cell_items[k]
                        if j <= i:
                            continue
                        ex = x[i, 0] - x[j, 0]
                        ey = x[i, 1] - x[j, 1]
                        ez = x[i, 2] - x[j, 2]
                        if ex * ex + ey * ey + ez * ez >= radius_sq:
                            continue
                        if (
                            cell_coords[j, 0] != cx
                            or cell_coords[j, 1] != cy
                            or cell_coords[j, 2] != cz
                        ):
                            continue
                        ru = rest_uv[i, 0] - rest_uv[j, 0]
                        rv = rest_uv[i, 1] - rest_uv[j, 1]
                        if ru * ru + rv * rv < exclusion_sq:
                            continue
                        if num_pairs < max_pairs:
                            pairs[num_pairs, 0] = i
                            pairs[num_pairs, 1] = j
                            num_pairs += 1
                        else:
                            num_dropped += 1
    return num_pairs, num_dropped


@nb.njit(cache=True, fastmath=FASTMATH)
def project_self_collisions(x, x_prev, w, pairs, num_pairs, distance, friction):
    """Pushes listed pairs to at least ``distance`` apart, with Coulomb friction between them.

    Args:
        x: Positions being solved [m], shape (P, 3), modified in place.
        x_prev: Positions at the start of the substep [m], shape (P, 3).
        w: Effective inverse masses [1/kg], shape (P,); 0 for kinematic particles.
        pairs: Candidate pairs, shape (max_pairs, 2).
        num_pairs: Number of valid rows of ``pairs``.
        distance: Contact distance [m].
        friction: Friction coefficient between layers [-].

    Returns:
        The number of pairs that were in contact.
    """
    distance_sq = distance * distance
    active = 0
    for k in range(num_pairs):
        i = pairs[k, 0]
        j = pairs[k, 1]
        w_sum = w[i] + w[j]
        if w_sum == 0.0:
            continue
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        dz = x[i, 2] - x[j, 2]
        length_sq = dx * dx + dy * dy + dz * dz
        if length_sq >= distance_sq or length_sq < 1e-20:
            continue
        active += 1
        length = math.sqrt(length_sq)
        nx, ny, nz = dx / length, dy / length, dz / length
        penetration = distance - length
        si = w[i] / w_sum
        sj = w[j] / w_sum
        x[i, 0] += si * penetration * nx
        x[i, 1] += si * penetration * ny
        x[i, 2] += si * penetration * nz
        x[j, 0] -= sj * penetration * nx
        x[j, 1] -= sj * penetration * ny
        x[j, 2] -= sj * penetration * nz
        if friction <= 0.0:
            continue
        rx = (x[i, 0] - x_prev[i, 0]) - (x[j, 0] - x_prev[j, 0])
        ry = (x[i, 1] - x_prev[i, 1]) - (x[j, 1] - x_prev[j, 1])
        rz = (x[i, 2] - x_prev[i, 2]) - (x[j, 2] - x_prev[j, 2])
        rn = rx * nx + ry * ny + rz * nz
        tx, ty, tz = rx - rn * nx, ry - rn * ny, rz - rn * nz
        tangential = math.sqrt(tx * tx + ty * ty + tz * tz)
        if tangential <= 0.0:
            continue
        fraction = min(friction * penetration / tangential, 1.0)
        x[i, 0] -= si * fraction * tx
        x[i, 1] -= si * fraction * ty
        x[i, 2] -= si * fraction * tz
        x[j, 0] += sj * fraction * tx
        x[j, 1] += sj * fraction * ty
        x[j, 2] += sj * fraction * tz
    return active
