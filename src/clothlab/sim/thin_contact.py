"""Thin-layer self-contact: vertex-triangle proximity at the cloth's thickness (compiled).

Why vertex-triangle contact: particle-particle contact only keeps layers apart at a distance
near the particle spacing (a particle slips through the gaps of a sparser one), so a folded
cloth stacks ~2 cm per layer. Here a vertex is kept ``thickness`` away from the *surface* of
every nearby triangle that is not its neighbour in the cloth (Bridson et al., "Robust
Treatment of Collisions, Contact and Friction for Cloth Animation", SIGGRAPH 2002), so layers
rest one thickness apart, whatever the mesh resolution.

Why the side is remembered: a pair is listed together with the side of the triangle the vertex
was on when the list was built (the list is rebuilt before any vertex can move farther than
the skin, so that side is the side it came from). The constraint pushes the vertex back to
that side even if a substep carried it through the triangle, which is what keeps layer order
when a collider presses a stack or a crumple moves fast: no continuous collision detection is
needed at the motions a substep allows (speed * dt < skin).

A vertex whose projection falls outside the triangle is handled by the neighbouring triangle
that contains it; only at the cloth's border, where there is none, is the contact made with
the closest point of the triangle's edges, without a side.
"""

from __future__ import annotations

import math

import numba as nb

from clothlab.sim.collision import FASTMATH, bucket_columns, column_hash

