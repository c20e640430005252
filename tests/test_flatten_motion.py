"""clothlab/FlattenMotion-v0 (seed 000, image-to-motion): the grab-drop DMP encoding's round
trip, the hard-coded demo's fit, the encoding's exact equivariance under flips and rotations
of the table plane (what makes augmented labels exact), clipping and bad input."""

import numpy as np
import pytest

from clothlab.dmp.grab_drop import (
    ACTION_DIM,
    DURATION_MAX,
    MAX_HEIGHT,
    NUM_BASIS,
    GrabDropMotion,
    fit_motion,
    lift_travel_lower,
)
from clothlab.tasks.flatten import FlattenConfig
from clothlab.tasks.flatten_motion import FlattenMotionTask

FRAME_DT = 0.01
WIDE = (np.full(2, -10.0), np.full(2, 10.0))  # bounds that clip nothing


def _random_motion(rng, n=3, spread=0.3) -> GrabDropMotion:
    return GrabDropMotion.decode(rng.uniform(-spread, spread, (n, ACTION_DIM)))


def test_encoding_round_trips_and_clips_out_of_range_values():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (4, ACTION_DIM))
    motion = GrabDropMotion.decode(actions)
    assert motion.weights.shape == (4, 3, NUM_BASIS) and np.all(motion.duration <= DURATION_MAX)
    np.testing.assert_allclose(motion.encode(), actions, atol=1e-12)
    clipped = GrabDropMotion.decode(np.full((1, ACTION_DIM), 7.0))
    np.testing.assert_allclose(clipped.encode(), np.ones((1, ACTION_DIM)))
    with pytest.raises(ValueError, match=f"\\(E, {ACTION_DIM}\\)"):
        GrabDropMotion.decode(np.zeros((2, 4)))


def test_the_hard_coded_demo_is_reproduced_by_its_dmp_within_6_mm():
    grasp, release = np.array([-0.2, 0.1, 0.0]), np.array([0.25, -0.15, 0.01])
    times, path = lift_travel_lower(grasp, release, 0.10, FRAME_DT)
    assert times[-1] == pytest.approx(1.3) and path[:, 2].max() == pytest.approx(0.10)
    motion = fit_motion(times, path, np.zeros(2), np.zeros(2))
    motion = GrabDropMotion.decode(motion.encode())  # through the normalized encoding
    rollout = motion.waypoints(grasp[None], release[None], FRAME_DT, np.zeros(1), WIDE)[:, 0]
    moving = rollout[: len(path) - 1]
    assert np.abs(moving - path[1:]).max() < 0.006
    np.testing.assert_allclose(rollout[-1], release)  # drop error 0: the move ends there
    np.testing.assert_allclose(
        rollout[len(path) :], np.tile(release, (len(rollout) - len(path), 1)), atol=2e-3
    )


@pytest.mark.parametrize(
    "linear",
    [
        np.diag([-1.0, 1.0, 1.0]),  # horizontal flip
        np.diag([1.0, -1.0, 1.0]),  # vertical flip
        np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),  # 90 degree turn
        np.diag([1.1, 1.1, 1.0]),  # the seed's scale augmentation
    ],
)
def test_a_linear_map_of_the_table_maps_the_motion_exactly(linear):
    rng = np.random.default_rng(1)
    motion = _random_motion(rng)
    start = np.column_stack([rng.uniform(-0.3, 0.3, (3, 2)), np.zeros(3)])
    goal = np.column_stack([rng.uniform(-0.3, 0.3, (3, 2)), np.full(3, 0.01)])
    path = motion.waypoints(start, goal, FRAME_DT, np.zeros(3), WIDE)
    mapped = GrabDropMotion(
        motion.grab, motion.drop, motion.duration, np.einsum("ij,ejk->eik", linear, motion.weights)
    )
    mapped_path = mapped.waypoints(start @ linear.T, goal @ linear.T, FRAME_DT, np.zeros(3), WIDE)
    np.testing.assert_allclose(mapped_path, path @ linear.T, atol=1e-9)


