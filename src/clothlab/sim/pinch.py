"""Friction-limited sliding pinches: cloth held between two pads by friction, not rigidly.

A kinematic grasp (:mod:`clothlab.sim.grippers`) moves the particles it holds with the
fingertip, so cloth can never slide through it. Edge tracing (seed
``003_6657a2c65b0f0622.txt``, UnfoldIR) needs the opposite: fingertips squeezed lightly on
the cloth, sliding along its edge while the fabric slips between them. A sliding pinch models
that as two flat pads around a box (the space between the fingertips, in the pads' frame
``u, v, n``, ``n`` the pads' normal):

- Every frame, the free particles inside the box are *pinched*, those outside released, so
  particles enter and leave as the pads move over the cloth.
- Every substep, a pinched particle is pressed into the pads' mid-plane (its ``n``
  coordinate is set to 0). While the pinch *sticks*, its particles' motion along the pads
  relative to the pads is cancelled, and during the strain-limiting sweeps they are held like
  a kinematic grasp, so the cloth is dragged along and the sweeps' pull on them is measured
  as it is for a grasp. When the cloth's pull along the pads exceeds Coulomb's limit
  ``friction * force``, the pinch *slides* for the next substep: its particles are free in
  the sweeps, so a taut cloth slips through the pads, and the pads pull on the cloth with the
  kinetic force ``friction * force`` against the slip. The pull is the tension of the
  stretched mesh edges that join pinched particles to the rest of the cloth (the material's
  stretch stiffness in N/m times the edges' stretch). Why not Macklin et al.'s
  position-based friction ("Unified particle physics for real-time applications", SIGGRAPH
  2014), which limits a correction by ``mu * depth``: the strain limiter is a hard
  projection, so a displacement limit ``mu * F * w * dt^2`` lets the pads overstretch the
  cloth (tried: a towel dragged by a pinch diverged, overstretched, at 0.9 N of pull).

The impulses the pads apply are added to the gripper's ``reaction`` row, so
``ClothSim.gripper_forces`` reads the pull of the cloth on a pinch too.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from clothlab.sim.collision import FASTMATH

#: Columns of a pinch's grip parameters, shape (..., 2).
PINCH_FRICTION, PINCH_FORCE = 0, 1


@nb.njit(cache=True, fastmath=FASTMATH)
def update_pinch_members(
    x, attached_to, pinched_to, grip, pinch_frame, pinch_box, pinch_grip, counts
):
    """Pinches the free particles inside each closed pinch's box and releases the others.

    Args:
        x: Particle positions [m], shape (P, 3).
        attached_to: Kinematic gripper of each particle or -1, shape (P,) (those stay rigid).
        pinched_to: Pinch of each particle or -1, shape (P,), rewritten.
        grip: Pad centres now [m], shape (G, 3).
        pinch_frame: World-from-pads rotations, columns ``u, v, n``, shape (G, 3, 3).
        pinch_box: Half extents of the space between the pads along ``u, v, n`` [m],
            shape (G, 3).
        pinch_grip: Friction coefficient and grip force [N] per gripper, shape (G, 2); a
            gripper with zero force has no closed pinch.
        counts: Pinched particles per gripper, shape (G,), rewritten.
    """
    counts[:] = 0
    for i in range(x.shape[0]):
        pinched_to[i] = -1
        if attached_to[i] >= 0:
            continue
        for g in range(grip.shape[0]):
            if pinch_grip[g, PINCH_FORCE] <= 0.0:
                continue
            inside = True
            for axis in range(3):
                offset = 0.0
                for k in range(3):
                    offset += (x[i, k] - grip[g, k]) * pinch_frame[g, k, axis]
                if abs(offset) > pinch_box[g, axis]:
                    inside = False
                    break
            if inside:
                pinched_to[i] = g
                counts[g] += 1
                break


@nb.njit(cache=True, fastmath=FASTMATH)
def project_pinches(
    x, x_prev, w, pinched_to, grip, pad_motion, pinch_frame, pinch_grip, sticking, dt, reaction
):
    """Presses pinched particles into their pads' mid-plane and applies the pads' friction.

    Args:
        x: Particle positions after the substep's constraint sweeps [m], shape (P, 3).
        x_prev: Positions at the substep's start [m], shape (P, 3).
        w: Inverse masses (0 for kinematic particles) [1/kg], shape (P,).
        pinched_to: Pinch of each particle or -1, shape (P,).
        grip: Pad centres at the substep's end [m], shape (G, 3).
        pad_motion: Displacement of the pads over the substep [m], shape (G, 3).
        pinch_frame: World-from-pads rotations, columns ``u, v, n``, shape (G, 3, 3).
        pinch_grip: Friction coefficient and grip force [N] per gripper, shape (G, 2).
        sticking: Whether each pinch sticks this substep, shape (G,).
        dt: Substep [s].
        reaction: Impulses on each gripper [N s], shape (G + K, 3), accumulated.
    """
    inv_dt = 1.0 / dt
    for i in range(x.shape[0]):
        g = pinched_to[i]
        if g < 0 or w[i] <= 0.0:
            continue
        nx, ny, nz = pinch_frame[g, 0, 2], pinch_frame[g, 1, 2], pinch_frame[g, 2, 2]
        depth = (
            (x[i, 0] - grip[g, 0]) * nx + (x[i, 1] - grip[g, 1]) * ny + (x[i, 2] - grip[g, 2]) * nz
        )
        cx, cy, cz = -depth * nx, -depth * ny, -depth * nz
        if sticking[g]:
            # Moves with the pads along them.
            dx = x[i, 0] + cx - x_prev[i, 0] - pad_motion[g, 0]
            dy = x[i, 1] + cy - x_prev[i, 1] - pad_motion[g, 1]
            dz = x[i, 2] + cz - x_prev[i, 2] - pad_motion[g, 2]
            along = dx * nx + dy * ny + dz * nz
            cx -= dx - along * nx
            cy -= dy - along * ny
            cz -= dz - along * nz
        x[i, 0] += cx
        x[i, 1] += cy
        x[i, 2] += cz
        mass_over_dt = inv_dt / w[i]
        reaction[g, 0] -= cx * mass_over_dt
        reaction[g, 1] -= cy * mass_over_dt
        reaction[g, 2] -= cz * mass_over_dt


@nb.njit(cache=True, fastmath=FASTMATH)
def hold_sticking(w, attached_to, pinched_to, sticking, reaction, pull_before):
    """Holds the particles of sticking pinches like a kinematic grasp for the strain-limiting
    sweeps (``w = 0``, ``attached_to = pinch``), and notes each gripper's reaction so far."""
    for g in range(sticking.shape[0]):
        for k in range(3):
            pull_before[g, k] = reaction[g, k]
    for i in range(w.shape[0]):
        g = pinched_to[i]
        if g >= 0 and sticking[g] and attached_to[i] < 0:
            w[i] = 0.0
            attached_to[i] = g


