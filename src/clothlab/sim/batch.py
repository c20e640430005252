"""Batch entry points of the solver: every environment in one call (compiled).

``run`` selects the environments to advance (the others are left as they are). Arrays lead
with ``num_envs`` except the shared topology (``constraints``, ``kinds``,
``triangles``), the collider kinds and frictions, and ``settings``; see
:func:`clothlab.sim.kernels.simulate_env` for what each one holds.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from clothlab.sim.kernels import simulate_env
from clothlab.sim.layout import NUM_COUNTERS

# The argument lists are long and regular; keep them compact.
# fmt: off


@nb.njit(cache=True, parallel=True)
def simulate_batch(
    run, num_frames, x, v, inv_mass, rest_uv, rest_length, lam, constraints, kinds, num_edges,
    triangles, attached_to, attach_offset, tether_anchors, tether_lengths, grip0, grip1,
    col_types, col_shapes, col_pos0, col_pos1, col_rot, col_friction, params, settings, pairs,
    counters, x_ref, cell_start, cell_items, cell_coords, w, inv_denominator, x_prev, dv,
    x_backup, v_backup, status, diagnostics,
):
    """:func:`simulate_env` for every environment, in parallel over environments."""
    for e in nb.prange(x.shape[0]):
        if not run[e]:
            continue
        simulate_env(
            num_frames, x[e], v[e], inv_mass[e], rest_uv[e], rest_length[e], lam[e], constraints,
            kinds, num_edges, triangles, attached_to[e], attach_offset[e], tether_anchors[e],
            tether_lengths[e], grip0[e], grip1[e], col_types, col_shapes[e], col_pos0[e],
            col_pos1[e], col_rot[e], col_friction, params[e], settings, pairs[e], counters[e],
            x_ref[e], cell_start[e], cell_items[e], cell_coords[e], w[e], inv_denominator[e],
            x_prev[e], dv[e], x_backup[e], v_backup[e], status[e:e + 1], diagnostics[e],
        )


@nb.njit(cache=True)
def simulate_batch_serial(
    run, num_frames, x, v, inv_mass, rest_uv, rest_length, lam, constraints, kinds, num_edges,
    triangles, attached_to, attach_offset, tether_anchors, tether_lengths, grip0, grip1,
    col_types, col_shapes, col_pos0, col_pos1, col_rot, col_friction, params, settings, pairs,
    counters, x_ref, cell_start, cell_items, cell_coords, w, inv_denominator, x_prev, dv,
    x_backup, v_backup, status, diagnostics,
):
    """The same as :func:`simulate_batch` on the calling thread (no thread-pool wake-up)."""
    for e in range(x.shape[0]):
        if not run[e]:
            continue
        simulate_env(
            num_frames, x[e], v[e], inv_mass[e], rest_uv[e], rest_length[e], lam[e], constraints,
            kinds, num_edges, triangles, attached_to[e], attach_offset[e], tether_anchors[e],
            tether_lengths[e], grip0[e], grip1[e], col_types, col_shapes[e], col_pos0[e],
            col_pos1[e], col_rot[e], col_friction, params[e], settings, pairs[e], counters[e],
            x_ref[e], cell_start[e], cell_items[e], cell_coords[e], w[e], inv_denominator[e],
            x_prev[e], dv[e], x_backup[e], v_backup[e], status[e:e + 1], diagnostics[e],
        )


# fmt: on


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
