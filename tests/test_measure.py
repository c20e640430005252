"""Metrics of real photos: segmentation, table plane, layers, depth files, `clothlab measure`.

The "photos" are renderings made hard the way real ones are: a tilted pinhole camera, a
textured table as bright as the cloth, uneven light, colour noise, and a depth map with
2 mm noise and missing readings (0).
"""

from __future__ import annotations

import json

import imageio.v3 as iio
import numpy as np
import pytest

from clothlab.cli import main
from clothlab.cloth import build_mesh, make_cloth
from clothlab.metrics import iou, load_mask, save_mask
from clothlab.metrics.io import load_depth, save_depth
from clothlab.perception import (
    count_markers,
    fabric_features,
    fit_table_plane,
    height_above_table,
    layers_from_height,
    markers_found,
    segment_cloth,
    table_pixel_area,
)
from clothlab.render import Appearance, Camera, Renderer

WIDTH, HEIGHT = 320, 240
THICKNESS = 0.002  # [m] of one layer


def tilted_camera(tilt_degrees: float = 15.0) -> Camera:
    """A pinhole camera 0.9 m above the table, looking down, tilted about x."""
    tilt = np.radians(tilt_degrees)
    # Camera axes in the world: x right, y down (in the image), z forward (the view).
    forward = np.array([0.0, np.sin(tilt), -np.cos(tilt)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(forward, right)
    position = -0.9 / np.cos(tilt) * forward
    focal = 300.0
    return Camera(
        width=WIDTH,
        height=HEIGHT,
        fx=focal,
        fy=focal,
        cx=(WIDTH - 1) / 2,
        cy=(HEIGHT - 1) / 2,
        position=tuple(position),
        rotation=tuple(np.column_stack([right, down, forward]).ravel()),
        projection="pinhole",
    )


def photo(positions, mesh, camera, seed=0, front=(0.8, 0.78, 0.72)):
    """A hard photo (RGB uint8, depth with noise and holes) and the true mask."""
    rng = np.random.default_rng(seed)
    appearance = Appearance(front_color=front, back_color=front, background_color=(0.62, 0.5, 0.38))
    out = Renderer(camera, mesh, appearance).render(positions[None])
    rgb = out.rgb[0].astype(np.float64)
    u = np.arange(WIDTH)[None, :]
    grain = 1.0 + 0.08 * np.sin(u / 3.0 + 2 * np.sin(np.arange(HEIGHT)[:, None] / 17.0))
    light = np.linspace(1.15, 0.85, WIDTH)[None, :] * np.linspace(1.05, 0.95, HEIGHT)[:, None]
    table = ~out.mask[0]
    rgb[table] *= grain[table][:, None]
    rgb = rgb * light[..., None] + rng.normal(0, 4.0, rgb.shape)
    depth = out.depth[0] + rng.normal(0, 0.002, out.depth[0].shape)
    depth[rng.random(depth.shape) < 0.03] = 0.0  # missing readings
    return np.clip(rgb, 0, 255).astype(np.uint8), depth.astype(np.float32), out.mask[0]


def flat_square(side=0.35, yaw=0.3):
    mesh = build_mesh(make_cloth("square-0.35").scaled(side / 0.35))
    rest = mesh.rest_positions
    rotation = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    xy = rest @ rotation.T + [0.02, 0.03]
    return mesh, np.column_stack([xy, np.full(len(xy), THICKNESS)])  # the top surface


def folded_square():
    """A square folded along its diagonal: one triangle of two layers 2 mm thick each (top
    surfaces at 2 and 4 mm)."""
    mesh, positions = flat_square(yaw=0.0)
    x, y = positions[:, 0] - 0.02, positions[:, 1] - 0.03
    flap = x + y > 0
    folded = positions.copy()
    folded[flap, 0] = -y[flap] + 0.02
    folded[flap, 1] = -x[flap] + 0.03
    folded[flap, 2] = 2 * THICKNESS
    return mesh, folded


def test_table_plane_fit_recovers_the_tilt_through_noise_and_holes():
    mesh, positions = flat_square()
    camera = tilted_camera(15.0)
    _, depth, _ = photo(positions, mesh, camera)
    plane = fit_table_plane(depth, camera)
    up_in_camera = camera.rotation_matrix.T @ np.array([0.0, 0.0, 1.0])
    assert np.degrees(np.arccos(np.clip(plane.normal @ up_in_camera, -1, 1))) < 0.5
    assert plane.residual < 0.003 and plane.inliers > 0.8
    height = height_above_table(depth, camera, plane)
    table = ~np.isnan(depth) & (height < 0.001)
    assert np.nanmedian(np.abs(height[table])) < 0.003


def test_colour_segmentation_finds_the_cloth_where_a_brightness_threshold_takes_the_table(
    tmp_path,
):
    mesh, positions = flat_square()
    rgb, _, truth = photo(positions, mesh, tilted_camera())
    iio.imwrite(tmp_path / "photo.png", rgb)
    brightness_mask = load_mask(tmp_path / "photo.png")  # the old way: marks the table too
    assert iou(brightness_mask, truth) < 0.5
    assert iou(segment_cloth(rgb), truth) > 0.93
    assert iou(segment_cloth(rgb, grabcut=False), truth) > 0.9


def test_depth_segmentation_and_exact_coverage_from_a_tilted_camera():
    mesh, positions = flat_square()
    camera = tilted_camera(20.0)
    rgb, depth, truth = photo(positions, mesh, camera)
    plane = fit_table_plane(depth, camera)
    mask = segment_cloth(rgb, depth=depth, camera=camera, plane=plane)
    assert iou(mask, truth) > 0.9
    # The true mask sized on the fitted plane gives the cloth's area to within 1.5 %.
    area = np.where(truth, table_pixel_area(camera, plane), 0.0).sum()
    assert area == pytest.approx(mesh.area, rel=0.015)
    # z^2 / (fx fy) alone undercounts a tilted view; the plane-aware area does not.
    naive = np.where(truth, np.nan_to_num(depth) ** 2 / (camera.fx * camera.fy), 0.0).sum()
    assert naive < 0.97 * mesh.area


def test_a_diagonal_fold_reads_as_two_layers():
    mesh, positions = folded_square()
    camera = tilted_camera(10.0)
    rgb, depth, truth = photo(positions, mesh, camera)
    plane = fit_table_plane(depth, camera)
    height = height_above_table(depth, camera, plane)
    layers = layers_from_height(height, truth, THICKNESS)
    inner = truth & np.roll(truth, 4, 0) & np.roll(truth, -4, 0)  # away from the outline
    assert np.mean(layers[inner] == 2) > 0.8
    assert layers[~truth].max() == 0


def test_depth_files_in_every_format_and_missing_readings(tmp_path):
    depth = np.full((6, 8), 0.8, np.float32)
    depth[2, 3] = np.nan
    save_depth(tmp_path / "d.png", depth)
    np.save(tmp_path / "d.npy", depth)
    np.save(tmp_path / "mm.npy", np.nan_to_num(depth * 1000).astype(np.uint16))
    np.savetxt(tmp_path / "d.txt", np.nan_to_num(depth * 1000), fmt="%d")
    np.savetxt(tmp_path / "m.csv", np.nan_to_num(depth), delimiter=",", fmt="%.4f")
    for name in ("d.png", "d.npy", "mm.npy", "d.txt", "m.csv"):
        loaded = load_depth(tmp_path / name)
        assert loaded.shape == (6, 8) and np.isnan(loaded[2, 3]), name
        assert np.nanmax(np.abs(loaded - 0.8)) < 1e-3, name
    (tmp_path / "bad.txt").write_text("1 2 x\n")
    with pytest.raises(ValueError, match="text depth matrix"):
        load_depth(tmp_path / "bad.txt")
    with pytest.raises(FileNotFoundError, match="no depth file"):
        load_depth(tmp_path / "none.npy")


def test_the_marker_detector_reports_no_markers_on_a_dark_table():
    mesh, positions = flat_square()
    camera = Camera.top_down(resolution=128, extent=0.7)
    dark_table = Appearance(front_color=(0.8, 0.8, 0.8), background_color=(0.05, 0.05, 0.05))
    out = Renderer(camera, mesh, dark_table).render(positions[None])
    features = fabric_features(out.rgb, out.depth, camera.plane_depth(0.0), 4)
    assert not markers_found(features)[0]
    marked = Renderer(camera, mesh, Appearance.fabric("white")).render(positions[None])
    assert markers_found(fabric_features(marked.rgb, marked.depth, camera.plane_depth(0.0), 4))[0]
    assert count_markers(marked.rgb[0]) == 4 and count_markers(out.rgb[0]) == 0
    blue = Renderer(camera, mesh, Appearance(front_color=(0.1, 0.2, 0.9))).render(positions[None])
    assert count_markers(blue.rgb[0]) == 0  # a blue cloth is not a blue marker


def test_measure_command_on_a_photo_with_depth(tmp_path, capsys):
    mesh, positions = flat_square()
    camera = tilted_camera(15.0)
    rgb, depth, truth = photo(positions, mesh, camera)
    iio.imwrite(tmp_path / "photo.png", rgb)
    save_depth(tmp_path / "depth.png", depth)
    save_mask(tmp_path / "truth.png", truth)
    (tmp_path / "camera.json").write_text(
        json.dumps({"fx": camera.fx, "fy": camera.fy, "cx": camera.cx, "cy": camera.cy})
    )
    main(
        [
            "measure",
            str(tmp_path / "photo.png"),
            "--depth",
            str(tmp_path / "depth.png"),
            "--camera",
            str(tmp_path / "camera.json"),
            "--mask",
            str(tmp_path / "truth.png"),
            "--flat-area",
            str(mesh.area),
            "--overlay",
            str(tmp_path / "overlay.png"),
            "--json",
            str(tmp_path / "out.json"),
        ]
    )
    result = json.loads((tmp_path / "out.json").read_text())
    for key in ("coverage", "iou", "rectangularity", "corners", "wrinkliness", "layers"):
        assert result[key] is not None, key
    assert result["coverage"] == pytest.approx(1.0, abs=0.05)
    assert result["iou"] > 0.9 and len(result["corners"]) == 4
    assert result["layers"]["single"] > 0.9
    assert 0.02 < result["depth_missing_fraction"] < 0.04
    assert iio.imread(tmp_path / "overlay.png").shape == (HEIGHT, WIDTH, 3)
    assert result["markers"] == 0
    with pytest.raises(SystemExit) as exit_info:
        main(["measure", str(tmp_path / "photo.png"), "--depth", str(tmp_path / "depth.png")])
    assert exit_info.value.code == 2 and "--camera" in capsys.readouterr().err
