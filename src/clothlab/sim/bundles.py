"""The arrays one solver call reads and writes, bundled by role (numba accepts named tuples).

Every array leads with ``num_envs`` except the shared topology, the collider kinds and
frictions, and the settings vector. ``ClothSim`` owns the arrays; the bundles are views of
them, built once, so in-place updates on either side are seen by the other.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from clothlab.sim.layout import NUM_COUNTERS


class State(NamedTuple):
    """Per-environment state and parameters.

    Attributes:
        x: Positions [m], shape (E, P, 3).
        v: Velocities [m/s], shape (E, P, 3).
        inv_mass: Inverse particle masses [1/kg], shape (E, P).
        rest_uv: Flat rest positions [m], shape (E, P, 2).
        rest_length: Rest length of each constraint [m], shape (E, C).
        attached_to: Gripper holding each particle or -1, shape (E, P).
        attach_offset: Offset of a held particle from its gripper [m], shape (E, P, 3).
        tether_anchors: Anchor particle per gripper or -1, shape (E, G).
        tether_lengths: Largest distance of each particle from each anchor [m], shape (E, G, P).
        grip0: Gripper positions at the start of the call [m], shape (E, G, 3).
        grip1: Gripper positions at its end [m], shape (E, G, 3).
        params: Parameter rows (``layout`` columns), shape (E, NUM_PARAMS).
        status: Divergence code, shape (E,).
        diagnostics: Peak strain and speed of the last frame, shape (E, NUM_DIAGNOSTICS).
        reaction: Impulses the cloth gave each gripper, then each collider, during the last
            frame [N s], shape (E, G + K, 3).
        pinched_to: Sliding pinch holding each particle or -1, shape (E, P)
            (:mod:`clothlab.sim.pinch`).
        pinch_frame: World-from-pads rotation of each gripper's pinch, shape (E, G, 3, 3).
        pinch_box: Half extents of the space between its pads [m], shape (E, G, 3).
        pinch_grip: Its friction coefficient and grip force [N], shape (E, G, 2); zero force
            = no closed pinch.
    """

    x: np.ndarray
    v: np.ndarray
    inv_mass: np.ndarray
    rest_uv: np.ndarray
    rest_length: np.ndarray
    attached_to: np.ndarray
    attach_offset: np.ndarray
    tether_anchors: np.ndarray
    tether_lengths: np.ndarray
    grip0: np.ndarray
    grip1: np.ndarray
    params: np.ndarray
    status: np.ndarray
    diagnostics: np.ndarray
    reaction: np.ndarray
    pinched_to: np.ndarray
    pinch_frame: np.ndarray
    pinch_box: np.ndarray
    pinch_grip: np.ndarray


class Topology(NamedTuple):
    """The mesh shared by all environments.

    Attributes:
        constraints: Particle pairs of the distance constraints, shape (C, 2).
        kinds: ``STRETCH`` or ``SHEAR`` per constraint, shape (C,).
        num_edges: The first ``num_edges`` constraints are strain limited.
        triangles: Mesh triangles, shape (T, 3).
        bend_quads: Bending stencils (edge and opposite vertices), shape (B, 4).
        bend_weights: Their curvature weights on the unscaled mesh [1/m], shape (B, 4).
        bend_order: Particle of each row of the banded bending system, shape (P,).
        bend_rows: Row of each particle in it (the inverse of ``bend_order``), shape (P,).
        bend_band: Bending Hessian in lower band storage, shape (P, D + 1) [1/m^2].
    """

    constraints: np.ndarray
    kinds: np.ndarray
    num_edges: int
    triangles: np.ndarray
    bend_quads: np.ndarray
    bend_weights: np.ndarray
    bend_order: np.ndarray
    bend_rows: np.ndarray
    bend_band: np.ndarray


class Colliders(NamedTuple):
    """Rigid colliders: kinds and frictions shared, poses per environment.

    Attributes:
        types: ``SPHERE``, ``CAPSULE`` or ``BOX``, shape (K,).
        shapes: Radius / (radius, half length) / half extents [m], shape (E, K, 3).
        pos0: Centres at the start of the call [m], shape (E, K, 3).
        pos1: Centres at its end [m], shape (E, K, 3).
        rotations: World-from-collider rotations, shape (E, K, 3, 3).
        friction: Friction coefficients, shape (K,).
    """

    types: np.ndarray
    shapes: np.ndarray
    pos0: np.ndarray
    pos1: np.ndarray
    rotations: np.ndarray
    friction: np.ndarray


class Scratch(NamedTuple):
    """Working memory of the solver, per environment (self-collision lists among it)."""

    lam: np.ndarray
    pairs: np.ndarray
    sides: np.ndarray
    counters: np.ndarray
    x_ref: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    cell_coords: np.ndarray
    w: np.ndarray
    inv_denominator: np.ndarray
    inv_compressed: np.ndarray
    x_prev: np.ndarray
    dv: np.ndarray
    x_backup: np.ndarray
    v_backup: np.ndarray
    bend_factor: np.ndarray
    bend_factor_t: np.ndarray
    w_factored: np.ndarray
    factored_for: np.ndarray
    bend_step: np.ndarray


def empty_scratch(
    num_envs: int, num_particles: int, num_constraints: int, max_pairs: int, band_width: int
):
    """Scratch arrays for ``num_envs`` environments."""
    table_size = 1 << max(4, int(np.ceil(np.log2(2 * num_particles))))
    return Scratch(
        lam=np.zeros((num_envs, num_constraints)),
        pairs=np.zeros((num_envs, max_pairs, 2), dtype=np.int32),
        sides=np.zeros((num_envs, max_pairs)),
        counters=np.zeros((num_envs, NUM_COUNTERS), dtype=np.int64),
        x_ref=np.zeros((num_envs, num_particles, 3)),
        cell_start=np.zeros((num_envs, table_size + 1), dtype=np.int64),
        cell_items=np.zeros((num_envs, num_particles), dtype=np.int64),
        cell_coords=np.zeros((num_envs, num_particles, 3), dtype=np.int64),
        w=np.zeros((num_envs, num_particles)),
        inv_denominator=np.zeros((num_envs, num_constraints)),
        inv_compressed=np.zeros((num_envs, num_constraints)),
        x_prev=np.zeros((num_envs, num_particles, 3)),
        dv=np.zeros((num_envs, num_particles, 3)),
        x_backup=np.zeros((num_envs, num_particles, 3)),
        v_backup=np.zeros((num_envs, num_particles, 3)),
        bend_factor=np.zeros((num_envs, num_particles, band_width)),
        bend_factor_t=np.zeros((num_envs, num_particles, band_width)),
        w_factored=np.full((num_envs, num_particles), -1.0),
        factored_for=np.zeros((num_envs, 2)),
        bend_step=np.zeros((num_envs, num_particles, 3)),
    )
