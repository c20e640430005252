"""Friction-limited sliding pinches: cloth held between two pads by friction, not rigidly.

A kinematic grasp (:mod:`clothlab.sim.grippers`) moves the particles it holds with the
fingertip, so cloth can never slide through it. Edge tracing (seed
``003_6657a2c65b0f0622.txt``, UnfoldIR) needs the opposite: fingertips squeezed lightly on
the cloth, sliding along its edge while the fabric slips between them. A sliding pinch models
that as two flat pads around a box (the space between the fingertips, in the pads' frame
``u, v, n``, ``n`` the pads' normal):

- Every frame, the free particles inside the box are *pinched*, those outside released, so
  particles enter and leave as the pads move over the cloth. Once the pads are closed, a
  particle joins only next to one they held: fabric slides in along the held cloth, while
  another layer of the towel would meet the fingers' outer faces. The box reaches along ``n`` as
  far as the fingers are thick: cloth there would be inside a finger (the fingers are not
  colliders), so it is squeezed between the pads instead, at most :data:`PRESS_SPEED`.
- While a pinch *sticks*, its particles' motion along the pads relative to the pads is
  cancelled, and during the strain-limiting sweeps they are held like a kinematic grasp, so
  the cloth is dragged along (and the sweeps' pull on them is measured as for a grasp).
- It *slides* in the next substep when the cloth's pull exceeds Coulomb's limit
  ``friction * force``, or when the cloth is taut: a pinched particle is farther than
  ``1 + TETHER_SLACK`` times its geodesic rest distance from another gripper's grasp, or an
  edge within :data:`TAUT_RADIUS` is stretched beyond :data:`TAUT_FACTOR` times the
  limiter's tolerance. Sliding, its particles are free in the sweeps and move relative to
  the pads only along the slip direction: towards the grasp the cloth is taut to, else the
  nearest kinematically held particle, else the measured pull. The pads then pull on the
  cloth with the kinetic force ``friction * force``, and the next substep tests again.
  (Letting the sliding pads pass over the cloth across the slip, so that a servo's
  correction moves them relative to the edge, was tried: crumpled towels were traced
  1.6-3 times as far on average, but on a towel hung flat the pads wandered into the
  cloth and missed the corner, and the benchmark did not change beyond its noise.)

Why not force-based friction alone (Macklin et al., "Unified particle physics for real-time
applications", SIGGRAPH 2014, limit a correction to ``mu * depth``; here it would be
``mu * F / n * w * dt^2``): the strain limiter is a hard projection, whose corrections do not
grow with the stretch, so between two holds the pads' friction always won and stretched the
cloth without bound (tried: a towel dragged by a pinch diverged, overstretched, at 0.9 N of
measured pull). The taut tests are what makes a nearly inextensible cloth slide. Letting
sliding particles move freely instead of along the slip direction was tried too: tracing
down the edge of the 50 cm towel, the cloth slipped out of the pads after 11 cm, where with
the slip direction the trace reached the corner.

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
#: The cloth is taut when an edge is strained beyond this many times the strain limiter's
#: tolerance: the limiter leaves up to twice its tolerance (it stops sweeping there), and a
#: towel hanging at a 2.5 cm vertex spacing reaches 1.6 % under its own weight.
TAUT_FACTOR = 6.0
#: Fastest squeeze of pinched cloth onto the pads' mid-plane [m/s].
PRESS_SPEED = 0.5
#: Overstretched edges this close to a pinch make it slide [m].
TAUT_RADIUS = 0.1
#: A pinched particle farther than this fraction beyond its geodesic rest distance from
#: another gripper's grasp is on a taut path to it [-].
TETHER_SLACK = 0.01


@nb.njit(cache=True, fastmath=FASTMATH)
def _in_box(x, i, grip, pinch_frame, pinch_box, g):
    """Whether particle ``i`` lies in the space between gripper ``g``'s pads."""
    for axis in range(3):
        offset = 0.0
        for k in range(3):
            offset += (x[i, k] - grip[g, k]) * pinch_frame[g, k, axis]
        if abs(offset) > pinch_box[g, axis]:
            return False
    return True


