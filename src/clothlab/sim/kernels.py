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
from clothlab.sim.bending import refactorize_if_changed, solve_bending
from clothlab.sim.collision import FASTMATH, project_self_collisions
from clothlab.sim.constraints import (
    limit_strain,
    prepare_denominators,
    project_distances,
    project_distances_xpbd,
    project_tethers,
)
from clothlab.sim.layout import (
    AERO_INTERVAL,
    AIR_DENSITY,
    AIR_VX,
    AIR_VY,
    AIR_VZ,
    BEND_INTERVAL,
    BEND_STIFFNESS,
    COLLISION_DISTANCE,
    COMPRESSION_RATIO,
    DAMPING,
    FINAL_GAP,
    FRAME_DT,
    GRAVITY_X,
    GRAVITY_Y,
    GRAVITY_Z,
    LIFT_SLOPE,
    LIMITER_CORRECTIONS,
    LIMITER_SWEEPS,
    NEEDS_REBUILD,
    NORMAL_COEFFICIENT,
    NUM_ITERATIONS,
    NUM_PAIRS,
    NUM_SUBSTEPS,
    OK,
    PARTICLE_CONTACT,
    SELF_COLLISION,
    SELF_CONTACTS,
    SELF_FRICTION,
    SKIN,
    SKIN_FRICTION,
    STRAIN_LIMITING,
    STRAIN_TOLERANCE,
    THIN_CONTACT,
    THIN_SKIN,
)
from clothlab.sim.pinch import TAUT_FACTOR
from clothlab.sim.pinch_steps import (
    pinch_after_limiter,
    pinch_before_limiter,
    pinch_frame_start,
    pinch_work,
)
from clothlab.sim.stages import (
    frame_status,
    project_bare_supports,
    project_supports,
    rebuild_self_contacts,
)
from clothlab.sim.thin_contact import project_vertex_triangle


