"""The fused XPBD frame kernel: everything one environment does in one call (compiled).

One call advances every environment of a batch by ``num_frames`` frames, environments in
parallel (``prange``), each environment's substeps serial. Within an environment the distance
constraints are swept in graph-colour order, so a backend that solves each colour in parallel
(a GPU) computes the same Gauss-Seidel iterate as this one.

Per-environment scalars live in one ``params`` row (columns below) so that the kernel signature
stays the same when parameters are added.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from clothlab.sim.collision import FASTMATH, build_pair_list, project_self_collisions
from clothlab.sim.contacts import project_colliders, project_table

# Columns of the per-environment parameter table, shape (num_envs, NUM_PARAMS).
STRETCH_COMPLIANCE, SHEAR_COMPLIANCE, BEND_COMPLIANCE = 0, 1, 2
DAMPING, FRICTION, SELF_FRICTION = 3, 4, 5
DRAG, TANGENTIAL_DRAG = 6, 7
CONTACT_OFFSET, TABLE_HEIGHT, BELT_VX, BELT_VY = 8, 9, 10, 11
COLLISION_DISTANCE, EXCLUSION_DISTANCE = 12, 13
NUM_PARAMS = 14

# Columns of the per-environment integer bookkeeping, shape (num_envs, NUM_COUNTERS).
NUM_PAIRS, PAIRS_DROPPED, NEEDS_REBUILD, REBUILDS = 0, 1, 2, 3
NUM_COUNTERS = 4

# Divergence codes in ``status``.
OK, NOT_FINITE, TOO_FAST, OVERSTRETCHED = 0, 1, 2, 3

# Columns of the per-environment diagnostics, shape (num_envs, NUM_DIAGNOSTICS).
MAX_STRAIN, MAX_SPEED = 0, 1
NUM_DIAGNOSTICS = 2

# Entries of the solver settings vector shared by all environments, shape (NUM_SETTINGS,).
FRAME_DT, NUM_SUBSTEPS, NUM_ITERATIONS, AERO_INTERVAL = 0, 1, 2, 3
GRAVITY_X, GRAVITY_Y, GRAVITY_Z, AIR_DENSITY = 4, 5, 6, 7
SELF_COLLISION, SKIN, STRAIN_LIMITING, MAX_SPEED_LIMIT, MAX_STRAIN_LIMIT = 8, 9, 10, 11, 12
STRAIN_TOLERANCE = 13
NUM_SETTINGS = 14

# Constraint kinds (rows of the compliance columns above).
STRETCH, SHEAR, BEND = 0, 1, 2


@nb.njit(cache=True, fastmath=FASTMATH)
def _apply_drag(x, v, w, triangles, air_density, drag, tangential_drag, dt, dv):
    """Adds the aerodynamic drag of each triangle (air at rest) to the velocities."""
    dv[:] = 0.0
    for t in range(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        e1x, e1y, e1z = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2]
        e2x, e2y, e2z = x[c, 0] - x[a, 0], x[c, 1] - x[a, 1], x[c, 2] - x[a, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        twice_area = math.sqrt(nx * nx + ny * ny + nz * nz)
        if twice_area < 1e-14:
            continue
        nx, ny, nz = nx / twice_area, ny / twice_area, nz / twice_area
        vx = (v[a, 0] + v[b, 0] + v[c, 0]) / 3.0
        vy = (v[a, 1] + v[b, 1] + v[c, 1]) / 3.0
        vz = (v[a, 2] + v[b, 2] + v[c, 2]) / 3.0
        vn = vx * nx + vy * ny + vz * nz
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        vt = math.sqrt(tx * tx + ty * ty + tz * tz)
        scale = 0.25 * air_density * twice_area  # 0.5 * rho * area
        fn = -scale * drag * vn * abs(vn)
        ft = -scale * tangential_drag * vt
        fx = (fn * nx + ft * tx) / 3.0
        fy = (fn * ny + ft * ty) / 3.0
        fz = (fn * nz + ft * tz) / 3.0
        for k in (a, b, c):
            dv[k, 0] += fx * w[k] * dt
            dv[k, 1] += fy * w[k] * dt
            dv[k, 2] += fz * w[k] * dt
    for i in range(x.shape[0]):
        # Drag may slow a particle down but never reverse it (explicit-drag stability).
        speed_sq = v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2
        change_sq = dv[i, 0] ** 2 + dv[i, 1] ** 2 + dv[i, 2] ** 2
        if change_sq > speed_sq and change_sq > 0.0:
            s = math.sqrt(speed_sq / change_sq)
            dv[i, 0] *= s
            dv[i, 1] *= s
            dv[i, 2] *= s
        v[i, 0] += dv[i, 0]
        v[i, 1] += dv[i, 1]
        v[i, 2] += dv[i, 2]


@nb.njit(cache=True, fastmath=FASTMATH)
def _prepare_denominators(w, constraints, kinds, params, dt, inv_denominator):
    """``1 / (w_i + w_j + compliance / dt^2)`` per constraint; 0 where both ends are fixed."""
    inv_dt_sq = 1.0 / (dt * dt)
    for c in range(constraints.shape[0]):
        denominator = w[constraints[c, 0]] + w[constraints[c, 1]]
        inv_denominator[c] = 0.0
        if denominator > 0.0:
            inv_denominator[c] = 1.0 / (denominator + params[kinds[c]] * inv_dt_sq)


@nb.njit(cache=True, fastmath=FASTMATH)
def _project_distances(x, w, constraints, rest_length, inv_denominator, stop, reverse):
    """One Gauss-Seidel sweep over constraints ``[0, stop)``, forwards or backwards.

    With one iteration per substep the XPBD multiplier starts at zero, so the update is
    ``dlambda = -C / (w_i + w_j + alpha / dt^2)`` and no multipliers need storing.
    """
    for step in range(stop):
        c = stop - 1 - step if reverse else step
        i, j = constraints[c, 0], constraints[c, 1]
        dx, dy, dz = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
        length_sq = dx * dx + dy * dy + dz * dz
        if length_sq < 1e-24:
            continue
        # dlambda / length, with one division: (rest / length - 1) / (w_sum + alpha~)
        s = (rest_length[c] / math.sqrt(length_sq) - 1.0) * inv_denominator[c]
        x[i, 0] += w[i] * s * dx
        x[i, 1] += w[i] * s * dy
        x[i, 2] += w[i] * s * dz
        x[j, 0] -= w[j] * s * dx
        x[j, 1] -= w[j] * s * dy
        x[j, 2] -= w[j] * s * dz


@nb.njit(cache=True, fastmath=FASTMATH)
def _limit_strain(x, w, constraints, rest_length, stop, reverse, tolerance):
    """Shortens edges ``[0, stop)`` stretched beyond ``(1 + tolerance)`` times their rest length
    back to that limit (unilateral strain limiting, Provot 1995); compressed edges are left to
    bending and contact. Returns the largest strain found before correction."""
    worst = 0.0
    limit_factor = 1.0 + tolerance
    for step in range(stop):
        c = stop - 1 - step if reverse else step
        i, j = constraints[c, 0], constraints[c, 1]
        w_sum = w[i] + w[j]
        if w_sum == 0.0:
            continue
        dx, dy, dz = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        limit = rest_length[c] * limit_factor
        if length <= limit:
            continue
        worst = max(worst, length / rest_length[c] - 1.0)
        s = (limit / length - 1.0) / w_sum
        x[i, 0] += w[i] * s * dx
        x[i, 1] += w[i] * s * dy
        x[i, 2] += w[i] * s * dz
        x[j, 0] -= w[j] * s * dx
        x[j, 1] -= w[j] * s * dy
        x[j, 2] -= w[j] * s * dz
    return worst


@nb.njit(cache=True, fastmath=FASTMATH)
def _project_distances_xpbd(x, w, constraints, kinds, rest_length, lam, params, dt, reverse):
    """A sweep that accumulates XPBD multipliers ``lam``, for several iterations per substep."""
    inv_dt_sq = 1.0 / (dt * dt)
    count = constraints.shape[0]
    for step in range(count):
        c = count - 1 - step if reverse else step
        i, j = constraints[c, 0], constraints[c, 1]
        w_sum = w[i] + w[j]
        if w_sum == 0.0:
            continue
        dx, dy, dz = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        if length < 1e-12:
            continue
        alpha = params[kinds[c]] * inv_dt_sq
        d_lambda = (rest_length[c] - length - alpha * lam[c]) / (w_sum + alpha)
        lam[c] += d_lambda
        s = d_lambda / length
        x[i, 0] += w[i] * s * dx
        x[i, 1] += w[i] * s * dy
        x[i, 2] += w[i] * s * dz
        x[j, 0] -= w[j] * s * dx
        x[j, 1] -= w[j] * s * dy
        x[j, 2] -= w[j] * s * dz


@nb.njit(cache=True, fastmath=FASTMATH)
def _project_tethers(x, w, anchors, lengths):
    """Long-range attachments (Kim et al., "Long Range Attachments", SCA 2012).

    A free particle may be no farther from a grasped anchor particle than its geodesic rest
    distance. This unilateral constraint carries the weight of a hanging cloth in one step,
    which a local Gauss-Seidel sweep would need as many iterations as the cloth has rows for.

    Args:
        x: Positions [m], shape (P, 3), modified in place.
        w: Effective inverse masses, shape (P,).
        anchors: Anchor particle per gripper or -1, shape (G,).
        lengths: Maximum distance of each particle from each anchor [m], shape (G, P).
    """
    for g in range(anchors.shape[0]):
        a = anchors[g]
        if a < 0:
            continue
        for i in range(x.shape[0]):
            if w[i] == 0.0:
                continue
            dx, dy, dz = x[i, 0] - x[a, 0], x[i, 1] - x[a, 1], x[i, 2] - x[a, 2]
            distance_sq = dx * dx + dy * dy + dz * dz
            limit = lengths[g, i]
            if distance_sq <= limit * limit:
                continue
            s = limit / math.sqrt(distance_sq) - 1.0
            x[i, 0] += s * dx
            x[i, 1] += s * dy
            x[i, 2] += s * dz


@nb.njit(cache=True, fastmath=FASTMATH)
def _check_divergence(x, v, constraints, kinds, rest_length, max_speed, max_strain, diagnostics):
    """Returns a divergence code and records the frame's peak edge strain and speed."""
    peak_speed_sq = 0.0
    for i in range(x.shape[0]):
        for k in range(3):
            if not (math.isfinite(x[i, k]) and math.isfinite(v[i, k])):
                return NOT_FINITE
        peak_speed_sq = max(peak_speed_sq, v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
    peak_strain = 0.0
    for c in range(constraints.shape[0]):
        if kinds[c] == BEND:
            continue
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
def simulate_env(
    num_frames,
    x,
    v,
    inv_mass,
    rest_uv,
    rest_length,
    lam,
    constraints,
    kinds,
    num_edges,
    triangles,
    attached_to,
    attach_offset,
    tether_anchors,
    tether_lengths,
    grip0,
    grip1,
    col_types,
    col_shapes,
    col_pos0,
    col_pos1,
    col_rot,
    col_friction,
    params,
    settings,
    pairs,
    counters,
    x_ref,
    cell_start,
    cell_items,
    cell_coords,
    w,
    inv_denominator,
    x_prev,
    dv,
    x_backup,
    v_backup,
    status,
    diagnostics,
):
    """Advances one environment by ``num_frames`` frames; arguments are that environment's rows.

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
    """
    if status[0] != OK:
        return
    frame_dt = settings[FRAME_DT]
    num_substeps = int(settings[NUM_SUBSTEPS])
    num_iterations = int(settings[NUM_ITERATIONS])
    aero_interval = int(settings[AERO_INTERVAL])
    self_collision = settings[SELF_COLLISION] != 0.0
    strain_limiting_sweeps = int(settings[STRAIN_LIMITING])
    strain_tolerance = settings[STRAIN_TOLERANCE]
    skin = settings[SKIN]
    gravity_x, gravity_y, gravity_z = settings[GRAVITY_X], settings[GRAVITY_Y], settings[GRAVITY_Z]
    num_particles = x.shape[0]
    num_constraints = constraints.shape[0]
    dt = frame_dt / num_substeps
    damping_factor = math.exp(-params[DAMPING] * dt)
    distance = params[COLLISION_DISTANCE]
    support_height = params[TABLE_HEIGHT] + params[CONTACT_OFFSET]
    total_substeps = num_frames * num_substeps
    use_drag = params[DRAG] > 0.0 or params[TANGENTIAL_DRAG] > 0.0
    for i in range(num_particles):
        w[i] = 0.0 if attached_to[i] >= 0 else inv_mass[i]
    _prepare_denominators(w, constraints, kinds, params, dt, inv_denominator)
    shift_x, shift_y, shift_z = 0.0, 0.0, 0.0
    no_friction = np.zeros_like(col_friction)
    for frame in range(num_frames):
        x_backup[:] = x
        v_backup[:] = v
        for sub in range(num_substeps):
            step_index = frame * num_substeps + sub
            alpha = (step_index + 1) / total_substeps
            alpha_prev = step_index / total_substeps
            if use_drag and sub % aero_interval == 0:
                _apply_drag(
                    x,
                    v,
                    w,
                    triangles,
                    settings[AIR_DENSITY],
                    params[DRAG],
                    params[TANGENTIAL_DRAG],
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
                n, dropped = build_pair_list(
                    x,
                    rest_uv,
                    distance * (1.0 + skin),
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
                    _project_distances_xpbd(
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
                    _project_distances(
                        x, w, constraints, rest_length, inv_denominator, num_constraints, False
                    )
                if self_collision:
                    project_self_collisions(
                        x, x_prev, w, pairs, counters[NUM_PAIRS], distance, params[SELF_FRICTION]
                    )
            _project_tethers(x, w, tether_anchors, tether_lengths)
            for sweep in range(strain_limiting_sweeps):
                worst = _limit_strain(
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
            # Constraint sweeps may have pushed particles back into supports: the last word
            # goes to non-penetration (without friction, which acted once above).
            project_table(x, x_prev, w, support_height, 0.0, 0.0, 0.0)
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
                    no_friction,
                    alpha,
                    alpha_prev,
                )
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
                if 2.0 * math.sqrt(deviation_sq) > skin * distance:
                    counters[NEEDS_REBUILD] = 1
        code = _check_divergence(
            x,
            v,
            constraints,
            kinds,
            rest_length,
            settings[MAX_SPEED_LIMIT],
            settings[MAX_STRAIN_LIMIT],
            diagnostics,
        )
        if code != OK:
            x[:] = x_backup
            v[:] = v_backup
            status[0] = code
            return


@nb.njit(cache=True, parallel=True)
def simulate_batch(
    num_frames,
    x,
    v,
    inv_mass,
    rest_uv,
    rest_length,
    lam,
    constraints,
    kinds,
    num_edges,
    triangles,
    attached_to,
    attach_offset,
    tether_anchors,
    tether_lengths,
    grip0,
    grip1,
    col_types,
    col_shapes,
    col_pos0,
    col_pos1,
    col_rot,
    col_friction,
    params,
    settings,
    pairs,
    counters,
    x_ref,
    cell_start,
    cell_items,
    cell_coords,
    w,
    inv_denominator,
    x_prev,
    dv,
    x_backup,
    v_backup,
    status,
    diagnostics,
):
    """:func:`simulate_env` for every environment, in parallel; arrays lead with num_envs."""
    for e in nb.prange(x.shape[0]):
        simulate_env(
            num_frames,
            x[e],
            v[e],
            inv_mass[e],
            rest_uv[e],
            rest_length[e],
            lam[e],
            constraints,
            kinds,
            num_edges,
            triangles,
            attached_to[e],
            attach_offset[e],
            tether_anchors[e],
            tether_lengths[e],
            grip0[e],
            grip1[e],
            col_types,
            col_shapes[e],
            col_pos0[e],
            col_pos1[e],
            col_rot[e],
            col_friction,
            params[e],
            settings,
            pairs[e],
            counters[e],
            x_ref[e],
            cell_start[e],
            cell_items[e],
            cell_coords[e],
            w[e],
            inv_denominator[e],
            x_prev[e],
            dv[e],
            x_backup[e],
            v_backup[e],
            status[e : e + 1],
            diagnostics[e],
        )


@nb.njit(cache=True)
def simulate_batch_serial(
    num_frames,
    x,
    v,
    inv_mass,
    rest_uv,
    rest_length,
    lam,
    constraints,
    kinds,
    num_edges,
    triangles,
    attached_to,
    attach_offset,
    tether_anchors,
    tether_lengths,
    grip0,
    grip1,
    col_types,
    col_shapes,
    col_pos0,
    col_pos1,
    col_rot,
    col_friction,
    params,
    settings,
    pairs,
    counters,
    x_ref,
    cell_start,
    cell_items,
    cell_coords,
    w,
    inv_denominator,
    x_prev,
    dv,
    x_backup,
    v_backup,
    status,
    diagnostics,
):
    """The same as :func:`simulate_batch` on the calling thread (no thread-pool wake-up)."""
    for e in range(x.shape[0]):
        simulate_env(
            num_frames,
            x[e],
            v[e],
            inv_mass[e],
            rest_uv[e],
            rest_length[e],
            lam[e],
            constraints,
            kinds,
            num_edges,
            triangles,
            attached_to[e],
            attach_offset[e],
            tether_anchors[e],
            tether_lengths[e],
            grip0[e],
            grip1[e],
            col_types,
            col_shapes[e],
            col_pos0[e],
            col_pos1[e],
            col_rot[e],
            col_friction,
            params[e],
            settings,
            pairs[e],
            counters[e],
            x_ref[e],
            cell_start[e],
            cell_items[e],
            cell_coords[e],
            w[e],
            inv_denominator[e],
            x_prev[e],
            dv[e],
            x_backup[e],
            v_backup[e],
            status[e : e + 1],
            diagnostics[e],
        )


def empty_scratch(num_envs: int, num_particles: int, num_constraints: int, max_pairs: int):
    """Scratch arrays for :func:`simulate_batch`, keyed by argument name."""
    table_size = 1 << max(4, int(np.ceil(np.log2(2 * num_particles))))
    return {
        "lam": np.zeros((num_envs, num_constraints)),
        "pairs": np.zeros((num_envs, max_pairs, 2), dtype=np.int32),
        "counters": np.zeros((num_envs, NUM_COUNTERS), dtype=np.int64),
        "x_ref": np.zeros((num_envs, num_particles, 3)),
        "cell_start": np.zeros((num_envs, table_size + 1), dtype=np.int64),
        "cell_items": np.zeros((num_envs, num_particles), dtype=np.int64),
        "cell_coords": np.zeros((num_envs, num_particles, 3), dtype=np.int64),
        "w": np.zeros((num_envs, num_particles)),
        "inv_denominator": np.zeros((num_envs, num_constraints)),
        "x_prev": np.zeros((num_envs, num_particles, 3)),
        "dv": np.zeros((num_envs, num_particles, 3)),
        "x_backup": np.zeros((num_envs, num_particles, 3)),
        "v_backup": np.zeros((num_envs, num_particles, 3)),
    }