# Inside this barycentric margin of a triangle's outline a vertex behind it counts as crossed.
INTERIOR_MARGIN = 0.1
# Relative margin of the quick out-of-reach test in project_vertex_triangle [-].
SKIP_MARGIN = 1e-6
# Relative margin of the quick out-of-reach test in build_vertex_triangle_pairs [-].
PLANE_MARGIN = 1e-6


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _barycentric(x, a, b, c, px, py, pz):
    """Barycentric coordinates ``(u, v, w)`` of p's projection on triangle abc, the unit
    normal and the signed distance of p from the triangle's plane; ``twice_area`` is 0 for a
    degenerate triangle."""
    e1x, e1y, e1z = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2]
    e2x, e2y, e2z = x[c, 0] - x[a, 0], x[c, 1] - x[a, 1], x[c, 2] - x[a, 2]
    epx, epy, epz = px - x[a, 0], py - x[a, 1], pz - x[a, 2]
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    twice_area = math.sqrt(nx * nx + ny * ny + nz * nz)
    if twice_area < 1e-14:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx, ny, nz = nx / twice_area, ny / twice_area, nz / twice_area
    d00 = e1x * e1x + e1y * e1y + e1z * e1z
    d01 = e1x * e2x + e1y * e2y + e1z * e2z
    d11 = e2x * e2x + e2y * e2y + e2z * e2z
    d20 = epx * e1x + epy * e1y + epz * e1z
    d21 = epx * e2x + epy * e2y + epz * e2z
    inv = 1.0 / (d00 * d11 - d01 * d01)
    v = (d11 * d20 - d01 * d21) * inv
    w = (d00 * d21 - d01 * d20) * inv
    signed = epx * nx + epy * ny + epz * nz
    return 1.0 - v - w, v, w, nx, ny, nz, signed, twice_area


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _plane_normal(x, a, b, c):
    """The unnormalized normal ``(b - a) x (c - a)`` of triangle abc and the squared lengths
    of its two edges from a."""
    e1x, e1y, e1z = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2]
    e2x, e2y, e2z = x[c, 0] - x[a, 0], x[c, 1] - x[a, 1], x[c, 2] - x[a, 2]
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    return nx, ny, nz, e1x * e1x + e1y * e1y + e1z * e1z, e2x * e2x + e2y * e2y + e2z * e2z


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _closest_on_segment(x, i, j, px, py, pz):
    """Parameter ``t`` in [0, 1] of the point of segment ij closest to p, and its squared
    distance."""
    ex, ey, ez = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
    length_sq = ex * ex + ey * ey + ez * ez
    t = 0.0
    if length_sq > 0.0:
        t = ((px - x[i, 0]) * ex + (py - x[i, 1]) * ey + (pz - x[i, 2]) * ez) / length_sq
        t = min(max(t, 0.0), 1.0)
    qx, qy, qz = x[i, 0] + t * ex, x[i, 1] + t * ey, x[i, 2] + t * ez
    return t, (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2


@nb.njit(cache=True, fastmath=FASTMATH)
def build_vertex_triangle_pairs(
    x,
    x_prev,
    triangles,
    rest_uv,
    radius,
    exclusion,
    cell_size,
    cell_start,
    cell_items,
    cell_coords,
    pairs,
    sides,
):
    """Lists the vertex-triangle pairs closer than ``radius``, with the vertex's side.

    Vertices are bucketed by a hash of their column of grid cells
    (:func:`clothlab.sim.collision.bucket_columns`); each triangle scans the cells its
    bounding box (grown by ``radius``) overlaps, column by column. A vertex lies in exactly one
    cell and is accepted only from the cell being scanned, so pairs are unique; they are listed
    by triangle, then cell ``(x, y, z)``, then vertex. Vertices farther than ``radius`` from
    the triangle's plane are rejected before the exact distance.

    Args:
        x: Particle positions [m], shape (P, 3).
        x_prev: Positions at the start of the substep [m], shape (P, 3): the last state the
            final projection left consistent, which decides each vertex's side (the current
            positions may already have been pushed through a layer by a collider).
        triangles: Mesh triangles, shape (T, 3).
        rest_uv: Flat rest positions [m], shape (P, 2).
        radius: Listing radius (thickness plus skin) [m].
        exclusion: Vertices closer than this in the rest shape to a triangle's corner are its
            neighbours in the cloth and never collide with it [m].
        cell_size: Hash cell size [m], at least ``radius``.
        cell_start: Scratch, shape (H + 1,) with H a power of two.
        cell_items: Scratch, shape (P,).
        cell_coords: Scratch for integer cell coordinates, shape (P, 3).
        pairs: Output ``(vertex, triangle)`` rows, shape (max_pairs, 2).
        sides: Output side of each pair's vertex, +1 (front) or -1 (back), shape (max_pairs,).

    Returns:
        ``(num_pairs, num_dropped)``; pairs beyond the capacity are dropped and counted.
    """
    mask = cell_start.shape[0] - 2
    inv_cell = 1.0 / cell_size
    bucket_columns(x, inv_cell, cell_start, cell_items, cell_coords)

    radius_sq = radius * radius
    # Squared distance from the plane above which a pair is out of reach for sure: the margin
    # is far above rounding, so the exact test below would reject all these pairs too.
    plane_reject_sq = radius_sq * (1.0 + PLANE_MARGIN)
    exclusion_sq = exclusion * exclusion
    max_pairs = pairs.shape[0]
    num_pairs = 0
    num_dropped = 0
    for t in range(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        low_x = min(x[a, 0], x[b, 0], x[c, 0]) - radius
        low_y = min(x[a, 1], x[b, 1], x[c, 1]) - radius
        low_z = min(x[a, 2], x[b, 2], x[c, 2]) - radius
        high_x = max(x[a, 0], x[b, 0], x[c, 0]) + radius
        high_y = max(x[a, 1], x[b, 1], x[c, 1]) + radius
        high_z = max(x[a, 2], x[b, 2], x[c, 2]) + radius
        low_cz = int(math.floor(low_z * inv_cell))
        high_cz = int(math.floor(high_z * inv_cell))
        nx, ny, nz, edge1_sq, edge2_sq = _plane_normal(x, a, b, c)
        normal_sq = nx * nx + ny * ny + nz * nz
        reject_sq = plane_reject_sq * normal_sq
        # Only where the plane is well defined (corner angle above 1e-4 rad; the exact test
        # skips degenerate triangles itself): elsewhere rounding could exceed the margin.
        if normal_sq <= 1e-8 * edge1_sq * edge2_sq:
            reject_sq = math.inf
        for cx in range(int(math.floor(low_x * inv_cell)), int(math.floor(high_x * inv_cell)) + 1):
            for cy in range(
                int(math.floor(low_y * inv_cell)), int(math.floor(high_y * inv_cell)) + 1
            ):
                h = column_hash(cx, cy, mask)
                for k in range(cell_start[h], cell_start[h + 1]):
                    p = cell_items[k]
                    if cell_coords[p, 0] != cx or cell_coords[p, 1] != cy:
                        continue  # another column in the same bucket
                    cz = cell_coords[p, 2]
                    if cz < low_cz:
                        continue
                    if cz > high_cz:
                        break  # the column's particles come by height
                    if p == a or p == b or p == c:
                        continue
                    px, py, pz = x[p, 0], x[p, 1], x[p, 2]
                    if (
                        px < low_x
                        or px > high_x
                        or py < low_y
                        or py > high_y
                        or pz < low_z
                        or pz > high_z
                    ):
                        continue
                    along = (px - x[a, 0]) * nx + (py - x[a, 1]) * ny + (pz - x[a, 2]) * nz
                    if along * along > reject_sq:
                        continue
                    near = False
                    for q in (a, b, c):
                        du = rest_uv[p, 0] - rest_uv[q, 0]
                        dv = rest_uv[p, 1] - rest_uv[q, 1]
                        if du * du + dv * dv < exclusion_sq:
                            near = True
                    if near:
                        continue
                    u, v, w, _, _, _, signed, area = _barycentric(x, a, b, c, px, py, pz)
                    if area == 0.0:
                        continue
                    if u >= 0.0 and v >= 0.0 and w >= 0.0:
                        distance_sq = signed * signed
                    else:
                        _, d1 = _closest_on_segment(x, a, b, px, py, pz)
                        _, d2 = _closest_on_segment(x, b, c, px, py, pz)
                        _, d3 = _closest_on_segment(x, c, a, px, py, pz)
                        distance_sq = min(d1, d2, d3)
                    if distance_sq >= radius_sq:
                        continue
                    if num_pairs < max_pairs:
                        side = _barycentric(
                            x_prev, a, b, c, x_prev[p, 0], x_prev[p, 1], x_prev[p, 2]
                        )[6]
                        pairs[num_pairs, 0] = p
                        pairs[num_pairs, 1] = t
                        sides[num_pairs] = 1.0 if side >= 0.0 else -1.0
                        num_pairs += 1
                    else:
                        num_dropped += 1
    return num_pairs, num_dropped


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _clearly_apart(x, a, b, c, px, py, pz, side, front_sq, behind_sq, track_sides):
    """Whether p lies farther than the thickness in front of triangle abc's plane (on its
    listed side), or, unless sides are being tracked, farther than the reach behind it.

    Either way :func:`project_vertex_triangle` leaves the pair alone: in front, the gap (or,
    outside the outline, the distance to the nearest edge, which is at least the distance to
    the plane) exceeds the thickness and the side stays as listed; behind, the pair is beyond
    reach. Squared and unnormalized (no square root, no division); the margins in
    ``front_sq`` and ``behind_sq`` cover the different rounding.
    """
    nx, ny, nz, _, _ = _plane_normal(x, a, b, c)
    area_sq = nx * nx + ny * ny + nz * nz
    along = side * ((px - x[a, 0]) * nx + (py - x[a, 1]) * ny + (pz - x[a, 2]) * nz)
    if along > 0.0:
        return along * along > front_sq * area_sq
    return not track_sides and along * along > behind_sq * area_sq


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _push(x, w, p, a, b, c, u, v, wc, nx, ny, nz, depth, denominator):
    """Moves vertex p by ``+depth`` along n and the triangle's corners against it, by the
    PBD weights of the barycentric constraint gradient."""
    s = depth / denominator
    x[p, 0] += w[p] * s * nx
    x[p, 1] += w[p] * s * ny
    x[p, 2] += w[p] * s * nz
    for q, beta in ((a, u), (b, v), (c, wc)):
        f = w[q] * beta * s
        x[q, 0] -= f * nx
        x[q, 1] -= f * ny
        x[q, 2] -= f * nz


@nb.njit(cache=True, fastmath=FASTMATH)
def project_vertex_triangle(
    x, x_prev, w, triangles, pairs, sides, num_pairs, thickness, reach, friction, track_sides
):
    """Keeps each listed vertex ``thickness`` away from its triangle, on its listed side.

    Args:
        x: Positions being solved [m], shape (P, 3), modified in place.
        x_prev: Positions at the start of the substep [m], shape (P, 3) (for friction).
        w: Effective inverse masses [1/kg], shape (P,); 0 for kinematic particles.
        triangles: Mesh triangles, shape (T, 3).
        pairs: ``(vertex, triangle)`` rows, shape (max_pairs, 2).
        sides: Listed side per pair (+1 / -1), shape (max_pairs,).
        num_pairs: Valid rows of ``pairs``.
        thickness: Gap to keep [m].
        reach: A vertex more than this behind its triangle is left alone: it was not in
            contact when listed and has legitimately gone round an edge [m].
        friction: Coulomb friction coefficient between layers [-]; 0 skips friction.
        track_sides: Update the side of vertices outside their triangle's outline (in the
            final pass, where the state is consistent: after the prediction a vertex may
            still be inside the other layer).

    Returns:
        The number of pairs that were in contact.
    """
    active = 0
    # Pairs clearly out of reach are skipped before the barycentric coordinates (most listed
    # pairs are: the list holds everything within thickness + skin). The test uses the
    # unnormalized normal and a relative margin, so a pair it skips is one the full test
    # below skips too: results are the same bit for bit.
    front_sq = (thickness * (1.0 + SKIP_MARGIN)) ** 2
    behind_sq = (reach * (1.0 + SKIP_MARGIN)) ** 2
    for k in range(num_pairs):
        p, t = pairs[k, 0], pairs[k, 1]
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        if w[p] + w[a] + w[b] + w[c] == 0.0:
            continue
        px, py, pz = x[p, 0], x[p, 1], x[p, 2]
        if _clearly_apart(x, a, b, c, px, py, pz, sides[k], front_sq, behind_sq, track_sides):
            continue
        u, v, wc, nx, ny, nz, signed, area = _barycentric(x, a, b, c, px, py, pz)
        if area == 0.0:
            continue
        if u >= 0.0 and v >= 0.0 and wc >= 0.0:
            side = sides[k]
            gap = side * signed
            if gap >= thickness or gap < -reach:
                continue
            nx, ny, nz = side * nx, side * ny, side * nz
        else:
            # Outside the triangle's outline the vertex may go round its edge (over a crease,
            # onto the neighbouring triangle), so its side is followed here; it is frozen only
            # while the vertex is inside the outline, where changing sides means crossing.
            if track_sides:
                sides[k] = 1.0 if signed >= 0.0 else -1.0
            # Contact with the triangle's nearest edge point, along the separation.
            t1, d1 = _closest_on_segment(x, a, b, px, py, pz)
            t2, d2 = _closest_on_segment(x, b, c, px, py, pz)
            t3, d3 = _closest_on_segment(x, c, a, px, py, pz)
            if d1 <= d2 and d1 <= d3:
                u, v, wc, distance_sq = 1.0 - t1, t1, 0.0, d1
            elif d2 <= d3:
                u, v, wc, distance_sq = 0.0, 1.0 - t2, t2, d2
            else:
                u, v, wc, distance_sq = t3, 0.0, 1.0 - t3, d3
            if distance_sq >= thickness * thickness or distance_sq < 1e-20:
                continue
            gap = math.sqrt(distance_sq)
            qx = u * x[a, 0] + v * x[b, 0] + wc * x[c, 0]
            qy = u * x[a, 1] + v * x[b, 1] + wc * x[c, 1]
            qz = u * x[a, 2] + v * x[b, 2] + wc * x[c, 2]
            nx, ny, nz = (px - qx) / gap, (py - qy) / gap, (pz - qz) / gap
        denominator = w[p] + u * u * w[a] + v * v * w[b] + wc * wc * w[c]
        if denominator <= 0.0:
            continue
        active += 1
        depth = thickness - gap
        _push(x, w, p, a, b, c, u, v, wc, nx, ny, nz, depth, denominator)
        if friction <= 0.0:
            continue
        # Relative tangential motion of the vertex against the triangle point this substep.
        rx, ry, rz = x[p, 0] - x_prev[p, 0], x[p, 1] - x_prev[p, 1], x[p, 2] - x_prev[p, 2]
        for q, beta in ((a, u), (b, v), (c, wc)):
            rx -= beta * (x[q, 0] - x_prev[q, 0])
            ry -= beta * (x[q, 1] - x_prev[q, 1])
            rz -= beta * (x[q, 2] - x_prev[q, 2])
        rn = rx * nx + ry * ny + rz * nz
        tx, ty, tz = rx - rn * nx, ry - rn * ny, rz - rn * nz
        tangential = math.sqrt(tx * tx + ty * ty + tz * tz)
        if tangential <= 0.0:
            continue
        fraction = min(friction * depth / tangential, 1.0)
        s = fraction / denominator
        for q, beta in ((p, -1.0), (a, u), (b, v), (c, wc)):
            f = w[q] * beta * s
            x[q, 0] += f * tx
            x[q, 1] += f * ty
            x[q, 2] += f * tz
    return active


@nb.njit(cache=True, fastmath=FASTMATH)
def count_inversions(x, triangles, pairs, sides, num_pairs, tolerance, reach):
    """Listed vertices found between ``tolerance`` and ``reach`` [m] behind their triangle,
    well inside its outline: layers that passed through each other.

    Near a triangle's edges and corners (a barycentric coordinate below ``INTERIOR_MARGIN``)
    a vertex touching a crease or a corner of the other layer is in front of some of the
    triangles that meet there and behind others; that is contact, not crossing."""
    count = 0
    for k in range(num_pairs):
        p, t = pairs[k, 0], pairs[k, 1]
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        u, v, wc, _, _, _, signed, area = _barycentric(x, a, b, c, x[p, 0], x[p, 1], x[p, 2])
        if area == 0.0 or min(u, v, wc) < INTERIOR_MARGIN:
            continue
        gap = sides[k] * signed
        if -reach < gap < -tolerance:
            count += 1
    return count
