"""Physics checks with analytic or geometric expectations."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.cloth import Material
from clothlab.metrics import coverage
from clothlab.primitives import follow, lift_and_place, minimum_jerk
from clothlab.reference.scenarios import tilted_drop
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim, SimConfig, Sphere


def test_free_fall_matches_half_g_t_squared(vacuum_towel):
    sim = ClothSim(vacuum_towel, grippers=0, table_height=-100.0)
    start = sim.flat_positions(height=1.0)
    sim.reset(start)
    frames = 30
    sim.step(frames)
    t = frames * sim.config.frame_dt
    fallen = start[0, :, 2].mean() - sim.positions[0, :, 2].mean()
    assert fallen == pytest.approx(0.5 * 9.81 * t**2, rel=0.01)
    assert np.allclose(sim.velocities[0, :, 2], -9.81 * t, rtol=1e-3)


def test_hanging_from_two_corners_stays_nearly_inextensible(towel):
    sim = ClothSim(towel, grippers=2)
    corners = sim.mesh.corner_indices[2:]  # the two corners of the far edge
    tips = sim.positions[:, corners].copy()
    sim.teleport_grippers(tips)
    assert np.all(sim.close_grippers() > 0)
    lifted = tips + np.array([0.0, 0.0, 0.6])
    follow(sim, minimum_jerk(tips, lifted, 60))
    strains = []
    for _ in range(90):
        sim.step(1)
        strains.append(sim.peak_strain[0])
    assert not sim.diverged[0]
    assert max(strains) < 0.02
    lowest = sim.positions[0, :, 2].min()
    assert lowest < lifted[0, 0, 2] - 0.3, "the cloth hangs down"


def test_dropped_cloth_rests_on_the_table_without_penetrating(towel):
    sim = ClothSim(towel, grippers=0)
    sim.reset(tilted_drop(sim.mesh.rest_positions, 40.0, 0.3)[None])
    sim.step(120)
    resting = sim.table_heights[0] + 0.5 * sim.thickness[0]
    assert sim.positions[0, :, 2].min() >= resting - 1e-6
    assert np.abs(sim.velocities).max() < 0.05
    assert sim.edge_strain()[0] < 0.02


def test_sliding_cloth_stops_after_v_squared_over_two_mu_g(vacuum_towel):
    sim = ClothSim(vacuum_towel, grippers=0, config=SimConfig(self_collision=False))
    start = sim.flat_positions()
    velocity = np.zeros_like(start)
    velocity[..., 0] = 1.0
    sim.reset(start, velocity)
    sim.step(120)
    travelled = sim.positions[0, :, 0].mean() - start[0, :, 0].mean()
    mu = vacuum_towel.material.friction
    assert travelled == pytest.approx(1.0 / (2 * mu * 9.81), rel=0.1)


def test_conveyor_belt_carries_the_cloth(towel):
    sim = ClothSim(towel, grippers=0)
    sim.set_table(belt_velocity=(0.05, 0.0))
    start = sim.positions
    sim.step(120)
    moved = sim.positions[0, :, 0].mean() - start[0, :, 0].mean()
    assert moved == pytest.approx(0.1, rel=0.05)


def test_cloth_drapes_over_a_sphere_without_entering_it(towel):
    ball = Sphere(radius=0.1, position=(0.0, 0.0, 0.1))
    sim = ClothSim(towel, grippers=0, colliders=[ball])
    sim.reset(sim.flat_positions(height=0.3))
    sim.step(120)
    x = sim.positions[0]
    distance = np.linalg.norm(x - np.array(ball.position), axis=1)
    assert distance.min() >= ball.radius + 0.5 * sim.thickness[0] - 1e-4
    corners = x[sim.mesh.corner_indices, 2]
    assert np.all(corners < 0.1), "the corners hang below the top of the sphere"


def layer_gap(x: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """Height of each particle of the ``top`` layer above the ``bottom`` layer's surface [m]
    (linear interpolation of the bottom layer's heights), where it lies over it."""
    from scipy.interpolate import LinearNDInterpolator

    surface = LinearNDInterpolator(x[bottom, :2], x[bottom, 2])
    gap = x[top, 2] - surface(x[top, :2])
    return gap[np.isfinite(gap)]


def fold_in_half(sim: ClothSim) -> None:
    """Folds a square grid cloth's far edge onto its near edge with two grippers."""
    corners = sim.mesh.corner_indices
    x = sim.positions
    tips = x[:, corners[[3, 2]]]
    sim.teleport_grippers(tips)
    sim.close_grippers()
    goal = x[:, corners[[0, 1]]].copy()
    goal[..., 2] += 0.01
    follow(sim, lift_and_place(tips, goal, 0.1, 90))
    sim.open_grippers()
    sim.step(60)


def test_cloth_folded_in_half_keeps_two_layers_one_thickness_apart(towel):
    sim = ClothSim(towel, grippers=2)
    fold_in_half(sim)
    camera = Camera.top_down(resolution=128, extent=0.6)
    images = Renderer(camera, sim.mesh).render(sim.positions)
    assert coverage(images.mask, sim.mesh.area, camera=camera)[0] == pytest.approx(0.5, abs=0.06)
    cloth = images.layers[0][images.mask[0]]
    # The crease opens into a loop that friction holds, so the top layer stops a little short.
    assert np.mean(cloth == 2) > 0.6
    assert not sim.diverged[0]
    rest, x = sim.mesh.rest_positions, sim.positions[0]
    gap = layer_gap(x, top=rest[:, 1] > 0.08, bottom=rest[:, 1] < -0.08)
    assert np.median(gap) == pytest.approx(sim.thickness[0], abs=5e-4)
    assert gap.max() <= 0.005


def test_top_down_grasp_of_a_folded_cloth_lifts_only_the_top_layer(towel):
    sim = ClothSim(towel, grippers=2)
    fold_in_half(sim)
    rest = sim.mesh.rest_positions
    x = sim.positions[0]
    top_layer = rest[:, 1] > 0.05
    bottom_layer = rest[:, 1] < -0.1
    target = int(np.argmin(np.linalg.norm(rest - np.array([0.0, 0.12]), axis=1)))
    tip = x[target].copy()
    tip[2] = sim.surface_height(tip[None, None, :2], 0.01)[0, 0]
    tips = np.stack([tip, tip + np.array([0.3, 0.3, 0.3])])[None]
    sim.teleport_grippers(tips)
    grasped = sim.close_grippers(0)
    assert grasped[0, 0] > 0 and grasped[0, 1] == 0
    held = sim.attachments[0] == 0
    assert np.all(top_layer[held]), "only particles of the top layer are held"
    lifted = tips.copy()
    lifted[0, 0, 2] += 0.15
    follow(sim, minimum_jerk(tips, lifted, 40))
    z = sim.positions[0, :, 2]
    assert z[bottom_layer].max() < 0.01, "the far part of the bottom layer stays on the table"


def test_empty_grasp_is_reported(towel):
    sim = ClothSim(towel, grippers=2)
    grasped = sim.close_grippers()  # grippers start 0.3 m above the cloth
    assert np.all(grasped == 0)
    assert np.all(sim.attachments == -1)


def test_same_start_gives_identical_rollouts_and_batches_do_not_interact(towel):
    def rollout(num_envs: int) -> np.ndarray:
        sim = ClothSim(towel, num_envs, grippers=1)
        starts = np.stack(
            [tilted_drop(sim.mesh.rest_positions, 30.0 + 5 * e, 0.25) for e in range(num_envs)]
        )
        sim.reset(starts)
        sim.step(40)
        tips = sim.positions[:, [0]]
        sim.teleport_grippers(tips)
        sim.close_grippers()
        follow(sim, minimum_jerk(tips, tips + np.array([0.1, 0.0, 0.2]), 30))
        return sim.positions

    single = rollout(1)
    assert np.array_equal(single, rollout(1))
    batch = rollout(3)
    assert np.array_equal(batch[0], single[0])


def test_pulling_the_cloth_apart_is_flagged_as_divergence(towel):
    sim = ClothSim(towel, grippers=2)
    corners = sim.mesh.corner_indices[[0, 2]]
    tips = sim.positions[:, corners]
    sim.teleport_grippers(tips)
    sim.close_grippers()
    apart = tips.copy()
    apart[0, 0, :2] *= 3.0
    apart[0, 1, :2] *= 3.0
    sim.set_gripper_targets(apart)
    sim.step(5)
    assert sim.diverged[0]
    assert "max_strain" in sim.divergence_reasons[0]
    frozen = sim.positions
    assert np.all(np.isfinite(frozen))
    sim.step(3)
    assert np.array_equal(sim.positions, frozen)
    sim.reset()
    assert not sim.diverged[0]


def test_domain_randomized_sizes_scale_the_rest_shape(towel):
    sim = ClothSim(
        towel, 2, grippers=0, scales=[1.0, 1.5], materials=[Material(), Material(areal_density=0.2)]
    )
    assert sim.flat_areas[1] == pytest.approx(2.25 * sim.flat_areas[0])
    sim.step(30)
    assert sim.edge_strain().max() < 0.01


def test_cloth_hangs_over_a_box_table_edge_and_a_capsule_holds_it_up(towel):
    from clothlab.sim import Box, Capsule

    table = Box(half_extents=(0.5, 0.5, 0.05), position=(-0.4, 0.0, 0.25))  # top at z = 0.3
    bar = Capsule(radius=0.02, half_length=0.3, position=(0.4, 0.0, 0.2))  # along x
    sim = ClothSim(towel, grippers=0, colliders=[table, bar], table_height=-1.0)
    start = sim.flat_positions(height=0.32)
    sim.reset(start)
    sim.step(90)
    x = sim.positions[0]
    on_table = start[0, :, 0] < -0.15
    assert np.all(x[on_table, 2] > 0.29), "the part over the box rests on it"
    overhang = start[0, :, 0] > 0.15
    assert x[overhang, 2].max() < 0.25, "the overhang drapes down over the edge"
    bar_sim = ClothSim(towel, grippers=0, colliders=[bar], table_height=-1.0)
    bar_sim.reset(sim.flat_positions(height=0.3) + np.array([0.4, 0.0, 0.0]))
    bar_sim.step(90)
    y = bar_sim.positions[0]
    along = np.abs(y[:, 0] - 0.4) < 0.25  # the capsule's axis is the world x axis
    distance_to_axis = np.hypot(y[along, 1], y[along, 2] - 0.2)
    assert distance_to_axis.min() >= bar.radius + 0.5 * bar_sim.thickness[0] - 1e-4
    assert y[:, 2].max() < 0.25 and y[:, 2].max() > 0.2, "the cloth hangs over the bar"


def test_several_iterations_per_substep_use_xpbd_multipliers(towel):
    sim = ClothSim(towel, grippers=0, config=SimConfig(substeps=5, iterations=3))
    sim.reset(tilted_drop(sim.mesh.rest_positions, 30.0, 0.3)[None])
    sim.step(90)
    assert not sim.diverged[0]
    assert sim.edge_strain()[0] < 0.02
    assert sim.positions[0, :, 2].max() < 0.05


def test_a_moving_collider_sweeps_the_cloth_along_without_passing_through(towel):
    """Moving colliders are what arm links will be (the robots layer): a sphere driven across
    a lying cloth at 0.3 m/s pushes it, and no particle ends up inside the sphere."""
    from clothlab.sim import Sphere

    ball = Sphere(radius=0.05, position=(-0.35, 0.0, 0.04))
    sim = ClothSim(towel, grippers=0, colliders=[ball])
    start = sim.positions
    for k in range(60):  # 1 s from x = -0.35 to x = -0.05
        target = np.array([[[-0.35 + 0.3 * (k + 1) / 60, 0.0, 0.04]]])
        sim.set_collider_targets(target)
        sim.step(1)
    x = sim.positions[0]
    assert not sim.diverged[0]
    gap = np.linalg.norm(x - np.array([-0.05, 0.0, 0.04]), axis=1)
    # Contact keeps half the thickness; a particle pressed harder may compress it, never enter.
    assert gap.min() >= ball.radius - 1e-6
    assert x[:, 0].mean() > start[0, :, 0].mean() + 0.02  # swept forward