@nb.njit(cache=True, fastmath=FASTMATH)
def release_and_judge(
    x,
    w,
    inv_mass,
    attached_to,
    pinched_to,
    constraints,
    rest_length,
    taut_strain,
    pinch_frame,
    pinch_grip,
    sticking,
    reaction,
    pull_before,
    slip_direction,
    dt,
):
    """Undoes :func:`hold_sticking` and decides which pinches slide in the next substep.

    A sticking pinch slides in the next substep if the sweeps pulled on it along its pads
    harder than ``friction * force``, or if the cloth is taut at it: an edge from a pinched
    particle to the rest of the cloth is stretched beyond ``taut_strain`` (between two holds
    an almost inextensible cloth would otherwise be stretched without bound while the sweeps'
    pull stays small, since a hard limiter's corrections do not grow with the stretch). A
    sliding pinch pulls on the cloth with the kinetic force against its slip and sticks
    again for the next substep's test. ``slip_direction`` (G, 3) is each pinch's last pull
    direction.
    """
    for i in range(w.shape[0]):
        g = pinched_to[i]
        if g >= 0 and attached_to[i] == g:
            w[i] = inv_mass[i]
            attached_to[i] = -1
    num_grippers = sticking.shape[0]
    taut = np.zeros(num_grippers, dtype=np.bool_)
    for c in range(constraints.shape[0]):
        i, j = constraints[c, 0], constraints[c, 1]
        gi, gj = pinched_to[i], pinched_to[j]
        if gi == gj:
            continue
        dx, dy, dz = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
        if math.sqrt(dx * dx + dy * dy + dz * dz) > (1.0 + taut_strain) * rest_length[c]:
            if gi >= 0:
                taut[gi] = True
            if gj >= 0:
                taut[gj] = True
    for g in range(num_grippers):
        if pinch_grip[g, PINCH_FORCE] <= 0.0:
            continue
        limit = pinch_grip[g, PINCH_FRICTION] * pinch_grip[g, PINCH_FORCE] * dt
        if not sticking[g]:
            for k in range(3):
                reaction[g, k] += limit * slip_direction[g, k]
            sticking[g] = True
            continue
        nx, ny, nz = pinch_frame[g, 0, 2], pinch_frame[g, 1, 2], pinch_frame[g, 2, 2]
        px = reaction[g, 0] - pull_before[g, 0]
        py = reaction[g, 1] - pull_before[g, 1]
        pz = reaction[g, 2] - pull_before[g, 2]
        along = px * nx + py * ny + pz * nz
        px, py, pz = px - along * nx, py - along * ny, pz - along * nz
        magnitude = math.sqrt(px * px + py * py + pz * pz)
        if magnitude > limit or taut[g]:
            sticking[g] = False
            if magnitude > 0.0:
                slip_direction[g, 0] = px / magnitude
                slip_direction[g, 1] = py / magnitude
                slip_direction[g, 2] = pz / magnitude
