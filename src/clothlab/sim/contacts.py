"""Contact of particles with the table plane and rigid colliders (compiled).

Friction is position-based Coulomb friction (Macklin et al., "Unified Particle Physics for
Real-Time Applications", 2014): within a substep the tangential displacement relative to the
surface is cancelled if it is below ``mu * penetration`` (sticking) and reduced by that amount
otherwise (sliding), which makes a cloth on a table decelerate at ``mu * g``.
"""

from __future__ import annotations

import math

import numba as nb

from clothlab.sim.colliders import BOX, CAPSULE, SPHERE
from clothlab.sim.collision import FASTMATH


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _push_out(x, x_prev, i, nx, ny, nz, penetration, friction, sdx, sdy, sdz):
    """Moves particle ``i`` along unit normal n by ``penetration``, then applies friction
    against a surface that moved by ``(sdx, sdy, sdz)`` during the substep."""
    x[i, 0] += penetration * nx
    x[i, 1] += penetration * ny
    x[i, 2] += penetration * nz
    rx = x[i, 0] - x_prev[i, 0] - sdx
    ry = x[i, 1] - x_prev[i, 1] - sdy
    rz = x[i, 2] - x_prev[i, 2] - sdz
    rn = rx * nx + ry * ny + rz * nz
    tx, ty, tz = rx - rn * nx, ry - rn * ny, rz - rn * nz
    tangential = math.sqrt(tx * tx + ty * ty + tz * tz)
    if tangential > 0.0:
        fraction = min(friction * penetration / tangential, 1.0)
        x[i, 0] -= fraction * tx
        x[i, 1] -= fraction * ty
        x[i, 2] -= fraction * tz


@nb.njit(cache=True, fastmath=FASTMATH)
def project_table(x, x_prev, w, height, friction, belt_dx, belt_dy):
    """Keeps free particles at or above ``height`` [m] with friction against a support moving
    by ``(belt_dx, belt_dy)`` [m] per substep (a conveyor belt; zero for a table)."""
    for i in range(x.shape[0]):
        if w[i] == 0.0 or x[i, 2] >= height:
            continue
        _push_out(x, x_prev, i, 0.0, 0.0, 1.0, height - x[i, 2], friction, belt_dx, belt_dy, 0.0)


