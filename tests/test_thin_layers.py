"""Engine v2 checks in physical units: thin layers, presses, bending, air, materials."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clothlab.cloth import MATERIALS, Material, build_mesh, square, tshirt
from clothlab.primitives import follow, lift_and_place
from clothlab.reference.physics import cantilever, glide, terminal_velocity
from clothlab.sim import Box, Capsule, ClothSim
from clothlab.sim.thin_contact import count_inversions
from clothlab.sim.topology import build_topology
from test_physics import fold_in_half, layer_gap


def _fold_stack_twice(sim: ClothSim) -> None:
    """Folds a grid cloth in half (far edge onto near edge), then the two-layer stack in half
    again (right side onto left side, both layers pinched): four layers."""
    fold_in_half(sim)
    nx, ny = sim.mesh.grid_shape
    x = sim.positions[0]
    picks = [nx - 1, (ny // 2) * nx + nx - 1]  # right end of the near edge and of the crease
    places = [0, (ny // 2) * nx]
    tips = x[picks][None].copy()
    tips[..., 2] = sim.surface_height(tips[..., :2], radius=0.01)
    sim.teleport_grippers(tips)
    sim.close_grippers(top_layer_only=False)
    goal = x[places][None].copy()
    goal[..., 2] = tips[..., 2] + 0.01
    follow(sim, lift_and_place(tips, goal, 0.1, 90))
    sim.open_grippers()
    sim.step(60)


def test_a_towel_folded_twice_is_a_four_layer_stack_under_15_mm():
    sim = ClothSim(square(0.4, 15), grippers=2)
    _fold_stack_twice(sim)
    assert not sim.diverged[0]
    x = sim.positions[0]
    # The stack's height: the median over 2.5 cm cells of the highest cloth surface (the
    # crease loops of a 15x15 towel stand up higher, over a few cells).
    cells: dict[tuple[int, int], float] = {}
    for key, z in zip(map(tuple, np.floor(x[:, :2] / 0.025).astype(int)), x[:, 2], strict=True):
        cells[key] = max(cells.get(key, -1.0), z)
    height = float(np.median(list(cells.values()))) + 0.5 * sim.thickness[0]
    assert height <= 0.015
    assert height >= 3.5 * sim.thickness[0], "four layers, not merged into fewer"


@pytest.mark.parametrize("layers, bottom", [(1, 0.001), (2, 0.002)])
def test_a_box_pressed_onto_cloth_pushes_nothing_through_the_table_or_across_layers(layers, bottom):
    box = Box(half_extents=(0.08, 0.08, 0.02), position=(0.0, 0.0, 0.2))
    sim = ClothSim(square(0.4, 15), grippers=2, colliders=[box])
    if layers == 2:
        fold_in_half(sim)
    centre = sim.positions[0].mean(axis=0)
    start, end = np.array([centre[0], centre[1], 0.1]), np.array([*centre[:2], bottom + 0.02])
    crossings = []
    for k in range(60):
        sim.set_collider_targets((start + (end - start) * (k + 1) / 60)[None, None])
        sim.step(1)
        crossings.append(int(sim.layer_crossings[0]))
    sim.step(20)
    x = sim.positions[0]
    assert not sim.diverged[0], sim.divergence_reasons[0]
    assert np.sum(x[:, 2] < sim.table_heights[0]) == 0
    assert sim.max_penetration[0] <= 1e-6
    under = np.all(np.abs(x[:, :2] - centre[:2]) < 0.06, axis=1)
    assert x[under, 2].max() <= bottom + 1e-6, "the pressed cloth is squeezed under the box"
    assert max(crossings) == 0
    if layers == 2:
        rest = sim.mesh.rest_positions
        top = (rest[:, 1] > 0.02) & under
        bottom_layer = (rest[:, 1] < -0.02) & under
        assert np.all(layer_gap(x, top, bottom_layer) >= 0.0), "layer order is kept"


@pytest.mark.parametrize("shape", ["capsule", "box"])
def test_a_collider_moving_at_one_metre_per_second_sweeps_cloth_without_tunnelling(shape):
    collider = (
        Capsule(radius=0.01, half_length=0.3, position=(-0.3, 0.0, 0.0105), rotation=_about_z())
        if shape == "capsule"
        else Box(half_extents=(0.005, 0.3, 0.02), position=(-0.3, 0.0, 0.021))
    )
    sim = ClothSim(square(0.4, 15), grippers=0, colliders=[collider])
    start = sim.positions
    for k in range(20):  # 1 m/s for 1/3 s: from x = -0.3 to x = 0.033
        target = np.array([[[-0.3 + (k + 1) / 60, 0.0, collider.position[2]]]])
        sim.set_collider_targets(target)
        sim.step(1)
    x = sim.positions[0]
    assert not sim.diverged[0], sim.divergence_reasons[0]
    assert sim.max_penetration[0] <= 1e-6
    swept = start[0, :, 0] < -0.05
    # Tunnelling leaves cloth behind the collider at table level; cloth pushed into a pile
    # may lean back over the collider's top, which is not tunnelling.
    top = collider.position[2] + (0.01 if shape == "capsule" else 0.02)
    behind = x[:, 0] < 0.033 - 0.03
    assert not np.any(swept & behind & (x[:, 2] < top)), "the cloth in its way was pushed ahead"


def _about_z() -> tuple[float, ...]:
    """Rotation taking the capsule's local x axis to the world y axis."""
    return (0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def test_layer_crossings_are_counted_well_inside_a_triangle_only():
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.25, 0.25, -0.002]])
    triangles = np.array([[0, 1, 2]], dtype=np.int32)
    pairs = np.array([[3, 0]], dtype=np.int32)
    front = np.array([1.0])
    assert count_inversions(x, triangles, pairs, front, 1, 0.0005, 0.01) == 1
    assert count_inversions(x, triangles, pairs, -front, 1, 0.0005, 0.01) == 0
    x[3, :2] = (0.02, 0.02)  # at a corner: touching a crease, not crossing
    assert count_inversions(x, triangles, pairs, front, 1, 0.0005, 0.01) == 0