@nb.njit(cache=True, fastmath=FASTMATH)
def update_pinch_members(
    x, attached_to, pinched_to, grip, pinch_frame, pinch_box, pinch_grip, counts, edges, closing
):
    """Pinches the free particles inside each closed pinch's box and releases the others.

    A particle stays in the pinch that held it while it is inside that pinch's box. Into a
    closed pinch (all but ``closing``), a particle joins only next to (an edge of ``edges``
    away from) one that pinch held: cloth slides in between the closed fingertips along the
    held fabric, while another layer of the towel would be stopped by the fingers' outer
    faces (the fingers are not colliders). A layer joined to the held cloth (across a fold)
    still slides in.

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
        edges: Particle pairs of the mesh's constraints, shape (C, 2).
        closing: The gripper whose pads close now (it takes every free particle between
            them), or -1.
    """
    previous = pinched_to.copy()
    counts[:] = 0
    for i in range(x.shape[0]):
        pinched_to[i] = -1
        if attached_to[i] >= 0:
            continue
        held = previous[i]
        if held >= 0 and pinch_grip[held, PINCH_FORCE] > 0.0:
            if _in_box(x, i, grip, pinch_frame, pinch_box, held):
                pinched_to[i] = held
                counts[held] += 1
                continue
        for g in range(grip.shape[0]):
            if pinch_grip[g, PINCH_FORCE] > 0.0 and _in_box(x, i, grip, pinch_frame, pinch_box, g):
                pinched_to[i] = g
                counts[g] += 1
                break
    beside = np.zeros(x.shape[0], dtype=np.bool_)
    for c in range(edges.shape[0]):
        a, b = edges[c, 0], edges[c, 1]
        if previous[a] >= 0 and pinched_to[b] == previous[a]:
            beside[b] = True
        if previous[b] >= 0 and pinched_to[a] == previous[b]:
            beside[a] = True
    for i in range(x.shape[0]):
        g = pinched_to[i]
        if g >= 0 and g != closing and previous[i] != g and not beside[i]:
            pinched_to[i] = -1
            counts[g] -= 1