@nb.njit(cache=True, fastmath=FASTMATH)
def project_colliders(
    x,
    x_prev,
    w,
    offset,
    types,
    shapes,
    pos0,
    pos1,
    rotations,
    frictions,
    alpha,
    alpha_prev,
    reaction,
    inv_dt,
):
    """Pushes free particles out of spheres, capsules and boxes.

    Collider positions are interpolated between ``pos0`` (frame start) and ``pos1`` (frame end)
    at substep fraction ``alpha``; their displacement since ``alpha_prev`` drives friction.

    Args:
        x: Positions [m], shape (P, 3), modified in place.
        x_prev: Positions at the start of the substep [m], shape (P, 3).
        w: Effective inverse masses, shape (P,).
        offset: Half the cloth thickness [m].
        types: Collider kinds (``SPHERE``, ``CAPSULE``, ``BOX``), shape (K,).
        shapes: Radius / (radius, half length) / half extents [m], shape (K, 3).
        pos0: Collider centres at frame start [m], shape (K, 3).
        pos1: Collider centres at frame end [m], shape (K, 3).
        rotations: World-from-collider rotations, shape (K, 3, 3).
        frictions: Friction coefficients, shape (K,).
        alpha: Fraction of the frame reached at the end of this substep.
        alpha_prev: Fraction at its start.
        reaction: Impulses the cloth gives each collider [N s], shape (K, 3): minus the
            momentum of every push-out (normal and friction), accumulated.
        inv_dt: 1 / substep [1/s].
    """
    # Broad phase: a collider whose bounding sphere misses the box around the cloth touches
    # no particle (robot links mostly hover far from the cloth).
    low_x, low_y, low_z = 1e300, 1e300, 1e300
    high_x, high_y, high_z = -1e300, -1e300, -1e300
    for i in range(x.shape[0]):
        if w[i] != 0.0:
            low_x, high_x = min(low_x, x[i, 0]), max(high_x, x[i, 0])
            low_y, high_y = min(low_y, x[i, 1]), max(high_y, x[i, 1])
            low_z, high_z = min(low_z, x[i, 2]), max(high_z, x[i, 2])
    for k in range(types.shape[0]):
        cx = pos0[k, 0] + alpha * (pos1[k, 0] - pos0[k, 0])
        cy = pos0[k, 1] + alpha * (pos1[k, 1] - pos0[k, 1])
        cz = pos0[k, 2] + alpha * (pos1[k, 2] - pos0[k, 2])
        if types[k] == BOX:
            bound = math.sqrt(shapes[k, 0] ** 2 + shapes[k, 1] ** 2 + shapes[k, 2] ** 2)
        elif types[k] == CAPSULE:
            bound = shapes[k, 0] + shapes[k, 1]
        else:
            bound = shapes[k, 0]
        bound += offset
        gap_x = max(low_x - cx, cx - high_x, 0.0)
        gap_y = max(low_y - cy, cy - high_y, 0.0)
        gap_z = max(low_z - cz, cz - high_z, 0.0)
        if gap_x * gap_x + gap_y * gap_y + gap_z * gap_z > bound * bound:
            continue
        step = alpha - alpha_prev
        sdx = step * (pos1[k, 0] - pos0[k, 0])
        sdy = step * (pos1[k, 1] - pos0[k, 1])
        sdz = step * (pos1[k, 2] - pos0[k, 2])
        mu = frictions[k]
        rot = rotations[k]
        for i in range(x.shape[0]):
            if w[i] == 0.0:
                continue
            px, py, pz = x[i, 0] - cx, x[i, 1] - cy, x[i, 2] - cz
            nx, ny, nz, depth = 0.0, 0.0, 0.0, 0.0
            if types[k] == SPHERE or types[k] == CAPSULE:
                if types[k] == CAPSULE:  # closest point on the segment along the local x axis
                    ax, ay, az = rot[0, 0], rot[1, 0], rot[2, 0]
                    t = px * ax + py * ay + pz * az
                    t = min(max(t, -shapes[k, 1]), shapes[k, 1])
                    px, py, pz = px - t * ax, py - t * ay, pz - t * az
                reach = shapes[k, 0] + offset
                distance_sq = px * px + py * py + pz * pz
                if distance_sq >= reach * reach or distance_sq < 1e-24:
                    continue
                distance = math.sqrt(distance_sq)
                nx, ny, nz, depth = px / distance, py / distance, pz / distance, reach - distance
            elif types[k] == BOX:
                best_axis, best_depth, best_sign = -1, 1e30, 1.0
                for a in range(3):
                    local = px * rot[0, a] + py * rot[1, a] + pz * rot[2, a]
                    depth = shapes[k, a] + offset - abs(local)
                    if depth <= 0.0:
                        best_axis = -1
                        break
                    if depth < best_depth:
                        best_axis, best_depth = a, depth
                        best_sign = 1.0 if local >= 0.0 else -1.0
                if best_axis < 0:
                    continue
                nx = best_sign * rot[0, best_axis]
                ny = best_sign * rot[1, best_axis]
                nz = best_sign * rot[2, best_axis]
                depth = best_depth
            else:
                continue
            bx, by, bz = x[i, 0], x[i, 1], x[i, 2]
            _push_out(x, x_prev, i, nx, ny, nz, depth, mu, sdx, sdy, sdz)
            momentum = inv_dt / w[i]
            reaction[k, 0] -= (x[i, 0] - bx) * momentum
            reaction[k, 1] -= (x[i, 1] - by) * momentum
            reaction[k, 2] -= (x[i, 2] - bz) * momentum


@nb.njit(cache=True, fastmath=FASTMATH)
def collider_penetration(x, w, types, shapes, positions, rotations, table_height):
    """Deepest penetration of a free particle's centre into a collider's body or below the
    table [m] (0 when none penetrates); the contact offset is not counted."""
    deepest = 0.0
    for i in range(x.shape[0]):
        if w[i] == 0.0:
            continue
        deepest = max(deepest, table_height - x[i, 2])
        for k in range(types.shape[0]):
            px = x[i, 0] - positions[k, 0]
            py = x[i, 1] - positions[k, 1]
            pz = x[i, 2] - positions[k, 2]
            rot = rotations[k]
            if types[k] == BOX:
                depth = 1e30
                for a in range(3):
                    local = px * rot[0, a] + py * rot[1, a] + pz * rot[2, a]
                    depth = min(depth, shapes[k, a] - abs(local))
            else:
                if types[k] == CAPSULE:
                    ax, ay, az = rot[0, 0], rot[1, 0], rot[2, 0]
                    t = min(max(px * ax + py * ay + pz * az, -shapes[k, 1]), shapes[k, 1])
                    px, py, pz = px - t * ax, py - t * ay, pz - t * az
                depth = shapes[k, 0] - math.sqrt(px * px + py * py + pz * pz)
            deepest = max(deepest, depth)
    return deepest