@pytest.mark.parametrize("mesh", [build_mesh(square(0.5, 20)), build_mesh(tshirt())])
def test_bending_energy_of_a_cylinder_is_b_a_over_2_r_squared_in_every_direction(mesh):
    topology = build_topology(mesh)
    rest, radius = mesh.rest_positions, 0.2
    for angle in (0.0, math.pi / 4, math.pi / 2, 0.3):
        along = np.array([math.cos(angle), math.sin(angle)])
        across = np.array([-along[1], along[0]])
        u, v = rest @ along, rest @ across
        x = (
            (radius * np.sin(u / radius))[:, None] * np.r_[along, 0.0]
            + v[:, None] * np.r_[across, 0.0]
            + (radius * (1 - np.cos(u / radius)))[:, None] * np.array([0.0, 0.0, 1.0])
        )
        y = np.einsum("ek,ekd->ed", topology.bend_weights, x[topology.bend_quads])
        energy_per_stiffness = 0.5 * np.sum(y**2)
        expected = 0.5 * mesh.area / radius**2
        assert energy_per_stiffness == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize("preset", ["cotton-towel", "denim"])
@pytest.mark.parametrize("resolution", [20, 40])
def test_cantilever_bending_length_matches_peirce_within_10_percent(preset, resolution):
    result = cantilever(MATERIALS[preset], resolution)
    assert result.relative_error < 0.10, result


def test_a_falling_sheet_reaches_the_flat_plate_terminal_velocity():
    result = terminal_velocity(MATERIALS["cotton-towel"])
    assert result.relative_error < 0.10, result


def test_a_sheet_launched_at_a_shallow_angle_glides_as_its_lift_to_drag_predicts():
    result = glide(MATERIALS["cotton-towel"])
    assert result.relative_error < 0.20, result
    no_lift = glide(Material(lift_slope=1e-3))
    assert no_lift.measured < 0.5 * result.measured, "lift, not drag, carries the glide"


def test_wind_carries_a_falling_cloth_downwind():
    sim = ClothSim(square(0.3, 10), 2, grippers=0, table_height=-10.0)
    sim.set_wind(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]))
    sim.reset(sim.flat_positions(height=0.0))
    sim.step(60)
    drift = sim.positions[:, :, 0].mean(axis=1)
    # A sheet falling flat meets a horizontal wind edge-on: skin friction alone carries it.
    assert abs(drift[0]) < 1e-3 and drift[1] > 0.02


