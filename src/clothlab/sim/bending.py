"""Implicit bending: one banded linear solve per bending step (compiled).

Why implicit, and why not a constraint: the bending energy ``B / 2 * sum_e |y_e|^2`` with
``y_e = sum_n k_en x_n`` (:func:`clothlab.sim.topology.bending_stencils`) is quadratic with a
constant Hessian ``B H``, ``H = sum_e k_e k_e^T``. Treated as XPBD constraints in a
Gauss-Seidel sweep it is only as stiff as one sweep can propagate, so a cantilever came out far
too soft, and softer on finer meshes; as an explicit force it is unstable on fine meshes
at a realistic stiffness. The backward-Euler step of the bending force alone,

    (M / dt^2 + B H) dx = -B H x~,

is stable for any stiffness and mesh. ``M / dt^2 + B H`` is constant between grasps, so it is
factorized once (banded Cholesky; particles reordered to a small bandwidth) and every step
costs one forward and one backward substitution for the three coordinates (the step is taken
every ``SimConfig.bending_interval`` substeps). Held particles are kinematic: their rows are
replaced by the identity and they do not move.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy.sparse import coo_matrix

from clothlab.sim.collision import FASTMATH


def banded_hessian(
    num_particles: int, stencils: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The bending Hessian ``H`` in lower band storage, in a bandwidth-reducing order.

    Args:
        num_particles: P.
        stencils: Bending stencils, shape (S, 4).
        weights: Their weights [1/m], shape (S, 4).

    Returns:
        ``(order, band)``: ``order[r]`` is the particle in row ``r`` (shape (P,)) and
        ``band[r, d] = H[r, r - d]`` in that order, shape (P, bandwidth + 1) [1/m^2].
    """
    rows = np.repeat(stencils, 4, axis=1).ravel()
    cols = np.tile(stencils, (1, 4)).ravel()
    values = (weights[:, :, None] * weights[:, None, :]).reshape(len(stencils), 16).ravel()
    hessian = coo_matrix((values, (rows, cols)), shape=(num_particles, num_particles)).tocsr()
    hessian.sum_duplicates()
    pattern = hessian.copy()
    pattern.data[:] = 1.0
    order = reverse_cuthill_mckee(pattern)
    natural = np.abs(hessian.tocoo().row - hessian.tocoo().col).max(initial=0)
    permuted = hessian[order][:, order].tocoo()
    if np.abs(permuted.row - permuted.col).max(initial=0) >= natural:
        order = np.arange(num_particles, dtype=np.int64)  # the natural order is as good
        permuted = hessian.tocoo()
    bandwidth = int(np.abs(permuted.row - permuted.col).max(initial=0))
    band = np.zeros((num_particles, bandwidth + 1))
    lower = permuted.row >= permuted.col
    np.add.at(
        band, (permuted.row[lower], permuted.row[lower] - permuted.col[lower]), permuted.data[lower]
    )
    return order, band


def reverse_cuthill_mckee(pattern) -> np.ndarray:
    """A bandwidth-reducing order of a symmetric sparsity pattern (reverse Cuthill-McKee).

    Each connected component is searched breadth first from its lowest-degree node, neighbours
    in order of increasing degree, ties broken by index. Why not scipy's: its ties follow
    numpy's unstable sort, whose AVX-512 and AVX2 versions order equal keys differently, and a
    different order changes the rounding of every bending step (and so every start set).

    Args:
        pattern: Symmetric matrix in CSR form; only its structure is used, shape (P, P).

    Returns:
        Particle of each row, shape (P,), int64.
    """
    indptr, indices = pattern.indptr, pattern.indices
    size = pattern.shape[0]
    degree = np.diff(indptr)
    visited = np.zeros(size, dtype=bool)
    order: list[int] = []
    for start in np.lexsort((np.arange(size), degree)):
        if visited[start]:
            continue
        visited[start] = True
        queue, head = [int(start)], 0
        while head < len(queue):
            node = queue[head]
            head += 1
            fresh = [int(j) for j in indices[indptr[node] : indptr[node + 1]] if not visited[j]]
            fresh.sort(key=lambda j: (degree[j], j))
            for j in fresh:
                visited[j] = True
            queue.extend(fresh)
        order.extend(queue)
    return np.asarray(order[::-1], dtype=np.int64)


@nb.njit(cache=True, fastmath=FASTMATH)
def factorize(band, order, w, stiffness, dt, factor, factor_t):
    """Cholesky factor of ``M / dt^2 + stiffness * H`` in band storage (rows of held
    particles, ``w == 0``, replaced by the identity).

    Args:
        band: ``H`` in band storage, shape (P, D + 1).
        order: Particle of each row, shape (P,).
        w: Effective inverse masses [1/kg], shape (P,).
        stiffness: Bending stiffness at this cloth's scale [N*m].
        dt: Substep [s].
        factor: Output lower factor, ``factor[r, d] = L[r, r - d]``, shape (P, D + 1).
        factor_t: Output transposed factor, ``factor_t[r, d] = L[r + d, r]``, shape (P, D + 1)
            (so that the backward substitution reads memory in order).
    """
    size, width = band.shape[0], band.shape[1] - 1
    inv_dt_sq = 1.0 / (dt * dt)
    for r in range(size):
        held_r = w[order[r]] == 0.0
        for d in range(width, -1, -1):  # columns left to right: L[r, k < c] come first
            c = r - d
            if c < 0:
                factor[r, d] = 0.0
                continue
            held_c = w[order[c]] == 0.0
            if held_r or held_c:
                value = 1.0 if d == 0 else 0.0
            else:
                value = stiffness * band[r, d]
                if d == 0:
                    value += inv_dt_sq / w[order[r]]
            # value - sum_k L[r, k] L[c, k] over the columns k < c both rows reach
            for k in range(max(0, r - width), c):
                value -= factor[r, r - k] * factor[c, c - k]
            if d == 0:
                factor[r, 0] = math.sqrt(value)
            else:
                factor[r, d] = value / factor[c, 0]
    factor_t[:] = 0.0
    for r in range(size):
        for d in range(width + 1):
            if r - d >= 0:
                factor_t[r - d, d] = factor[r, d]