@nb.njit(cache=True, fastmath=FASTMATH)
def simulate_env(env, num_frames, state, topology, colliders, scratch, settings):
    """Advances environment ``env`` of the bundles by ``num_frames`` frames.

    Each substep: air (every ``AERO_INTERVAL`` substeps), gravity, damping and prediction;
    the implicit bending step (every ``BEND_INTERVAL`` substeps); table and colliders with
    friction; one constraint sweep and self-contact; long-range attachments to the grippers;
    adaptive strain-limiting sweeps over the edges (alternating direction so corrections travel
    both ways); and the final non-penetration passes (supports with friction, layer order,
    bare supports). The sweep order within a substep is fixed: alternating it between
    substeps makes a resting cloth oscillate with period two.

    Grippers and colliders move linearly from ``grip0``/``col_pos0`` to ``grip1``/``col_pos1``
    over the call. A frame that diverges (:func:`clothlab.sim.stages.frame_status`) is undone,
    ``status`` is set and the environment is frozen until it is reset.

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
    constraints, kinds, triangles = topology.constraints, topology.kinds, topology.triangles
    lam, pairs, counters = scratch.lam[env], scratch.pairs[env], scratch.counters[env]
    x_ref, w, x_prev, dv = scratch.x_ref[env], scratch.w[env], scratch.x_prev[env], scratch.dv[env]
    sides, inv_denominator = scratch.sides[env], scratch.inv_denominator[env]
    inv_compressed = scratch.inv_compressed[env]
    compression_ratio = params[COMPRESSION_RATIO]
    bend_step = scratch.bend_step[env]
    reaction = state.reaction[env]
    num_grippers = grip0.shape[0]
    pinch = pinch_work(state, env)
    collider_reaction = reaction[num_grippers:]
    x_backup, v_backup = scratch.x_backup[env], scratch.v_backup[env]
    num_substeps = int(settings[NUM_SUBSTEPS])
    num_iterations = int(settings[NUM_ITERATIONS])
    aero_interval = int(settings[AERO_INTERVAL])
    contact_model = int(settings[SELF_COLLISION])
    self_collision = contact_model != 0
    thin = contact_model == THIN_CONTACT
    strain_limiting_sweeps = int(settings[STRAIN_LIMITING])
    strain_tolerance = settings[STRAIN_TOLERANCE]
    gravity_x, gravity_y, gravity_z = settings[GRAVITY_X], settings[GRAVITY_Y], settings[GRAVITY_Z]
    num_particles = x.shape[0]
    dt = settings[FRAME_DT] / num_substeps
    damping_factor = math.exp(-params[DAMPING] * dt)
    distance = params[COLLISION_DISTANCE]
    skin_length = settings[THIN_SKIN] if thin else settings[SKIN] * distance
    reach = distance + skin_length
    final_gap = settings[FINAL_GAP] * distance
    total_substeps = num_frames * num_substeps
    use_air = params[NORMAL_COEFFICIENT] > 0.0 or params[SKIN_FRICTION] > 0.0
    bend_stiffness = params[BEND_STIFFNESS]
    bend_interval = int(settings[BEND_INTERVAL])
    if num_substeps % bend_interval != 0:
        bend_interval = 1
    for i in range(num_particles):
        w[i] = 0.0 if attached_to[i] >= 0 else inv_mass[i]
    prepare_denominators(
        w, constraints, kinds, params, compression_ratio, dt, inv_denominator, inv_compressed
    )
    if bend_stiffness > 0.0:
        refactorize_if_changed(w, bend_stiffness, dt * bend_interval, topology, scratch, env)
    shift_x, shift_y, shift_z = 0.0, 0.0, 0.0
    no_friction = np.zeros_like(colliders.friction)
    inv_dt = 1.0 / dt
    for frame in range(num_frames):
        x_backup[:] = x
        v_backup[:] = v
        reaction[:] = 0.0
        limiter_sweeps, limiter_corrections = 0, 0
        if pinch.active:
            pinch_frame_start(state, topology, env, pinch, frame / num_frames)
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
            if bend_stiffness > 0.0:
                if sub % bend_interval == 0:
                    solve_bending(
                        x,
                        w,
                        topology.bend_quads,
                        topology.bend_weights,
                        bend_stiffness,
                        topology.bend_rows,
                        scratch.bend_factor[env],
                        scratch.bend_factor_t[env],
                        1.0 / bend_interval,
                        dv,
                        bend_step,
                    )
                for i in range(num_particles):
                    for k in range(3):
                        x[i, k] += bend_step[i, k]
            project_supports(
                x, x_prev, w, params, colliders, env, alpha, alpha_prev, dt, collider_reaction
            )
            if self_collision and counters[NEEDS_REBUILD] != 0:
                rebuild_self_contacts(
                    x, x_prev, rest_uv, triangles, scratch, env, params, thin, reach
                )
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
                        compression_ratio,
                        dt,
                        iteration % 2 == 1,
                        attached_to,
                        reaction,
                    )
                else:
                    project_distances(
                        x,
                        w,
                        constraints,
                        rest_length,
                        inv_denominator,
                        inv_compressed,
                        len(constraints),
                        False,
                        attached_to,
                        reaction,
                        inv_dt,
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
            project_tethers(x, w, tether_anchors, tether_lengths, reaction, inv_dt)
            # Before strain limiting, so that a taut cloth slides through a pinch instead of
            # being overstretched by its friction.
            if pinch.active:
                pinch_before_limiter(state, env, x_prev, w, pinch, alpha, alpha_prev, dt)
            for sweep in range(strain_limiting_sweeps):
                worst, corrected = limit_strain(
                    x,
                    w,
                    constraints,
                    rest_length,
                    topology.num_edges,
                    sweep % 2 == 0,
                    strain_tolerance,
                    attached_to,
                    reaction,
                    inv_dt,
                )
                limiter_sweeps += 1
                limiter_corrections += corrected
                if worst <= 2.0 * strain_tolerance:
                    break
            if pinch.active:
                pinch_after_limiter(
                    state, topology, env, x_prev, w, pinch, TAUT_FACTOR * strain_tolerance, dt
                )
            # Constraint sweeps may have pushed particles back into supports and through
            # layers: the last word goes to non-penetration. First the supports at the cloth's
            # half thickness, with friction again: the strain limiter moves particles along
            # the surface, and static friction must hold against that too (without it a cloth
            # draped on a sphere creeps off it). Then layer order at a reduced gap, then the
            # bare surfaces of colliders and table, so that a stack pressed thinner than its
            # thickness is compressed, never inverted or pushed through a support.
            project_supports(
                x, x_prev, w, params, colliders, env, alpha, alpha_prev, dt, collider_reaction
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
                project_bare_supports(
                    x,
                    x_prev,
                    w,
                    params,
                    colliders,
                    env,
                    alpha,
                    alpha_prev,
                    no_friction,
                    collider_reaction,
                    inv_dt,
                )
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
        diagnostics[LIMITER_SWEEPS] = limiter_sweeps / num_substeps
        diagnostics[LIMITER_CORRECTIONS] = limiter_corrections / num_substeps
        code = frame_status(
            state, topology, colliders, scratch, settings, env, thin, 0.5 * final_gap, reach
        )
        if code != OK:
            x[:] = x_backup
            v[:] = v_backup
            status[0] = code
            return
