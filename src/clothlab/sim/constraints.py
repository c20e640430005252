"""Distance constraints, strain limiting and long-range attachments (compiled).

Each projection also records what the cloth does to the grippers: where one end of a
constraint is held (inverse mass 0, ``attached_to >= 0``), the momentum its correction gives
the free end, ``s * d`` (the free particle's mass times its displacement), is the impulse the
held particle (and so its gripper) receives, with the opposite sign, times ``1 / dt``. The
sums over a frame are the forces :attr:`ClothSim.gripper_forces` reports.
"""

from __future__ import annotations

import math

import numba as nb

from clothlab.sim.collision import FASTMATH

# (1 - 1e-9): an edge whose squared length is below this times its squared limit is within it.
CLEARLY_SHORTER = 1.0 - 1e-9


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _move_apart(x, w, i, j, s, dx, dy, dz):
    """Moves particles ``i`` and ``j`` by ``+-s * (dx, dy, dz)`` weighted by inverse mass."""
    x[i, 0] += w[i] * s * dx
    x[i, 1] += w[i] * s * dy
    x[i, 2] += w[i] * s * dz
    x[j, 0] -= w[j] * s * dx
    x[j, 1] -= w[j] * s * dy
    x[j, 2] -= w[j] * s * dz


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _record_reaction(reaction, attached_to, w, i, j, s, dx, dy, dz, scale):
    """Adds the impulse on the held end of constraint (i, j) to its gripper's row of
    ``reaction``: ``+s * d * scale`` if ``i`` is held, ``-s * d * scale`` if ``j`` is."""
    if w[i] == 0.0 and attached_to[i] >= 0:
        g, sign = attached_to[i], 1.0
    elif w[j] == 0.0 and attached_to[j] >= 0:
        g, sign = attached_to[j], -1.0
    else:
        return
    reaction[g, 0] += sign * s * dx * scale
    reaction[g, 1] += sign * s * dy * scale
    reaction[g, 2] += sign * s * dz * scale


@nb.njit(cache=True, fastmath=FASTMATH)
def prepare_denominators(
    w, constraints, kinds, params, compression_ratio, dt, inv_denominator, inv_compressed
):
    """``1 / (w_i + w_j + compliance / dt^2)`` per constraint, stretched (``inv_denominator``)
    and compressed (``inv_compressed``: the compliance over ``compression_ratio``; 0 for a
    ratio of 0); 0 where both ends are fixed."""
    inv_dt_sq = 1.0 / (dt * dt)
    for c in range(constraints.shape[0]):
        denominator = w[constraints[c, 0]] + w[constraints[c, 1]]
        inv_denominator[c] = 0.0
        inv_compressed[c] = 0.0
        if denominator > 0.0:
            alpha = params[kinds[c]] * inv_dt_sq
            inv_denominator[c] = 1.0 / (denominator + alpha)
            if compression_ratio > 0.0:
                inv_compressed[c] = 1.0 / (denominator + alpha / compression_ratio)


@nb.njit(cache=True, fastmath=FASTMATH)
def project_distances(
    x,
    w,
    constraints,
    rest_length,
    inv_denominator,
    inv_compressed,
    stop,
    reverse,
    attached_to,
    reaction,
    inv_dt,
):
    """One Gauss-Seidel sweep over constraints ``[0, stop)``, forwards or backwards.

    With one iteration per substep the XPBD multiplier starts at zero, so the update is
    ``dlambda = -C / (w_i + w_j + alpha / dt^2)`` and no multipliers need storing; a
    compressed edge uses ``inv_compressed`` (:func:`prepare_denominators`). Impulses on held
    particles are added to ``reaction`` (rows per gripper) [N s].
    """
    for step in range(stop):
        c = stop - 1 - step if reverse else step
        i, j = constraints[c, 0], constraints[c, 1]
        dx, dy, dz = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
        length_sq = dx * dx + dy * dy + dz * dz
        if length_sq < 1e-24:
            continue
        # dlambda / length, with one division: (rest / length - 1) / (w_sum + alpha~)
        rest = rest_length[c]
        inverse = inv_compressed[c] if length_sq < rest * rest else inv_denominator[c]
        s = (rest / math.sqrt(length_sq) - 1.0) * inverse
        if w[i] == 0.0 or w[j] == 0.0:
            _record_reaction(reaction, attached_to, w, i, j, s, dx, dy, dz, inv_dt)
        _move_apart(x, w, i, j, s, dx, dy, dz)


