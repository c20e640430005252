"""The IR tactile fingertip (seed 003): the simulated reading, its processing, and tracing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clothlab.cloth import build_mesh, square
from clothlab.perception.tactile import (
    adaptive_threshold,
    calibrate,
    estimate,
    fit_corner,
    fit_line,
    neighbour_pairs,
)
from clothlab.pipeline.tracing import CORNER, LOST, SLIPPING, TRACING, TracingConfig, tracing_step
from clothlab.primitives import follow, lift_and_place
from clothlab.render.tactile import (
    COLUMN_CELLS,
    NUM_CELLS,
    TactileConfig,
    cell_centres,
    layer_transmission_for,
    tactile_reading,
)
from clothlab.sim import ClothSim

#: Sensor frame facing a cloth in the vertical x-z plane: u = +x, v = +z, n = -y.
VERTICAL = np.stack([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]], axis=1)
#: Sensor frame over a cloth on the table: u = +x, v = +y, n = +z.
LEVEL = np.eye(3)
CENTRES = cell_centres()


def vertical_sheet(side=0.3, resolution=31, tilt_deg=0.0):
    """A flat square in the x-z plane (y = 0), turned by ``tilt_deg`` about y; its positions,
    triangles and corners ``(x, z)`` (counter-clockwise from bottom left)."""
    mesh = build_mesh(square(side, resolution))
    tilt = math.radians(tilt_deg)
    turn = np.array([[math.cos(tilt), -math.sin(tilt)], [math.sin(tilt), math.cos(tilt)]])
    flat = mesh.rest_positions @ turn.T
    positions = np.stack([flat[:, 0], np.zeros(len(flat)), flat[:, 1]], axis=1)
    half = side / 2
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]]) @ turn.T
    return positions, mesh.triangles, corners


def test_the_grid_is_hexagonal_with_columns_of_5_and_4_cells():
    assert NUM_CELLS == 32 and COLUMN_CELLS == (5, 4, 5, 4, 5, 4, 5)
    config = TactileConfig()
    assert np.ptp(CENTRES[:, 0]) == pytest.approx(config.width)
    assert np.ptp(CENTRES[:, 1]) == pytest.approx(config.height)
    neighbours = np.bincount(neighbour_pairs(CENTRES).ravel(), minlength=NUM_CELLS)
    assert neighbours.max() == 6, "an inner cell of a hexagonal grid has six neighbours"
    assert neighbours.min() >= 2


def test_zero_one_and_two_layers_read_255_t_and_t_squared():
    positions, triangles, _ = vertical_sheet()
    t = TactileConfig().layer_transmission
    nothing = tactile_reading(positions, triangles, [0.0, 0.0, 0.5], VERTICAL)
    one = tactile_reading(positions, triangles, [0.0, 0.0, 0.0], VERTICAL)
    two_sheets = np.concatenate([positions, positions + [0.0, 0.002, 0.0]])
    two_triangles = np.concatenate([triangles, triangles + len(positions)])
    two = tactile_reading(two_sheets, two_triangles, [0.0, 0.0, 0.0], VERTICAL)
    assert np.all(nothing == 255)
    assert np.all(one == round(255 * t))
    assert np.all(two == round(255 * t**2))
    # A layer farther from the mid-plane than the reach is not between the fingertips.
    far = np.concatenate([positions, positions + [0.0, 0.02, 0.0]])
    assert np.all(tactile_reading(far, two_triangles, [0.0, 0.0, 0.0], VERTICAL) == one)


def test_a_simulated_fold_reads_darker_than_a_single_layer(towel):
    sim = ClothSim(towel, num_envs=2, grippers=2)
    x = sim.positions
    corners = sim.mesh.corner_indices
    tips = x[:, corners[[3, 2]]].copy()  # the far edge onto the near one
    sim.teleport_grippers(tips)
    sim.close_grippers(np.array([[True, True], [False, False]]))  # env 1 stays flat
    goal = x[:, corners[[0, 1]]].copy()
    goal[..., 2] += 0.01
    follow(sim, lift_and_place(tips, goal, 0.1, 90))
    sim.open_grippers()
    sim.step(60)
    table = sim.thickness[0]  # the mid-plane between the two layers of the fold
    readings = [
        tactile_reading(sim.positions[env], sim.mesh.triangles, [0.0, -0.1, table], LEVEL)
        for env in (0, 1)
    ]
    folded, flat = (float(np.median(r)) for r in readings)
    t = TactileConfig().layer_transmission
    assert flat == pytest.approx(255 * t, abs=3)
    assert folded == pytest.approx(255 * t**2, abs=6)
    assert estimate(readings[0], CENTRES).threshold.has_edge is False


def test_transmission_falls_with_areal_density():
    assert layer_transmission_for(0.12) > layer_transmission_for(0.4) > 0
    with pytest.raises(ValueError, match="areal_density"):
        layer_transmission_for(0.0)


def test_calibration_scales_the_open_reading_to_255():
    open_reading = np.linspace(150, 250, NUM_CELLS)
    assert np.all(calibrate(open_reading, open_reading) == 255)
    half = calibrate(0.5 * open_reading, open_reading)
    assert np.all(np.abs(half.astype(int) - 128) <= 1)
    with pytest.raises(ValueError, match="positive"):
        calibrate(open_reading, np.zeros(NUM_CELLS))


def test_the_threshold_splits_at_the_largest_gap_and_needs_contrast():
    values = np.array([40.0] * 12 + [250.0] * 20)
    threshold = adaptive_threshold(values)
    assert threshold.level == pytest.approx(145.0) and threshold.has_edge
    assert not adaptive_threshold(np.array([180.0] * 16 + [240.0] * 16)).has_edge


def test_the_edge_line_follows_the_cloth_edge_and_a_corner_scores_high():
    for tilt in (-20.0, 0.0, 15.0):
        positions, triangles, corners = vertical_sheet(tilt_deg=tilt)
        middle = 0.5 * (corners[2] + corners[3])  # the top edge's middle
        reading = tactile_reading(positions, triangles, [middle[0], 0.0, middle[1]], VERTICAL)
        found = estimate(reading, CENTRES)
        assert math.degrees(found.edge.angle) == pytest.approx(tilt, abs=4.0)
        assert found.corner is None or found.corner.score < 0.5
    positions, triangles, corners = vertical_sheet(tilt_deg=10.0)
    at_corner = [corners[2][0], 0.0, corners[2][1]]
    found = estimate(tactile_reading(positions, triangles, at_corner, VERTICAL), CENTRES)
    assert found.corner.score > 0.6 and math.degrees(found.corner.angle) > 60
    assert np.linalg.norm(found.corner.apex) < 0.004, "the apex is the corner under the pad"


def test_line_and_corner_fits_on_exact_points():
    u = np.linspace(-0.01, 0.01, 9)
    line = fit_line(np.stack([u, 0.5 * u + 0.002], axis=1))
    assert line.angle == pytest.approx(math.atan(0.5)) and line.rms < 1e-12
    bend = np.concatenate([np.stack([u[:5], 0 * u[:5]], 1), np.stack([0 * u[5:], u[5:] - 0.01], 1)])
    corner = fit_corner(bend)
    assert corner.angle == pytest.approx(math.pi / 2, abs=0.05) and corner.score > 0.8
    with pytest.raises(ValueError, match="two points"):
        fit_line(np.zeros((1, 2)))


def test_tracing_follows_a_tilted_edge_and_stops_at_the_corner():
    positions, triangles, corners = vertical_sheet(tilt_deg=10.0)
    left, right = corners[3], corners[2]  # the top edge, rising to the right
    start = left + 0.25 * (right - left)
    sensor = np.array([start[0], 0.0, start[1] + 0.004])  # the edge 4 mm below the pad centre
    dt, offsets, status = 1.0 / 55.0, [], TRACING
    for _ in range(1000):
        command = tracing_step(tactile_reading(positions, triangles, sensor, VERTICAL), CENTRES)
        status = command.status
        if status != TRACING:
            break
        along = (sensor[0] - left[0]) / (right[0] - left[0])
        offsets.append(left[1] + along * (right[1] - left[1]) - sensor[2])
        sensor += dt * np.array([command.velocity[0], 0.0, command.velocity[1]])
    assert status == CORNER
    settled = np.abs(offsets[40:])
    assert settled.max() < 0.003, "the edge stays within 3 mm of the pad's reference"
    assert np.linalg.norm(sensor[[0, 2]] - right) < 0.025, "stops with the corner under the pad"


def test_tracing_reports_slipping_and_an_empty_gripper():
    positions, triangles, corners = vertical_sheet()
    top = corners[2][1]
    # Only the lowest cells are covered: the edge is about to leave the pad.
    edge_at_bottom = tactile_reading(positions, triangles, [0.0, 0.0, top + 0.0105], VERTICAL)
    assert tracing_step(edge_at_bottom, CENTRES).status == SLIPPING
    empty = tactile_reading(positions, triangles, [0.0, 0.0, top + 0.1], VERTICAL)
    command = tracing_step(empty, CENTRES)
    assert command.status == LOST and np.all(command.velocity == 0)
    # Fully covered: no edge in sight, the servo moves up (+v) to find it again.
    covered = tactile_reading(positions, triangles, [0.0, 0.0, 0.0], VERTICAL)
    command = tracing_step(covered, CENTRES)
    assert command.status == TRACING and command.velocity[1] > 0


def test_noise_is_seeded_and_bad_inputs_name_the_problem():
    positions, triangles, _ = vertical_sheet()
    noisy = TactileConfig(noise=3.0)
    a, b = (
        tactile_reading(
            positions, triangles, [0, 0, 0.15], VERTICAL, noisy, np.random.default_rng(1)
        )
        for _ in range(2)
    )
    assert np.array_equal(a, b) and a.dtype == np.uint8
    with pytest.raises(ValueError, match="rng"):
        tactile_reading(positions, triangles, [0, 0, 0], VERTICAL, noisy)
    with pytest.raises(ValueError, match="orthonormal"):
        tactile_reading(positions, triangles, [0, 0, 0], 2 * VERTICAL)
    with pytest.raises(ValueError, match="NaN"):
        tactile_reading(positions * np.nan, triangles, [0, 0, 0], VERTICAL)
    with pytest.raises(ValueError, match=r"\(P, 3\)"):
        tactile_reading(positions[:, :2], triangles, [0, 0, 0], VERTICAL)
    with pytest.raises(ValueError, match="NaN"):
        estimate(np.full(NUM_CELLS, np.nan), CENTRES)
    with pytest.raises(ValueError, match="centres"):
        estimate(np.zeros(NUM_CELLS), CENTRES[:5])
    with pytest.raises(ValueError, match="layer_transmission"):
        TactileConfig(layer_transmission=1.5)
    with pytest.raises(ValueError, match="speed"):
        TracingConfig(speed=0.0)
