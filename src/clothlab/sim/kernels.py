"""The fused XPBD frame kernel: everything one environment does in one call (compiled).

One call advances every environment of a batch by ``num_frames`` frames, environments in
parallel (``prange``), each environment's substeps serial. Within an environment the distance
constraints are swept in graph-colour order, so a backend that solves each colour in parallel
(a GPU) computes the same Gauss-Seidel iterate as this one.

Per-environment scalars and solver settings are laid out as in :mod:`clothlab.sim.layout`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from clothlab.sim.aero import apply_air
from clothlab.sim.bending import factorize, solve_bending
from clothlab.sim.collision import FASTMATH, build_pair_list, project_self_collisions
from clothlab.sim.constraints import (
    limit_strain,
    prepare_denominators,
    project_distances,
    project_distances_xpbd,
    project_tethers,
)
from clothlab.sim.contacts import collider_penetration, project_colliders, project_table
from clothlab.sim.layout import (
    AERO_INTERVAL,
    AIR_DENSITY,
    AIR_VX,
    AIR_VY,
    AIR_VZ,
    BELT_VX,
    BELT_VY,
    BEND_INTERVAL,
    BEND_STIFFNESS,
    COLLISION_DISTANCE,
    CONTACT_CELL,
    CONTACT_OFFSET,
    CROSSED_FRAMES,
    CROSSING_PATIENCE,
    DAMPING,
    EXCLUSION_DISTANCE,
    FINAL_GAP,
    FRAME_DT,
    FRICTION,
    GRAVITY_X,
    GRAVITY_Y,
    GRAVITY_Z,
    INVERSIONS,
    LAYERS_CROSSED,
    LIFT_SLOPE,
    MAX_PENETRATION,
    MAX_SPEED,
    MAX_SPEED_LIMIT,
    MAX_STRAIN,
    MAX_STRAIN_LIMIT,
    NEEDS_REBUILD,
    NORMAL_COEFFICIENT,
    NOT_FINITE,
    NUM_ITERATIONS,
    NUM_PAIRS,
    NUM_SUBSTEPS,
    OK,
    OVERSTRETCHED,
    PAIRS_DROPPED,
    PARTICLE_CONTACT,
    PENETRATED,
    REBUILDS,
    SELF_COLLISION,
    SELF_CONTACTS,
    SELF_FRICTION,
    SKIN,
    SKIN_FRICTION,
    STRAIN_LIMITING,
    STRAIN_TOLERANCE,
    TABLE_HEIGHT,
    THIN_CONTACT,
    THIN_SKIN,
    TOO_FAST,
)
from clothlab.sim.thin_contact import (
    build_vertex_triangle_pairs,
    count_inversions,
    project_vertex_triangle,
)

# Penetration of a collider deeper than this at the end of a frame is flagged [m]; the table
# is never penetrated (it has the last word).
PENETRATION_TOLERANCE = 1e-4


@nb.njit(cache=True, fastmath=FASTMATH)
def _check_divergence(x, v, constraints, rest_length, max_speed, max_strain, diagnostics):
    """Returns a divergence code and records the frame's peak edge strain and speed."""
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
def _refactorize_if_changed(w, stiffness, dt, topology, factor, factor_t, scratch, env):
    """Factorizes the implicit bending system again if the held particles, the stiffness or
    the substep changed since the last factorization of this environment."""
    w_factored, key = scratch.w_factored[env], scratch.factored_for[env]
    changed = key[0] != stiffness or key[1] != dt
    for i in range(w.shape[0]):
        if w[i] != w_factored[i]:
            changed = True
            break
    if not changed:
        return
    factorize(topology.bend_band, topology.bend_order, w, stiffness, dt, factor, factor_t)
    w_factored[:] = w
    key[0] = stiffness
    key[1] = dt


