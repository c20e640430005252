"""The vertex-triangle contact list against brute force, and the strain limiter's quick test.

The list builder (:func:`clothlab.sim.thin_contact.build_vertex_triangle_pairs`) skips most
candidates with a column hash and a plane test; these tests check that it lists exactly the
pairs a search over all vertex-triangle pairs finds, in the documented order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from clothlab.cloth import build_mesh, square
from clothlab.sim import ClothSim
from clothlab.sim.constraints import limit_strain
from clothlab.sim.thin_contact import build_vertex_triangle_pairs

RADIUS = 0.011  # thickness 3 mm + skin 8 mm [m]


def _point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Distance [m] from p to triangle abc (Ericson, Real-Time Collision Detection, 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0 and d2 <= 0:
        return np.linalg.norm(p - a)
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0 and d4 <= d3:
        return np.linalg.norm(p - b)
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return np.linalg.norm(p - (a + d1 / (d1 - d3) * ab))
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0 and d5 <= d6:
        return np.linalg.norm(p - c)
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return np.linalg.norm(p - (a + d2 / (d2 - d6) * ac))
    va = d3 * d6 - d5 * d4
    if va <= 0 and d4 - d3 >= 0 and d5 - d6 >= 0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return np.linalg.norm(p - (b + t * (c - b)))
    denominator = 1.0 / (va + vb + vc)
    return np.linalg.norm(p - (a + ab * vb * denominator + ac * vc * denominator))


def _folded_cloth(seed: int, resolution: int = 14) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 0.3 m cloth folded over twice into four layers about 4 mm apart, jittered: many
    vertex-triangle pairs within reach, at every distance. Returns rest uv, positions and
    triangles."""
    mesh = build_mesh(square(0.3, resolution))
    uv = mesh.rest_positions
    rng = np.random.default_rng(seed)
    x = np.concatenate([uv, np.zeros((len(uv), 1))], axis=1)
    for axis, height in ((0, 0.004), (1, 0.008)):
        beyond = x[:, axis] > 0.0  # the rest shape is centred: fold about the middle
        x[beyond, axis] = -x[beyond, axis]
        x[beyond, 2] = height - x[beyond, 2]
    x += rng.normal(0.0, 0.0015, x.shape)
    x[:, :2] += rng.uniform(-1.0, 1.0, 2)  # anywhere, negative cells too
    return uv, x, mesh.triangles