def test_waypoints_are_clipped_to_the_view_and_above_the_start_and_end():
    rng = np.random.default_rng(2)
    wild = GrabDropMotion.decode(rng.choice([-1.0, 1.0], (2, ACTION_DIM)))
    start = np.array([[0.0, 0.0, 0.02], [0.1, 0.0, 0.02]])
    goal = np.array([[0.2, 0.1, 0.03], [-0.1, 0.1, 0.03]])
    bounds = (np.full(2, -0.5), np.full(2, 0.5))
    path = wild.waypoints(start, goal, FRAME_DT, np.zeros(2), bounds)
    assert np.all(np.isfinite(path))
    assert path[..., :2].min() >= -0.5 and path[..., :2].max() <= 0.5
    assert path[..., 2].min() >= 0.02 - 1e-12 and path[..., 2].max() <= MAX_HEIGHT + 1e-12


def _task(n=2):
    config = FlattenConfig(
        cloth="square-0.35", start_pool=3, image_size=32, max_actions=4, fast_actions=True
    )
    return FlattenMotionTask(config, n)


def test_bad_actions_are_refused_with_the_encoding_named():
    task = _task()
    task.reset(np.arange(2), np.arange(2))
    with pytest.raises(ValueError, match="grab \\(u, v\\), drop \\(u, v\\), duration"):
        task.step(np.zeros((2, 4)))
    bad = np.zeros((2, ACTION_DIM))
    bad[1, 7] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        task.step(bad)
    with pytest.raises(ValueError, match="motion='straight'"):
        FlattenMotionTask(FlattenConfig(motion="demonstrated"), 1)


def test_the_demo_policy_grabs_and_lifts_the_cloth_to_the_primitives_height():
    from clothlab.policies import make_policy

    task = FlattenMotionTask(
        FlattenConfig(
            cloth="square-0.35", start_pool=3, image_size=32, fast_actions=True,
            obs_mode="rgbd+state",
        ),
        1,
    )  # fmt: skip
    task.reset(np.arange(1), np.arange(1))
    policy = make_policy(task, "motion-demo")
    policy.reset(np.arange(1), np.arange(1))
    action = policy.act(task.observation(), np.arange(1))
    assert action.shape == (1, ACTION_DIM) and np.all(np.abs(action) <= 1)
    heights = []
    result = task.step(action, on_frame=lambda: heights.append(task.sim.gripper_positions[0, 0, 2]))
    assert result.info["grasp_success"][0]
    assert max(heights) == pytest.approx(task.sim.table_heights[0] + 0.10, abs=0.01)


def test_kp_far_moves_the_visible_corner_farthest_from_its_template_place():
    from clothlab.policies import make_policy
    from clothlab.policies.flatten import _visible
    from clothlab.tasks.flatten import FlattenTask

    config = FlattenConfig(cloth="square-0.5", markers=True, start_pool=3, obs_mode="rgbd+state")
    task = FlattenTask(config, 3)
    task.reset(np.arange(3), np.arange(3))
    policy = make_policy(task, "kp-far")
    policy.reset(np.arange(3), np.arange(3))
    observation = task.observation()
    actions = policy.act(observation, np.arange(3))
    context = task.policy_context()
    chosen = set()
    for env in range(3):
        corners = observation["state"][env][context.corner_indices]
        pixels, visible = _visible(context, env, corners, observation["depth"][env])
        template = context.rest_positions[env][context.corner_indices]
        distance = np.linalg.norm(corners[:, :2] - template, axis=1)
        picked = [k for k in range(4) if np.allclose(context.pixels_to_action(pixels[k]),
                                                      actions[env, :2])]  # fmt: skip
        assert len(picked) == 1 and visible[picked[0]]
        k = picked[0]
        assert distance[k] == distance[visible].max()
        place = context.world_to_pixels(np.array([*template[k], context.table_heights[env]]))
        assert np.allclose(context.pixels_to_action(place), actions[env, 2:])
        chosen.add(k)
    assert len(chosen) >= 2  # not one fixed corner
