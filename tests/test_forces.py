"""Forces the cloth exerts on grippers and colliders (what a wrist force/torque sensor reads)."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.sim import Box, ClothSim


def _lift(sim, grippers, height, frames=60):
    """Grasps the given corners and lifts them by ``height`` [m] over ``frames`` frames."""
    corners = sim.mesh.corner_indices[list(grippers)]
    tips = sim.positions[:, corners].copy()
    sim.teleport_grippers(tips)
    sim.close_grippers()
    for k in range(frames):
        targets = tips.copy()
        targets[..., 2] += height * (k + 1) / frames
        sim.set_gripper_targets(targets)
        sim.step(1)
    return tips


def _mass(sim) -> float:
    return float((1.0 / sim._inv_mass[0]).sum())


def test_a_cloth_hanging_still_from_one_gripper_weighs_m_g(towel):
    sim = ClothSim(towel, 1, grippers=1)
    _lift(sim, [0], 0.7)
    readings = []
    for _ in range(180):
        sim.step(1)
        readings.append(sim.gripper_forces[0, 0])
    force = np.mean(readings[-60:], axis=0)
    weight = _mass(sim) * 9.81
    assert force[2] == pytest.approx(-weight, rel=0.05)
    assert np.hypot(force[0], force[1]) < 0.05 * weight


def test_a_cloth_partly_on_the_table_weighs_less(towel):
    sim = ClothSim(towel, 1, grippers=1)
    _lift(sim, [0], 0.2)
    sim.step(120)
    assert 0.05 < -sim.gripper_forces[0, 0, 2] / (_mass(sim) * 9.81) < 0.8


def test_pulling_a_held_cloth_apart_raises_the_tension_between_grippers(towel):
    sim = ClothSim(towel, 1, grippers=2)
    tips = _lift(sim, [0, 1], 0.5)
    sim.step(60)
    slack = sim.gripper_forces[0].copy()
    direction = tips[0, 1] - tips[0, 0]
    direction[2] = 0.0
    direction /= np.linalg.norm(direction)
    apart = sim.gripper_positions.copy()
    apart[0, 0] -= 0.02 * direction
    apart[0, 1] += 0.02 * direction
    sim.set_gripper_targets(apart)
    sim.step(30)
    taut = sim.gripper_forces[0]
    # The cloth pulls each gripper towards the other, equally and oppositely.
    pull_0, pull_1 = taut[0] @ direction, taut[1] @ direction
    assert pull_0 > 2.0 and pull_1 < -2.0
    assert pull_0 == pytest.approx(-pull_1, rel=0.1)
    assert pull_0 > 5 * abs(slack[0] @ direction)


def test_a_box_pressing_a_cloth_on_the_table_feels_it_and_one_in_the_air_does_not(towel):
    sim = ClothSim(towel, 1, grippers=0, colliders=[Box((0.04, 0.04, 0.02), (0.0, 0.0, 0.1))])
    sim.step(10)
    assert np.allclose(sim.collider_forces, 0.0)
    start = sim._col_pos0.copy()
    readings = []
    for k in range(40):
        target = start.copy()
        target[..., 2] = 0.1 - 0.0785 * (k + 1) / 40  # bottom face (half height 2 cm) to 1.5 mm
        sim.set_collider_targets(target)
        sim.step(1)
        readings.append(sim.collider_forces[0, 0, 2])
    readings = np.array(readings)
    touching = np.nonzero(readings > 1e-3)[0]
    assert len(touching) > 0 and touching[0] > 30  # nothing until the box reaches the cloth
    assert readings[-1] > 0.0  # the cloth pushes the box up
    force = sim.collider_forces[0, 0]
    assert abs(force[2]) > 5 * np.hypot(force[0], force[1])  # a press, not a drag


def test_a_cloth_draped_on_a_box_above_the_table_rests_its_weight_on_it(towel):
    sim = ClothSim(
        towel, 1, grippers=0, colliders=[Box((0.25, 0.25, 0.05), (0.0, 0.0, 0.2))], table_height=-1
    )
    positions = sim.positions
    positions[..., 2] = 0.26
    sim.reset(positions)
    sim.step(240)
    force = sim.collider_forces[0, 0]
    assert force[2] == pytest.approx(-_mass(sim) * 9.81, rel=0.05)
