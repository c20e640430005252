"""Action primitives: pick-and-place and the basic fling."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.cloth import square
from clothlab.metrics import coverage
from clothlab.primitives import FlingMotionConfig, fling, pick_and_place, straight_path
from clothlab.render import Camera, Renderer
from clothlab.scenes.generators import generate_batch
from clothlab.sim import ClothSim

CLOTH = square(0.35, 12)


def _coverage(sim):
    camera = Camera.top_down(resolution=96, extent=1.2)
    return coverage(
        Renderer(camera, sim.mesh).render(sim.positions).mask, sim.flat_areas, camera=camera
    )


def test_pick_and_place_folds_a_corner_onto_the_opposite_one():
    sim = ClothSim(CLOTH, 2, grippers=1)
    corners = sim.mesh.corner_indices
    x = sim.positions
    result = pick_and_place(sim, x[:, corners[2], :2], x[:, corners[0], :2])
    assert np.all(result.grasped > 0)
    # A diagonal fold covers half the cloth; the crease of a cloth with bending stiffness
    # opens into a loop that friction holds (about 0.58 for the default towel).
    assert np.all((_coverage(sim) > 0.45) & (_coverage(sim) < 0.65))


def test_a_custom_path_plugs_in_and_idle_envs_do_not_move():
    sim = ClothSim(CLOTH, 2, grippers=1)
    corners = sim.mesh.corner_indices
    x = sim.positions
    start = np.concatenate([x[:, corners[2], :2], np.full((2, 1), 0.1)], axis=1)
    end = np.concatenate([x[:, corners[0], :2], np.full((2, 1), 0.1)], axis=1)
    path = straight_path(start, end, 30)
    path[:, :, 2] += 0.05 * np.sin(np.linspace(0, np.pi, 30))[:, None]  # an arc
    result = pick_and_place(
        sim, x[:, corners[2], :2], x[:, corners[0], :2], active=np.array([True, False]), path=path
    )
    assert result.grasped[0] > 0 and result.grasped[1] == 0
    assert np.array_equal(sim.positions[1], x[1])


def test_pick_and_place_rejects_bad_points():
    sim = ClothSim(CLOTH, 1, grippers=1)
    with pytest.raises(ValueError, match="pick_xy"):
        pick_and_place(sim, np.array([[np.nan, 0.0]]), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="place_xy"):
        pick_and_place(sim, np.zeros((1, 2)), np.zeros((2, 2)))


def test_fling_of_a_flat_cloth_by_one_edge_lays_most_of_it_flat_again():
    sim = ClothSim(CLOTH, 1, grippers=2)
    edge = sim.positions[:, sim.mesh.corner_indices[[0, 1]], :2]
    grasped = fling(sim, edge, np.array([[0.0, 1.0]]))
    assert np.all(grasped > 0)
    assert not sim.diverged[0]
    assert _coverage(sim)[0] > 0.75  # 0.82: the far edge lands folded over by a few cm


def test_fling_from_crumpled_starts_stays_finite():
    states = generate_batch(CLOTH, "crumpled", np.arange(3), seed=0)
    sim = ClothSim(CLOTH, 3, grippers=2)
    sim.reset(states.positions)
    corners = sim.positions[:, sim.mesh.corner_indices[[0, 1]], :2]
    fling(sim, corners, np.tile([1.0, 0.0], (3, 1)), FlingMotionConfig(lift_height=0.45))
    assert not np.any(sim.diverged)
    assert np.all(np.isfinite(sim.positions))


def test_fling_validates_its_inputs():
    sim = ClothSim(CLOTH, 1, grippers=1)
    with pytest.raises(ValueError, match="two grippers"):
        fling(sim, np.zeros((1, 2, 2)), np.array([[1.0, 0.0]]))
    sim = ClothSim(CLOTH, 1, grippers=2)
    with pytest.raises(ValueError, match="direction_xy"):
        fling(sim, np.zeros((1, 2, 2)), np.array([[0.0, 0.0]]))
    with pytest.raises(ValueError, match="lift_height"):
        FlingMotionConfig(lift_height=-1.0)


def test_a_demonstrated_carry_lifts_the_flap_over_and_lays_it_down():
    from clothlab.dmp.motion import UnfoldMotion

    motion = UnfoldMotion.load()
    sim = ClothSim(CLOTH, 1, grippers=1)
    corners = sim.mesh.corner_indices
    x = sim.positions
    heights = []
    calls = []

    def carry(grasp, release):
        calls.append((grasp.copy(), release.copy()))
        return motion.carry(grasp, release, sim.config.frame_dt)

    result = pick_and_place(
        sim,
        x[:, corners[2], :2],
        x[:, corners[0], :2],
        carry=carry,
        on_frame=lambda: heights.append(sim.gripper_positions[0, 0, 2]),
    )
    grasp, release = calls[0]
    distance = np.linalg.norm(release[0, :2] - grasp[0, :2])
    # The demonstrated lift grows with the distance: about 0.3 d + 2 cm above the grasp.
    assert 0.2 * distance < max(heights) - grasp[0, 2] < 0.45 * distance + 0.03
    np.testing.assert_allclose(result.place[0], release[0], atol=1e-9)
    assert 0.45 < _coverage(sim)[0] < 0.8  # the corner was carried over (a looser fold)
    with pytest.raises(ValueError, match="carry must return"):
        pick_and_place(
            sim, x[:, corners[1], :2], x[:, corners[3], :2], carry=lambda g, r: np.zeros((3, 3))
        )