@nb.njit(cache=True, fastmath=FASTMATH)
def limit_strain(
    x, w, constraints, rest_length, stop, reverse, tolerance, attached_to, reaction, inv_dt
):
    """Shortens edges ``[0, stop)`` stretched beyond ``(1 + tolerance)`` times their rest length
    back to that limit (unilateral strain limiting, Provot 1995); compressed edges are left to
    bending and contact. Impulses on held particles are added to ``reaction`` [N s].

    Returns:
        ``(worst, corrections)``: the largest strain found before correction [-] and the
        number of edges corrected.
    """
    worst = 0.0
    corrections = 0
    limit_factor = 1.0 + tolerance
    for step in range(stop):
        c = stop - 1 - step if reverse else step
        i, j = constraints[c, 0], constraints[c, 1]
        w_sum = w[i] + w[j]
        if w_sum == 0.0:
            continue
        dx, dy, dz = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
        length_sq = dx * dx + dy * dy + dz * dz
        limit = rest_length[c] * limit_factor
        # Clearly within the limit without the square root; the margin is far above rounding,
        # so the exact test below decides every edge this one lets through the same way.
        if length_sq <= limit * limit * CLEARLY_SHORTER:
            continue
        length = math.sqrt(length_sq)
        if length <= limit:
            continue
        worst = max(worst, length / rest_length[c] - 1.0)
        corrections += 1
        s = (limit / length - 1.0) / w_sum
        if w[i] == 0.0 or w[j] == 0.0:
            _record_reaction(reaction, attached_to, w, i, j, s, dx, dy, dz, inv_dt)
        _move_apart(x, w, i, j, s, dx, dy, dz)
    return worst, corrections


@nb.njit(cache=True, fastmath=FASTMATH)
def project_distances_xpbd(
    x,
    w,
    constraints,
    kinds,
    rest_length,
    lam,
    params,
    compression_ratio,
    dt,
    reverse,
    attached_to,
    reaction,
):
    """A sweep that accumulates XPBD multipliers ``lam``, for several iterations per substep
    (impulses on held particles added to ``reaction`` [N s]). A compressed edge has the
    compliance over ``compression_ratio`` and is left alone for a ratio of 0."""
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
        if length < rest_length[c]:
            if compression_ratio <= 0.0:
                continue
            alpha = alpha / compression_ratio
        d_lambda = (rest_length[c] - length - alpha * lam[c]) / (w_sum + alpha)
        lam[c] += d_lambda
        s = d_lambda / length
        if w[i] == 0.0 or w[j] == 0.0:
            _record_reaction(reaction, attached_to, w, i, j, s, dx, dy, dz, 1.0 / dt)
        _move_apart(x, w, i, j, s, dx, dy, dz)


@nb.njit(cache=True, fastmath=FASTMATH)
def project_tethers(x, w, anchors, lengths, reaction, inv_dt):
    """Long-range attachments (Kim et al., "Long Range Attachments", SCA 2012).

    A free particle may be no farther from a grasped anchor particle than its geodesic rest
    distance. This unilateral constraint carries the weight of a hanging cloth in one step,
    which a local Gauss-Seidel sweep would need as many iterations as the cloth has rows for.

    Args:
        x: Positions [m], shape (P, 3), modified in place.
        w: Effective inverse masses, shape (P,).
        anchors: Anchor particle per gripper or -1, shape (G,).
        lengths: Maximum distance of each particle from each anchor [m], shape (G, P).
        reaction: Impulses on the grippers [N s], shape (G + K, 3); gripper g's row gains
            minus the momentum each correction gives a free particle.
        inv_dt: 1 / substep [1/s].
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
            momentum = s * inv_dt / w[i]
            reaction[g, 0] -= momentum * dx
            reaction[g, 1] -= momentum * dy
            reaction[g, 2] -= momentum * dz