def _build(uv, x, x_prev, triangles, cell_size, exclusion, capacity=None):
    num_particles = len(x)
    table = 1 << max(4, math.ceil(math.log2(2 * num_particles)))
    capacity = capacity or 24 * num_particles
    pairs = np.zeros((capacity, 2), dtype=np.int32)
    sides = np.zeros(capacity)
    count, dropped = build_vertex_triangle_pairs(
        x,
        x_prev,
        triangles.astype(np.int32),
        uv,
        RADIUS,
        exclusion,
        cell_size,
        np.zeros(table + 1, dtype=np.int64),
        np.zeros(num_particles, dtype=np.int64),
        np.zeros((num_particles, 3), dtype=np.int64),
        pairs,
        sides,
    )
    return pairs[:count], sides[:count], dropped


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_contact_list_matches_brute_force_in_order(seed):
    uv, x, triangles = _folded_cloth(seed)
    x_prev = x + np.random.default_rng(100 + seed).normal(0.0, 1e-4, x.shape)
    edge = 0.3 / 13
    exclusion, cell_size = 1.5 * edge, max(RADIUS, edge)
    pairs, sides, dropped = _build(uv, x, x_prev, triangles, cell_size, exclusion)
    assert dropped == 0
    expected, borderline = set(), set()
    for t, (a, b, c) in enumerate(triangles):
        rest_gap = np.linalg.norm(uv[:, None] - uv[[a, b, c]][None], axis=2).min(axis=1)
        for p in np.flatnonzero(rest_gap >= exclusion):
            distance = _point_triangle_distance(x[p], x[a], x[b], x[c])
            if abs(distance - RADIUS) < 1e-9:
                borderline.add((p, t))
            elif distance < RADIUS:
                expected.add((p, t))
    listed = {(int(p), int(t)) for p, t in pairs}
    assert len(expected) > 500  # the scene has contact
    assert listed - borderline == expected - borderline
    # Listed by triangle, then the vertex's cell (x, y, z), then the vertex.
    cells = np.floor(x[pairs[:, 0]] / cell_size).astype(np.int64)
    keys = list(zip(pairs[:, 1], cells[:, 0], cells[:, 1], cells[:, 2], pairs[:, 0], strict=True))
    assert keys == sorted(keys)
    # The side is the vertex's side of the triangle's plane at the start of the substep.
    a, b, c = (x_prev[triangles[pairs[:, 1], k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    along = np.einsum("ij,ij->i", x_prev[pairs[:, 0]] - a, normal)
    clear = np.abs(along) > 1e-12
    assert np.array_equal(sides[clear], np.where(along[clear] >= 0, 1.0, -1.0))


def test_contact_list_beyond_capacity_keeps_the_first_pairs_and_counts_the_rest():
    uv, x, triangles = _folded_cloth(3)
    edge = 0.3 / 13
    settings = (max(RADIUS, edge), 1.5 * edge)
    full, _, _ = _build(uv, x, x, triangles, *settings)
    capped, _, dropped = _build(uv, x, x, triangles, *settings, capacity=100)
    assert len(capped) == 100
    assert dropped == len(full) - 100
    assert np.array_equal(capped, full[:100])


def _limit(x, rest, tolerance=0.005):
    constraints = np.array([[0, 1]], dtype=np.int32)
    w = np.ones(2)
    reaction = np.zeros((1, 3))
    held_by = np.full(2, -1, dtype=np.int32)
    rest_length = np.array([rest])
    args = (rest_length, 1, False, tolerance, held_by, reaction, 1.0)
    worst, corrections = limit_strain(x, w, constraints, *args)
    assert corrections == (worst > 0.0)
    return worst, np.linalg.norm(x[0] - x[1])


@pytest.mark.parametrize("relative", [1e-13, 1e-11, 1e-6, 0.02])
def test_strain_limiter_corrects_edges_just_over_the_limit(relative):
    limit = 0.02 * 1.005
    x = np.array([[0.0, 0.0, 0.0], [limit * (1.0 + relative), 0.0, 0.0]])
    worst, length = _limit(x, 0.02)
    assert worst == pytest.approx(1.005 * (1.0 + relative) - 1.0, rel=1e-9)
    assert length == pytest.approx(limit, rel=1e-14)


@pytest.mark.parametrize("relative", [1e-13, 1e-9, 1e-3])
def test_strain_limiter_leaves_edges_within_the_limit(relative):
    limit = 0.02 * 1.005
    x = np.array([[0.0, 0.0, 0.0], [limit * (1.0 - relative), 0.0, 0.0]])
    before = x.copy()
    worst, _ = _limit(x, 0.02)
    assert worst == 0.0
    assert np.array_equal(x, before)


def test_limiter_work_reports_sweeps_and_corrections(towel):
    sim = ClothSim(towel, 2, grippers=1)
    sim.step(30)  # flat on the table: one sweep finds nothing to correct
    np.testing.assert_array_equal(sim.limiter_work, [[1.0, 0.0], [1.0, 0.0]])
    corner = sim.positions[:, sim.mesh.corner_indices[[0]]]
    sim.teleport_grippers(corner)
    sim.close_grippers()
    lifted = corner.copy()
    lifted[..., 2] += 0.3
    sim.set_gripper_targets(lifted)
    sim.step(20)  # lifting by a corner stretches the edges near it
    sweeps, corrections = sim.limiter_work.T
    assert np.all(sweeps > 1.0) and np.all(sweeps <= sim.config.strain_limiting)
    assert np.all(corrections > 0.0)