@nb.njit(cache=True, fastmath=FASTMATH)
def solve_bending(x, w, stencils, weights, stiffness, rows, factor, factor_t, fraction, z, step):
    """The implicit bending step ``dx`` of the module docstring, spread over the substeps.

    Args:
        x: Predicted positions x~ [m], shape (P, 3).
        w: Effective inverse masses [1/kg], shape (P,).
        stencils: Bending stencils, shape (S, 4).
        weights: Their weights [1/m], shape (S, 4).
        stiffness: Bending stiffness at this cloth's scale [N*m].
        rows: Row of each particle in the factor (inverse of ``order``), shape (P,).
        factor: Lower Cholesky factor from :func:`factorize`, shape (P, D + 1).
        factor_t: Its transpose in band storage, shape (P, D + 1).
        fraction: ``dt / T`` for a step ``T`` taken every ``n = T / dt`` substeps. ``step``
            receives ``fraction**2 * dx``, the position change of one substep under the
            constant acceleration ``dx / T^2``; the caller adds it in each of the ``n``
            substeps, so the velocity changes by ``dx / T`` over the step as in backward
            Euler, and the cloth feels a steady force. Why not all of it at once: a push every
            ``n``-th substep that contacts and the strain limiter absorb only partly set a
            resting cloth vibrating at half the substep rate (a crumpled pile at 17 mm/s).
        z: Scratch, shape (P, 3).
        step: Output, the per-substep displacement of each particle [m], shape (P, 3); zero
            for held particles.
        z: Scratch, shape (P, 3).
    """
    size, width = factor.shape[0], factor.shape[1] - 1
    z[:] = 0.0  # -stiffness * H x~, in row order
    for e in range(stencils.shape[0]):
        yx, yy, yz = 0.0, 0.0, 0.0
        for n in range(4):
            i = stencils[e, n]
            k = weights[e, n]
            yx += k * x[i, 0]
            yy += k * x[i, 1]
            yz += k * x[i, 2]
        for n in range(4):
            r = rows[stencils[e, n]]
            f = stiffness * weights[e, n]
            z[r, 0] -= f * yx
            z[r, 1] -= f * yy
            z[r, 2] -= f * yz
    for i in range(size):
        if w[i] == 0.0:
            r = rows[i]
            z[r, 0] = 0.0
            z[r, 1] = 0.0
            z[r, 2] = 0.0
    for r in range(size):  # L z' = z
        s0, s1, s2 = z[r, 0], z[r, 1], z[r, 2]
        for d in range(1, min(r, width) + 1):
            f = factor[r, d]
            s0 -= f * z[r - d, 0]
            s1 -= f * z[r - d, 1]
            s2 -= f * z[r - d, 2]
        inv = 1.0 / factor[r, 0]
        z[r, 0], z[r, 1], z[r, 2] = s0 * inv, s1 * inv, s2 * inv
    for r in range(size - 1, -1, -1):  # L^T dx = z'
        s0, s1, s2 = z[r, 0], z[r, 1], z[r, 2]
        for d in range(1, min(size - 1 - r, width) + 1):
            f = factor_t[r, d]
            s0 -= f * z[r + d, 0]
            s1 -= f * z[r + d, 1]
            s2 -= f * z[r + d, 2]
        inv = 1.0 / factor[r, 0]
        z[r, 0], z[r, 1], z[r, 2] = s0 * inv, s1 * inv, s2 * inv
    scale = fraction * fraction
    for i in range(size):
        r = rows[i]
        for k in range(3):
            step[i, k] = scale * z[r, k] if w[i] > 0.0 else 0.0


@nb.njit(cache=True, fastmath=FASTMATH)
def refactorize_if_changed(w, stiffness, dt, topology, scratch, env):
    """Factorizes environment ``env``'s bending system again if its held particles, its
    stiffness or the bending step changed since the last factorization."""
    w_factored, key = scratch.w_factored[env], scratch.factored_for[env]
    changed = key[0] != stiffness or key[1] != dt
    for i in range(w.shape[0]):
        if w[i] != w_factored[i]:
            changed = True
            break
    if not changed:
        return
    factorize(
        topology.bend_band,
        topology.bend_order,
        w,
        stiffness,
        dt,
        scratch.bend_factor[env],
        scratch.bend_factor_t[env],
    )
    w_factored[:] = w
    key[0] = stiffness
    key[1] = dt