@pytest.mark.parametrize(
    "field, value, unit",
    [
        ("bending_stiffness", -1e-5, "N\\*m"),
        ("stretch_stiffness", 0.0, "N/m"),
        ("areal_density", 50.0, "kg/m\\^2"),
        ("thickness", 0.2, "m"),
        ("lift_slope", 10.0, "1/rad"),
        ("normal_coefficient", float("nan"), "\\(coefficient\\)"),
    ],
)
def test_out_of_range_materials_name_the_field_and_its_unit(field, value, unit):
    with pytest.raises(ValueError, match=f"{field} must lie in .* {unit}"):
        Material(**{field: value})


def test_presets_have_the_bending_lengths_of_their_fabric_class():
    lengths = {name: m.bending_length for name, m in MATERIALS.items()}
    assert all(0.01 < c < 0.05 for c in lengths.values())
    assert lengths["cotton-shirt"] < lengths["denim"]


def test_a_pinch_takes_the_top_layer_or_as_many_layers_as_asked():
    counts = {}
    for layers in (1, 2):
        sim = ClothSim(square(0.4, 15), grippers=2)
        fold_in_half(sim)
        rest, x = sim.mesh.rest_positions, sim.positions[0]
        target = int(np.argmin(np.linalg.norm(rest - np.array([0.0, 0.12]), axis=1)))
        tip = x[target].copy()
        tip[2] = sim.surface_height(tip[None, None, :2], 0.01)[0, 0]
        sim.teleport_grippers(np.stack([tip, tip + 0.3])[None])
        sim.close_grippers(0, layers=layers)
        held = sim.attachments[0] == 0
        counts[layers] = (np.sum(held & (rest[:, 1] > 0)), np.sum(held & (rest[:, 1] < 0)))
    assert counts[1][0] > 0 and counts[1][1] == 0, "one layer: the top (folded-over) half only"
    assert counts[2][0] > 0 and counts[2][1] > 0, "two layers: both halves of the fold"
    with pytest.raises(ValueError, match="layers"):
        ClothSim(square(0.4, 15), grippers=1).close_grippers(layers=0)


@pytest.mark.parametrize("self_friction", [0.4, 5.0])
def test_a_corner_folded_over_a_hanging_towel_falls_open(self_friction):
    # Hanging vertically, nothing presses a folded-over flap onto the towel, so Coulomb
    # friction between the layers cannot hold it, however high its coefficient (contact that
    # glued layers would keep the flap folded; the pipeline's lifts rely on it falling open).
    sim = ClothSim(square(0.3, 13, Material(self_friction=self_friction)), grippers=2)
    rest = sim.mesh.rest_positions - sim.mesh.rest_positions.mean(axis=0)
    x = np.column_stack([rest, np.full(len(rest), 0.0015)])
    beyond = rest[:, 0] - rest[:, 1] - 0.15  # the flap: past the line x - y = 0.15 [m]
    flap = beyond > 0
    x[flap, :2] += beyond[flap, None] * [-1.0, 1.0]  # mirrored across that line, on top
    x[flap, 2] = 0.0045
    sim.reset(x[None])
    corners = sim.mesh.corner_indices
    tip = corners[np.argmax(rest[corners, 0] - rest[corners, 1])]
    held = corners[np.argsort(-rest[corners, 1])[:2]]  # the edge opposite the flap's corner
    assert np.linalg.norm(x[tip, :2]) < 0.01, "the corner starts folded onto the middle"
    grasps = sim.positions[:, held].copy()
    sim.teleport_grippers(grasps)
    assert np.all(sim.close_grippers() > 0)
    lift = np.linspace(0.0, 1.0, 90)[:, None, None, None] * [0.0, 0.0, 0.8]
    follow(sim, grasps[None] + lift)
    sim.step(60)
    assert not sim.diverged[0]
    below = sim.gripper_positions[0, 0, 2] - sim.positions[0, tip, 2]
    assert below > 0.27, f"the corner hangs {below:.3f} m below the grasps, not the 0.3 m side"
