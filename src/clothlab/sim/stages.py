"""Stages of a substep that :func:`clothlab.sim.kernels.simulate_env` calls (compiled).

Each takes the bundles of :mod:`clothlab.sim.bundles` and an environment index, so the
substep reads as a list of stages; their order and its reasons are documented there.
"""

from __future__ import annotations

import math

import numba as nb

from clothlab.sim.collision import FASTMATH, build_pair_list
from clothlab.sim.contacts import collider_penetration, project_colliders, project_table
from clothlab.sim.layout import (
    BELT_VX,
    BELT_VY,
    CONTACT_CELL,
    CONTACT_OFFSET,
    CROSSED_FRAMES,
    CROSSING_PATIENCE,
    EXCLUSION_DISTANCE,
    FRICTION,
    INVERSIONS,
    LAYERS_CROSSED,
    MAX_PENETRATION,
    MAX_SPEED,
    MAX_SPEED_LIMIT,
    MAX_STRAIN,
    MAX_STRAIN_LIMIT,
    NEEDS_REBUILD,
    NOT_FINITE,
    NUM_PAIRS,
    OK,
    OVERSTRETCHED,
    PAIRS_DROPPED,
    PENETRATED,
    REBUILDS,
    STRAIN_WARNING,
    STRAINED_FRAMES,
    TABLE_HEIGHT,
    TOO_FAST,
)
from clothlab.sim.thin_contact import build_vertex_triangle_pairs, count_inversions

# Penetration of a collider deeper than this at the end of a frame is flagged [m]; the table
# is never penetrated (it has the last word).
PENETRATION_TOLERANCE = 1e-4


@nb.njit(cache=True, fastmath=FASTMATH)
def project_supports(x, x_prev, w, params, colliders, env, alpha, alpha_prev, dt, reaction):
    """Table, then colliders, at half the cloth's thickness, with friction; the impulses on
    the colliders are added to ``reaction`` (one row per collider) [N s]."""
    project_table(
        x,
        x_prev,
        w,
        params[TABLE_HEIGHT] + params[CONTACT_OFFSET],
        params[FRICTION],
        params[BELT_VX] * dt,
        params[BELT_VY] * dt,
    )
    if colliders.types.shape[0] > 0:
        project_colliders(
            x,
            x_prev,
            w,
            params[CONTACT_OFFSET],
            colliders.types,
            colliders.shapes[env],
            colliders.pos0[env],
            colliders.pos1[env],
            colliders.rotations[env],
            colliders.friction,
            alpha,
            alpha_prev,
            reaction,
            1.0 / dt,
        )


@nb.njit(cache=True, fastmath=FASTMATH)
def project_bare_supports(
    x, x_prev, w, params, colliders, env, alpha, alpha_prev, no_friction, reaction, inv_dt
):
    """Colliders' bodies, then the table plane, without offset or friction: the last word
    (impulses on the colliders added to ``reaction`` [N s])."""
    if colliders.types.shape[0] > 0:
        project_colliders(
            x,
            x_prev,
            w,
            0.0,
            colliders.types,
            colliders.shapes[env],
            colliders.pos0[env],
            colliders.pos1[env],
            colliders.rotations[env],
            no_friction,
            alpha,
            alpha_prev,
            reaction,
            inv_dt,
        )
    project_table(x, x_prev, w, params[TABLE_HEIGHT], 0.0, 0.0, 0.0)


