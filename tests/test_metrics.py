"""Metrics on simulated images and on real-image files (masks, millimetre depth PNGs)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from clothlab.cloth import make_cloth
from clothlab.metrics import (
    corner_visibility,
    coverage,
    coverage_from_reference,
    iou,
    layer_statistics,
    load_depth,
    load_mask,
    mask_corners,
    outline_corners,
    projected_area,
    rectangularity,
    save_depth,
    save_mask,
    wrinkliness,
)
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim


def test_rectangularity_of_simple_shapes():
    rectangle = np.zeros((100, 100), bool)
    rectangle[20:60, 10:90] = True
    assert rectangularity(rectangle) == pytest.approx(1.0, abs=0.01)
    triangle = np.zeros((100, 100), np.uint8)
    cv2.fillPoly(triangle, [np.array([[10, 90], [90, 90], [50, 10]])], 1)
    assert rectangularity(triangle.astype(bool)) == pytest.approx(0.5, abs=0.03)
    assert rectangularity(np.zeros((10, 10), bool)) == 0.0


def test_iou_and_reference_coverage():
    a = np.zeros((10, 10), bool)
    a[:5] = True
    b = np.zeros((10, 10), bool)
    b[:, :5] = True
    assert iou(a, b) == pytest.approx(25 / 75)
    assert iou(a, a) == 1.0
    assert coverage_from_reference(a, np.ones((10, 10), bool)) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="differ in size"):
        iou(a, np.ones((5, 5), bool))


def test_projected_area_needs_a_scale():
    mask = np.ones((4, 4), bool)
    assert projected_area(mask, pixel_area=0.01) == pytest.approx(0.16)
    with pytest.raises(ValueError, match="pixel_area or a camera"):
        projected_area(mask)
    with pytest.raises(ValueError, match="depth"):
        projected_area(mask, Camera.top_down(resolution=4, projection="pinhole"))


def test_mask_corners_find_the_four_corners_of_a_rectangle():
    mask = np.zeros((80, 80), bool)
    mask[10:50, 20:70] = True
    corners = mask_corners(mask)
    expected = {(20, 10), (69, 10), (69, 49), (20, 49)}
    assert {tuple(int(round(c)) for c in corner) for corner in corners} == expected


def test_outline_corners_keep_the_sharp_convex_corners_and_no_inward_one():
    # An L: five convex right angles and one inward (reflex) corner at (49, 50).
    mask = np.zeros((100, 100), bool)
    mask[10:90, 10:50] = True
    mask[50:90, 10:90] = True
    expected = {(10, 10), (49, 10), (89, 50), (89, 89), (10, 89)}
    for image in (mask, mask[:, ::-1]):  # either winding of the contour
        corners = outline_corners(image, 2.0)
        found = {tuple(int(round(c)) for c in corner) for corner in corners}
        if image is not mask:
            found = {(99 - u, v) for u, v in found}
        assert found == expected
    # A right triangle's 45-degree corners stay under 60 degrees; its right angle does not.
    triangle = np.tril(np.ones((60, 60), bool))
    assert len(outline_corners(triangle, 2.0, max_angle=60.0)) == 2
    assert len(outline_corners(triangle, 2.0, max_angle=100.0)) == 3
    assert outline_corners(np.zeros((10, 10), bool), 2.0).shape == (0, 2)
    with pytest.raises(ValueError, match="tolerance"):
        outline_corners(mask, 0.0)
    with pytest.raises(ValueError, match="max_angle"):
        outline_corners(mask, 2.0, max_angle=200.0)


def test_layers_and_wrinkles():
    layers = np.array([[0, 1, 1], [2, 2, 3]], np.uint8)
    stats = layer_statistics(layers)
    assert stats["mean_layers"] == pytest.approx(9 / 5)
    assert stats["double"] == pytest.approx(0.4)
    flat = np.full((20, 20), 0.9)
    tilted = flat + np.linspace(0, 0.1, 20)[None, :]
    mask = np.ones((20, 20), bool)
    assert wrinkliness(tilted, mask) == pytest.approx(0.0, abs=1e-9)
    bumpy = tilted + 0.01 * np.sin(np.arange(20))[:, None]
    assert wrinkliness(bumpy, mask) > 0.005


def test_metrics_from_png_files_equal_the_simulators(tmp_path):
    sim = ClothSim(make_cloth("square-0.35"), grippers=0)
    sim.reset(sim.flat_positions(yaw=0.4))
    camera = Camera.top_down(resolution=96, extent=0.6, projection="pinhole")
    images = Renderer(camera, sim.mesh).render(sim.positions)
    save_mask(tmp_path / "mask.png", images.mask[0])
    save_depth(tmp_path / "depth.png", images.depth[0])
    mask, depth = load_mask(tmp_path / "mask.png"), load_depth(tmp_path / "depth.png")
    assert np.array_equal(mask, images.mask[0])
    assert np.abs(depth - images.depth[0]).max() <= 0.0005 + 1e-6
    simulated = coverage(images.mask[0], sim.flat_areas[0], camera=camera, depth=images.depth[0])
    from_files = coverage(mask, sim.flat_areas[0], camera=camera, depth=depth)
    assert from_files == pytest.approx(simulated, abs=0.002)
    assert rectangularity(mask) == pytest.approx(rectangularity(images.mask[0]))
    assert wrinkliness(depth, mask) == pytest.approx(wrinkliness(images.depth[0], mask), abs=5e-4)


def test_missing_and_corrupt_image_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="no image"):
        load_mask(tmp_path / "nothing.png")
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"not a png")
    with pytest.raises(ValueError, match="cannot read"):
        load_depth(corrupt)


def test_corner_visibility_sees_top_corners_and_not_covered_ones():
    sim = ClothSim(make_cloth("square-0.35"), grippers=0)
    camera = Camera.top_down(resolution=128, extent=0.6)
    images = Renderer(camera, sim.mesh).render(sim.positions)
    corners = sim.positions[:, sim.mesh.corner_indices]
    _, visible = corner_visibility(corners, camera, images.depth)
    assert visible.all()
    hidden = corners.copy()
    hidden[..., 2] -= 0.05  # below the cloth surface / table
    _, visible = corner_visibility(hidden, camera, images.depth)
    assert not visible.any()