@nb.njit(cache=True, fastmath=FASTMATH)
def simulate_env(env, num_frames, state, topology, colliders, scratch, settings):
    """Advances environment ``env`` of the bundles by ``num_frames`` frames.

    Each substep: aerodynamic drag (every ``AERO_INTERVAL`` substeps), prediction, contacts
    with friction, one constraint sweep with self-collision, long-range attachments to the
    grippers, adaptive strain-limiting sweeps over the edges (the first ``num_edges``
    constraints; alternating direction so corrections travel both ways), and a final
    frictionless contact projection. The sweep order within a substep is fixed: alternating
    it between substeps makes a resting cloth oscillate with period two.

    Grippers and colliders move linearly from ``grip0``/``col_pos0`` to ``grip1``/``col_pos1``
    over the call. A frame that produces non-finite values, a particle faster than
    ``settings[MAX_SPEED_LIMIT]`` or an edge strained beyond ``settings[MAX_STRAIN_LIMIT]`` is
    undone, ``status`` is set and the environment is frozen until it is reset.

    Args:
        env: Index of the environment in the bundles.
        num_frames: Frames of ``settings[FRAME_DT]`` seconds.
        state: :class:`clothlab.sim.bundles.State`.
        topology: :class:`clothlab.sim.bundles.Topology`.
        colliders: :class:`clothlab.sim.bundles.Colliders`.
        scratch: :class:`clothlab.sim.bundles.Scratch`.
        settings: Solver settings vector (``layout``), shape (NUM_SETTINGS,).
    """
    status = state.status[env : env + 1]
    if status[0] != OK:
        return
    x, v, inv_mass = state.x[env], state.v[env], state.inv_mass[env]
    rest_uv, rest_length = state.rest_uv[env], state.rest_length[env]
    attached_to, attach_offset = state.attached_to[env], state.attach_offset[env]
    tether_anchors, tether_lengths = state.tether_anchors[env], state.tether_lengths[env]
    grip0, grip1 = state.grip0[env], state.grip1[env]
    params, diagnostics = state.params[env], state.diagnostics[env]
    constraints, kinds = topology.constraints, topology.kinds
    num_edges = topology.num_edges
    col_types, col_friction = colliders.types, colliders.friction
    col_shapes, col_rot = colliders.shapes[env], colliders.rotations[env]
    col_pos0, col_pos1 = colliders.pos0[env], colliders.pos1[env]
    lam, pairs, counters = scratch.lam[env], scratch.pairs[env], scratch.counters[env]
    x_ref, w, x_prev, dv = scratch.x_ref[env], scratch.w[env], scratch.x_prev[env], scratch.dv[env]
    cell_start, cell_items = scratch.cell_start[env], scratch.cell_items[env]
    cell_coords, inv_denominator = scratch.cell_coords[env], scratch.inv_denominator[env]
    x_backup, v_backup = scratch.x_backup[env], scratch.v_backup[env]
    frame_dt = settings[FRAME_DT]
    num_substeps = int(settings[NUM_SUBSTEPS])
    num_iterations = int(settings[NUM_ITERATIONS])
    aero_interval = int(settings[AERO_INTERVAL])
    contact_model = int(settings[SELF_COLLISION])
    self_collision = contact_model != 0
    thin = contact_model == THIN_CONTACT
    strain_limiting_sweeps = int(settings[STRAIN_LIMITING])
    strain_tolerance = settings[STRAIN_TOLERANCE]
    skin = settings[SKIN]
    gravity_x, gravity_y, gravity_z = settings[GRAVITY_X], settings[GRAVITY_Y], settings[GRAVITY_Z]
    num_particles = x.shape[0]
    num_constraints = constraints.shape[0]
    dt = frame_dt / num_substeps
    damping_factor = math.exp(-params[DAMPING] * dt)
    distance = params[COLLISION_DISTANCE]
    sides, triangles = scratch.sides[env], topology.triangles
    if thin:
        skin_length = settings[THIN_SKIN]
    else:
        skin_length = skin * distance
    reach = distance + skin_length
    final_gap = settings[FINAL_GAP] * distance
    table_height = params[TABLE_HEIGHT]
    support_height = params[TABLE_HEIGHT] + params[CONTACT_OFFSET]
    total_substeps = num_frames * num_substeps
    use_air = params[NORMAL_COEFFICIENT] > 0.0 or params[SKIN_FRICTION] > 0.0
    bend_quads, bend_weights = topology.bend_quads, topology.bend_weights
    bend_stiffness = params[BEND_STIFFNESS]
    bend_factor, bend_factor_t = scratch.bend_factor[env], scratch.bend_factor_t[env]
    for i in range(num_particles):
        w[i] = 0.0 if attached_to[i] >= 0 else inv_mass[i]
    prepare_denominators(w, constraints, kinds, params, dt, inv_denominator)
    bend_interval = int(settings[BEND_INTERVAL])
    if num_substeps % bend_interval != 0:
        bend_interval = 1
    if bend_stiffness > 0.0:
        _refactorize_if_changed(
            w,
            bend_stiffness,
            dt * bend_interval,
            topology,
            bend_factor,
            bend_factor_t,
            scratch,
            env,
        )
    shift_x, shift_y, shift_z = 0.0, 0.0, 0.0
    no_friction = np.zeros_like(col_friction)
    for frame in range(num_frames):
        x_backup[:] = x
        v_backup[:] = v
        for sub in range(num_substeps):
            step_index = frame * num_substeps + sub
            alpha = (step_index + 1) / total_substeps
            alpha_prev = step_index / total_substeps
            if use_air and sub % aero_interval == 0:
                apply_air(
                    x,
                    v,
                    w,
                    triangles,
                    settings[AIR_DENSITY],
                    params[NORMAL_COEFFICIENT],
                    params[LIFT_SLOPE],
                    params[SKIN_FRICTION],
                    params[AIR_VX],
                    params[AIR_VY],
                    params[AIR_VZ],
                    dt * min(aero_interval, num_substeps - sub),
                    dv,
                )
            for i in range(num_particles):
                x_prev[i, 0], x_prev[i, 1], x_prev[i, 2] = x[i, 0], x[i, 1], x[i, 2]
                g = attached_to[i]
                if g >= 0:
                    for k in range(3):
                        x[i, k] = (
                            grip0[g, k] + alpha * (grip1[g, k] - grip0[g, k]) + attach_offset[i, k]
                        )
                elif w[i] > 0.0:
                    v[i, 0] = (v[i, 0] + gravity_x * dt) * damping_factor
                    v[i, 1] = (v[i, 1] + gravity_y * dt) * damping_factor
                    v[i, 2] = (v[i, 2] + gravity_z * dt) * damping_factor
                    for k in range(3):
                        x[i, k] += v[i, k] * dt
            if bend_stiffness > 0.0 and sub % bend_interval == 0:
                solve_bending(
                    x,
                    w,
                    bend_quads,
                    bend_weights,
                    bend_stiffness,
                    topology.bend_rows,
                    bend_factor,
                    bend_factor_t,
                    1.0 / bend_interval,
                    dv,
                )
            project_table(
                x,
                x_prev,
                w,
                support_height,
                params[FRICTION],
                params[BELT_VX] * dt,
                params[BELT_VY] * dt,
            )
            if col_types.shape[0] > 0:
                project_colliders(
                    x,
                    x_prev,
                    w,
                    params[CONTACT_OFFSET],
                    col_types,
                    col_shapes,
                    col_pos0,
                    col_pos1,
                    col_rot,
                    col_friction,
                    alpha,
                    alpha_prev,
                )
            if self_collision and counters[NEEDS_REBUILD] != 0:
                if thin:
                    n, dropped = build_vertex_triangle_pairs(
                        x,
                        x_prev,
                        triangles,
                        rest_uv,
                        reach,
                        params[EXCLUSION_DISTANCE],
                        params[CONTACT_CELL],
                        cell_start,
                        cell_items,
                        cell_coords,
                        pairs,
                        sides,
                    )
                else:
                    n, dropped = build_pair_list(
                        x,
                        rest_uv,
                        reach,
                        params[EXCLUSION_DISTANCE],
                        cell_start,
                        cell_items,
                        cell_coords,
                        pairs,
                    )
                counters[NUM_PAIRS] = n
                counters[PAIRS_DROPPED] = max(counters[PAIRS_DROPPED], dropped)
                counters[NEEDS_REBUILD] = 0
                counters[REBUILDS] += 1
                x_ref[:] = x
                shift_x, shift_y, shift_z = 0.0, 0.0, 0.0
            if num_iterations > 1:
                lam[:] = 0.0
            for iteration in range(num_iterations):
                if num_iterations > 1:
                    project_distances_xpbd(
                        x,
                        w,
                        constraints,
                        kinds,
                        rest_length,
                        lam,
                        params,
                        dt,
                        iteration % 2 == 1,
                    )
                else:
                    project_distances(
                        x, w, constraints, rest_length, inv_denominator, num_constraints, False
                    )
                if thin:
                    diagnostics[SELF_CONTACTS] = project_vertex_triangle(
                        x,
                        x_prev,
                        w,
                        triangles,
                        pairs,
                        sides,
                        counters[NUM_PAIRS],
                        distance,
                        reach,
                        params[SELF_FRICTION],
                        False,
                    )
                elif contact_model == PARTICLE_CONTACT:
                    diagnostics[SELF_CONTACTS] = project_self_collisions(
                        x, x_prev, w, pairs, counters[NUM_PAIRS], distance, params[SELF_FRICTION]
                    )
            project_tethers(x, w, tether_anchors, tether_lengths)
            for sweep in range(strain_limiting_sweeps):
                worst = limit_strain(
                    x,
                    w,
                    constraints,
                    rest_length,
                    num_edges,
                    sweep % 2 == 0,
                    strain_tolerance,
                )
                if worst <= 2.0 * strain_tolerance:
                    break
            # Constraint sweeps may have pushed particles back into supports and through
            # layers: the last word goes to non-penetration. First the supports at the cloth's
            # half thickness, with friction again: the strain limiter moves particles along
            # the surface, and static friction must hold against that too (without it a cloth
            # draped on a sphere creeps off it). Then layer order at a reduced gap, then the
            # bare surfaces of colliders and table, so that a stack pressed thinner than its
            # thickness is compressed, never inverted or pushed through a support.
            project_table(
                x,
                x_prev,
                w,
                support_height,
                params[FRICTION],
                params[BELT_VX] * dt,
                params[BELT_VY] * dt,
            )
            if col_types.shape[0] > 0:
                project_colliders(
                    x,
                    x_prev,
                    w,
                    params[CONTACT_OFFSET],
                    col_types,
                    col_shapes,
                    col_pos0,
                    col_pos1,
                    col_rot,
                    col_friction,
                    alpha,
                    alpha_prev,
                )
            if thin:
                project_vertex_triangle(
                    x,
                    x_prev,
                    w,
                    triangles,
                    pairs,
                    sides,
                    counters[NUM_PAIRS],
                    final_gap,
                    reach,
                    0.0,
                    True,
                )
                if col_types.shape[0] > 0:
                    project_colliders(
                        x,
                        x_prev,
                        w,
                        0.0,
                        col_types,
                        col_shapes,
                        col_pos0,
                        col_pos1,
                        col_rot,
                        no_friction,
                        alpha,
                        alpha_prev,
                    )
                project_table(x, x_prev, w, table_height, 0.0, 0.0, 0.0)
            inv_dt = 1.0 / dt
            # Verlet-list validity: relative displacement of any two particles since the list
            # was built is at most twice the largest deviation from any common shift.
            sum_x, sum_y, sum_z, deviation_sq = 0.0, 0.0, 0.0, 0.0
            for i in range(num_particles):
                for k in range(3):
                    v[i, k] = (x[i, k] - x_prev[i, k]) * inv_dt
                if self_collision:
                    ox = x[i, 0] - x_ref[i, 0]
                    oy = x[i, 1] - x_ref[i, 1]
                    oz = x[i, 2] - x_ref[i, 2]
                    sum_x += ox
                    sum_y += oy
                    sum_z += oz
                    deviation_sq = max(
                        deviation_sq,
                        (ox - shift_x) ** 2 + (oy - shift_y) ** 2 + (oz - shift_z) ** 2,
                    )
            if self_collision:
                shift_x = sum_x / num_particles
                shift_y = sum_y / num_particles
                shift_z = sum_z / num_particles
                if 2.0 * math.sqrt(deviation_sq) > skin_length:
                    counters[NEEDS_REBUILD] = 1
        code = _check_divergence(
            x,
            v,
            constraints,
            rest_length,
            settings[MAX_SPEED_LIMIT],
            settings[MAX_STRAIN_LIMIT],
            diagnostics,
        )
        if code == OK and col_types.shape[0] > 0:
            depth = collider_penetration(
                x, w, col_types, col_shapes, col_pos1, col_rot, table_height
            )
            diagnostics[MAX_PENETRATION] = depth
            if depth > PENETRATION_TOLERANCE:
                code = PENETRATED
        if code == OK and thin:
            crossed = count_inversions(
                x, triangles, pairs, sides, counters[NUM_PAIRS], 0.5 * final_gap, reach
            )
            diagnostics[INVERSIONS] = crossed
            # A crossing the contact has not undone within the patience is flagged: brief
            # crossings at sharp creases and corners are pushed back within a few frames.
            counters[CROSSED_FRAMES] = counters[CROSSED_FRAMES] + 1 if crossed > 0 else 0
            if counters[CROSSED_FRAMES] > settings[CROSSING_PATIENCE]:
                code = LAYERS_CROSSED
        if code != OK:
            x[:] = x_backup
            v[:] = v_backup
            status[0] = code
            return