@nb.njit(cache=True, fastmath=FASTMATH)
def rebuild_self_contacts(x, x_prev, rest_uv, triangles, scratch, env, params, thin, reach):
    """Lists the self-contact pairs within ``reach`` [m] anew (vertex-triangle pairs for thin
    contact, particle pairs otherwise) and updates the list's counters."""
    counters = scratch.counters[env]
    if thin:
        n, dropped = build_vertex_triangle_pairs(
            x,
            x_prev,
            triangles,
            rest_uv,
            reach,
            params[EXCLUSION_DISTANCE],
            params[CONTACT_CELL],
            scratch.cell_start[env],
            scratch.cell_items[env],
            scratch.cell_coords[env],
            scratch.pairs[env],
            scratch.sides[env],
        )
    else:
        n, dropped = build_pair_list(
            x,
            rest_uv,
            reach,
            params[EXCLUSION_DISTANCE],
            scratch.cell_start[env],
            scratch.cell_items[env],
            scratch.cell_coords[env],
            scratch.pairs[env],
        )
    counters[NUM_PAIRS] = n
    counters[PAIRS_DROPPED] = max(counters[PAIRS_DROPPED], dropped)
    counters[NEEDS_REBUILD] = 0
    counters[REBUILDS] += 1


@nb.njit(cache=True, fastmath=FASTMATH)
def _motion_status(x, v, constraints, rest_length, max_speed, max_strain, diagnostics):
    """Non-finite values, speed and edge strain: a divergence code; records the peaks."""
    peak_speed_sq = 0.0
    for i in range(x.shape[0]):
        for k in range(3):
            if not (math.isfinite(x[i, k]) and math.isfinite(v[i, k])):
                return NOT_FINITE
        peak_speed_sq = max(peak_speed_sq, v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
    peak_strain = 0.0
    for c in range(constraints.shape[0]):
        i, j = constraints[c, 0], constraints[c, 1]
        length = math.sqrt(
            (x[i, 0] - x[j, 0]) ** 2 + (x[i, 1] - x[j, 1]) ** 2 + (x[i, 2] - x[j, 2]) ** 2
        )
        peak_strain = max(peak_strain, (length - rest_length[c]) / rest_length[c])
    diagnostics[MAX_STRAIN] = peak_strain
    diagnostics[MAX_SPEED] = math.sqrt(peak_speed_sq)
    if diagnostics[MAX_SPEED] > max_speed:
        return TOO_FAST
    if peak_strain > max_strain:
        return OVERSTRETCHED
    return OK


@nb.njit(cache=True, fastmath=FASTMATH)
def frame_status(state, topology, colliders, scratch, settings, env, thin, crossing_gap, reach):
    """The divergence code of the frame just simulated (``OK`` if none) with its diagnostics:
    non-finite values, speed, strain, penetration of a collider's body, and layer crossings
    deeper than ``crossing_gap`` [m] that have lasted longer than the patience."""
    x, v, w = state.x[env], state.v[env], scratch.w[env]
    params, diagnostics, counters = state.params[env], state.diagnostics[env], scratch.counters[env]
    code = _motion_status(
        x,
        v,
        topology.constraints,
        state.rest_length[env],
        settings[MAX_SPEED_LIMIT],
        settings[MAX_STRAIN_LIMIT],
        diagnostics,
    )
    if diagnostics[MAX_STRAIN] > settings[STRAIN_WARNING]:
        counters[STRAINED_FRAMES] += 1
    if code == OK and colliders.types.shape[0] > 0:
        depth = collider_penetration(
            x,
            w,
            colliders.types,
            colliders.shapes[env],
            colliders.pos1[env],
            colliders.rotations[env],
            params[TABLE_HEIGHT],
        )
        diagnostics[MAX_PENETRATION] = depth
        if depth > PENETRATION_TOLERANCE:
            code = PENETRATED
    if code == OK and thin:
        crossed = count_inversions(
            x,
            topology.triangles,
            scratch.pairs[env],
            scratch.sides[env],
            counters[NUM_PAIRS],
            crossing_gap,
            reach,
        )
        diagnostics[INVERSIONS] = crossed
        # A crossing the contact has not undone within the patience is flagged: brief
        # crossings at sharp creases and corners are pushed back within a few frames.
        counters[CROSSED_FRAMES] = counters[CROSSED_FRAMES] + 1 if crossed > 0 else 0
        if counters[CROSSED_FRAMES] > settings[CROSSING_PATIENCE]:
            code = LAYERS_CROSSED
    return code