@nb.njit(cache=True, fastmath=FASTMATH)
def project_pinches(
    x,
    x_prev,
    w,
    pinched_to,
    grip,
    pad_motion,
    pinch_frame,
    pinch_grip,
    sticking,
    slip_direction,
    only_sliding,
    dt,
    reaction,
):
    """Presses pinched particles into their pads' mid-plane and applies the pads' friction.

    A sticking pinch cancels its particles' motion along the pads relative to the pads; a
    sliding one lets them move relative to the pads only along its slip direction, the way
    the cloth is pulled (so a towel pulled taut sideways slides sideways through the pads
    and does not fall out of them under its weight).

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
        slip_direction: Unit direction in the pads' plane the cloth slides along in a
            sliding pinch, shape (G, 3).
        only_sliding: Act on sliding pinches only (the pass after the strain limiter).
        dt: Substep [s].
        reaction: Impulses on each gripper [N s], shape (G + K, 3), accumulated.
    """
    inv_dt = 1.0 / dt
    for i in range(x.shape[0]):
        g = pinched_to[i]
        if g < 0 or w[i] <= 0.0 or (only_sliding and sticking[g]):
            continue
        nx, ny, nz = pinch_frame[g, 0, 2], pinch_frame[g, 1, 2], pinch_frame[g, 2, 2]
        depth = (
            (x[i, 0] - grip[g, 0]) * nx + (x[i, 1] - grip[g, 1]) * ny + (x[i, 2] - grip[g, 2]) * nz
        )
        # Squeezed towards the mid-plane at most PRESS_SPEED: a particle that enters the
        # fingers' region far off the plane is not flung onto it in one substep.
        press = min(abs(depth), PRESS_SPEED * dt)
        press = press if depth < 0.0 else -press
        cx, cy, cz = press * nx, press * ny, press * nz
        # Motion along the pads relative to them.
        dx = x[i, 0] + cx - x_prev[i, 0] - pad_motion[g, 0]
        dy = x[i, 1] + cy - x_prev[i, 1] - pad_motion[g, 1]
        dz = x[i, 2] + cz - x_prev[i, 2] - pad_motion[g, 2]
        along = dx * nx + dy * ny + dz * nz
        dx, dy, dz = dx - along * nx, dy - along * ny, dz - along * nz
        if not sticking[g]:
            sx, sy, sz = slip_direction[g, 0], slip_direction[g, 1], slip_direction[g, 2]
            slip = max(dx * sx + dy * sy + dz * sz, 0.0)
            dx, dy, dz = dx - slip * sx, dy - slip * sy, dz - slip * sz
        cx, cy, cz = cx - dx, cy - dy, cz - dz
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
    tether_anchors,
    tether_lengths,
    grip,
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
    harder than ``friction * force``, or if the cloth is taut: a pinched particle is farther
    than ``1 + TETHER_SLACK`` times its geodesic rest distance from another gripper's grasp
    (its long-range attachment; the cloth then slides towards that grasp), or an edge
    anywhere is stretched beyond ``taut_strain`` (it slides the way the sweeps pull). Between
    two holds an almost inextensible cloth would otherwise be stretched without bound while
    the sweeps' pull stays small, since a hard limiter's corrections do not grow with the
    stretch; the friction grip is the hold that gives. A sliding pinch pulls on the cloth
    with the kinetic force against its slip and sticks again for the next substep's test.
    ``slip_direction`` (G, 3) is each pinch's last slip direction.
    """
    for i in range(w.shape[0]):
        g = pinched_to[i]
        if g >= 0 and attached_to[i] == g:
            w[i] = inv_mass[i]
            attached_to[i] = -1
    num_grippers = sticking.shape[0]
    worst = np.full(num_grippers, 1.0 + taut_strain)
    worst_edge = np.full(num_grippers, -1)
    for c in range(constraints.shape[0]):
        i, j = constraints[c, 0], constraints[c, 1]
        dx, dy, dz = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
        stretch = math.sqrt(dx * dx + dy * dy + dz * dz) / rest_length[c]
        if stretch <= 1.0 + taut_strain:
            continue
        for g in range(num_grippers):
            if pinch_grip[g, PINCH_FORCE] <= 0.0 or stretch <= worst[g]:
                continue
            mx = 0.5 * (x[i, 0] + x[j, 0]) - grip[g, 0]
            my = 0.5 * (x[i, 1] + x[j, 1]) - grip[g, 1]
            mz = 0.5 * (x[i, 2] + x[j, 2]) - grip[g, 2]
            if mx * mx + my * my + mz * mz <= TAUT_RADIUS * TAUT_RADIUS:
                worst[g], worst_edge[g] = stretch, c
    held_near = np.full(num_grippers, -1)
    nearest = np.full(num_grippers, np.inf)
    for i in range(x.shape[0]):
        if attached_to[i] < 0:
            continue
        for g in range(num_grippers):
            d_sq = (x[i, 0] - grip[g, 0]) ** 2 + (x[i, 1] - grip[g, 1]) ** 2
            d_sq += (x[i, 2] - grip[g, 2]) ** 2
            if d_sq < nearest[g]:
                nearest[g], held_near[g] = d_sq, i
    taut = np.zeros(num_grippers, dtype=np.bool_)
    toward = np.zeros((num_grippers, 3))
    for i in range(x.shape[0]):
        g = pinched_to[i]
        if g < 0 or taut[g]:
            continue
        for h in range(num_grippers):
            anchor = tether_anchors[h]
            if h == g or anchor < 0:
                continue
            dx, dy, dz = x[anchor, 0] - x[i, 0], x[anchor, 1] - x[i, 1], x[anchor, 2] - x[i, 2]
            distance = math.sqrt(dx * dx + dy * dy + dz * dz)
            if distance > (1.0 + TETHER_SLACK) * tether_lengths[h, i]:
                taut[g] = True
                toward[g, 0], toward[g, 1], toward[g, 2] = dx, dy, dz
                break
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
        if taut[g]:
            px, py, pz = toward[g, 0], toward[g, 1], toward[g, 2]
        elif held_near[g] >= 0:
            # Towards the nearest kinematic hold: the cloth is pulled from there.
            px = x[held_near[g], 0] - grip[g, 0]
            py = x[held_near[g], 1] - grip[g, 1]
            pz = x[held_near[g], 2] - grip[g, 2]
        else:
            px = reaction[g, 0] - pull_before[g, 0]
            py = reaction[g, 1] - pull_before[g, 1]
            pz = reaction[g, 2] - pull_before[g, 2]
        along = px * nx + py * ny + pz * nz
        px, py, pz = px - along * nx, py - along * ny, pz - along * nz
        magnitude = math.sqrt(px * px + py * py + pz * pz)
        if (taut[g] or worst_edge[g] >= 0 or magnitude > limit) and magnitude > 0.0:
            sticking[g] = False
            slip_direction[g, 0] = px / magnitude
            slip_direction[g, 1] = py / magnitude
            slip_direction[g, 2] = pz / magnitude
