"""Dual-arm circular fold arcs (seed 003)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clothlab.metrics import coverage
from clothlab.primitives import follow
from clothlab.primitives.fold_arcs import arc_duration, fold_arc, fold_retreat
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim

GRASPS = np.array([[-0.15, 0.2, 0.01], [0.15, 0.2, 0.01]])
LINE = (np.array([0.0, 0.0, 0.01]), np.array([1.0, 0.0, 0.0]))


def test_the_grippers_keep_their_distance_and_end_4_cm_above_the_mirrored_grasps():
    path = fold_arc(GRASPS, *LINE, num_frames=90)
    assert path.shape == (90, 2, 3)
    distance = np.linalg.norm(path[:, 0] - path[:, 1], axis=1)
    assert np.max(np.abs(distance - 0.3)) < 1e-3, "constant distance within 1 mm"
    mirrored = GRASPS * [1.0, -1.0, 1.0]
    assert np.allclose(path[-1], mirrored + [0.0, 0.0, 0.04], atol=1e-9)
    assert path[1, 0, 2] > GRASPS[0, 2], "the grippers rise first"
    assert np.all(path[..., 2] >= 0.01 - 1e-9), "never below the grasp height"


def test_the_arc_turns_upward_from_either_side_and_for_batches():
    near = GRASPS * [1.0, -1.0, 1.0]
    path = fold_arc(near, *LINE, num_frames=30)
    assert path[1, 0, 2] > near[0, 2] and np.allclose(path[-1, :, 1], 0.2)
    batch = np.stack([GRASPS, GRASPS + [0.0, 0.05, 0.0]])
    paths = fold_arc(batch, *LINE, num_frames=30)
    assert paths.shape == (30, 2, 2, 3)
    assert np.allclose(paths[:, 0], fold_arc(GRASPS, *LINE, num_frames=30))


def test_a_quarter_arc_and_the_retreat():
    path = fold_arc(GRASPS, *LINE, num_frames=40, angle=math.pi / 2, end_lift=0.0)
    assert np.allclose(path[-1, :, 1], 0.0, atol=1e-9)
    assert np.allclose(path[-1, :, 2], 0.01 + 0.2)
    ends = fold_arc(GRASPS, *LINE, num_frames=40)[-1]
    back = fold_retreat(ends, *LINE, distance=0.03, num_frames=20)
    assert np.allclose(back[-1] - ends, [[0.0, 0.03, 0.0]] * 2), "back towards the fold line"


def test_an_arc_lasts_its_length_over_the_speed():
    assert arc_duration(GRASPS, *LINE, speed=0.2) == pytest.approx(math.pi * 0.2 / 0.2)
    assert arc_duration(GRASPS, *LINE, angle=math.pi / 2, speed=0.1) == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="speed"):
        arc_duration(GRASPS, *LINE, speed=0.0)


def test_bad_arcs_are_refused():
    with pytest.raises(ValueError, match="horizontal"):
        fold_arc(GRASPS, LINE[0], np.array([0.0, 1.0, 1.0]), 10)
    with pytest.raises(ValueError, match="one side"):
        fold_arc(np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]]), *LINE, num_frames=10)
    with pytest.raises(ValueError, match="on the fold line"):
        fold_arc(np.array([[0.1, 0.0, 0.01]]), *LINE, num_frames=10)
    with pytest.raises(ValueError, match="NaN"):
        fold_arc(GRASPS * np.nan, *LINE, num_frames=10)
    with pytest.raises(ValueError, match="angle"):
        fold_arc(GRASPS, *LINE, num_frames=10, angle=4.0)
    with pytest.raises(ValueError, match="num_frames"):
        fold_arc(GRASPS, *LINE, num_frames=0)


def test_a_fold_arc_folds_a_towel_in_half_corner_onto_corner(towel):
    sim = ClothSim(towel, grippers=2)
    corners = sim.mesh.corner_indices
    x = sim.positions[0]
    far = x[corners[[3, 2]]]  # the edge at +y
    near = x[corners[[0, 1]]].copy()
    sim.teleport_grippers(far[None])
    sim.close_grippers()
    line = (np.array([0.0, 0.0, far[0, 2]]), np.array([1.0, 0.0, 0.0]))
    path = fold_arc(far, *line, num_frames=90)
    follow(sim, path[:, None])
    follow(sim, fold_retreat(path[-1], *line, distance=0.0, num_frames=30, lower=0.035)[:, None])
    sim.open_grippers()
    sim.step(60)
    assert not sim.diverged[0]
    camera = Camera.top_down(resolution=128, extent=0.6)
    mask = Renderer(camera, sim.mesh).render(sim.positions).mask
    assert coverage(mask, sim.mesh.area, camera=camera)[0] == pytest.approx(0.5, abs=0.06)
    x = sim.positions[0]
    error = np.linalg.norm(x[corners[[3, 2]], :2] - x[corners[[0, 1]], :2], axis=1)
    assert error.max() < 0.01, "the folded corners lie on the near corners within 1 cm"
    drag = np.linalg.norm(x[corners[[0, 1]], :2] - near[:, :2], axis=1)
    assert drag.max() < 0.01, "the lower layer stays where it lay"


def test_without_the_end_lift_the_lower_layer_stays_where_it_lay(towel):
    """A flat arc, laid down without a retreat, leaves both layers within 1 cm."""
    sim = ClothSim(towel, grippers=2)
    corners = sim.mesh.corner_indices
    x = sim.positions[0]
    far, near = x[corners[[3, 2]]], x[corners[[0, 1]], :2].copy()
    sim.teleport_grippers(far[None])
    sim.close_grippers()
    line = (np.array([0.0, 0.0, far[0, 2]]), np.array([1.0, 0.0, 0.0]))
    follow(sim, fold_arc(far, *line, num_frames=90, end_lift=0.0)[:, None])
    sim.open_grippers()
    sim.step(60)
    x = sim.positions[0]
    assert np.linalg.norm(x[corners[[0, 1]], :2] - near, axis=1).max() < 0.01
    assert np.linalg.norm(x[corners[[3, 2]], :2] - near, axis=1).max() < 0.01
