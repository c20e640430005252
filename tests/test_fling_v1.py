"""clothlab/Fling-v1: exact coverage, a DMP that ends at its goal, the two-arm controller,
randomized starts, the release height, and the shipped policy."""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from clothlab.cloth import build_mesh, square  # noqa: E402
from clothlab.metrics import exact_coverage, top_down_area  # noqa: E402
from clothlab.tasks.fling_v1 import (  # noqa: E402
    V1_ACTIONS,
    FlingV1Config,
    FlingV1Task,
    demonstrated_action_v1,
    placement_path,
)

FAST = dict(
    resolution=7,
    hang_settle_seconds=0.2,
    pre_swing_seconds=0.3,
    probe_seconds=1.2,
    settle_seconds=0.5,
)


def _flat(mesh, side, angle, offset):
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    xy = side * mesh.rest_positions @ rotation.T + offset
    return np.column_stack([xy, np.zeros(len(xy))])


def test_exact_coverage_of_flat_squares_is_one_for_any_size_position_and_angle():
    mesh = build_mesh(square(1.0, 15))
    rng = np.random.default_rng(0)
    values = []
    for _ in range(200):
        side = rng.uniform(0.1, 1.5)
        x = _flat(mesh, side, rng.uniform(0, 2 * np.pi), rng.uniform(-1, 1, 2))
        values.append(exact_coverage(x, mesh.triangles, side**2))
    values = np.array(values)
    assert np.all(np.abs(values - 1.0) <= 0.005)
    assert np.all(values <= 1.0 + 1e-3)


def test_exact_coverage_counts_overlapping_layers_once():
    mesh = build_mesh(square(1.0, 15))
    x = _flat(mesh, 0.5, 0.0, np.zeros(2))
    folded = x.copy()
    right = folded[:, 0] > 0
    folded[right, 0] = -folded[right, 0]  # fold the right half onto the left half
    folded[right, 2] = 0.003
    np.testing.assert_allclose(top_down_area(folded, mesh.triangles), 0.125, rtol=1e-9)
    batch = np.stack([x, folded])
    np.testing.assert_allclose(exact_coverage(batch, mesh.triangles, 0.25), [1.0, 0.5])
    with pytest.raises(ValueError, match="NaN"):
        top_down_area(np.full_like(x, np.nan), mesh.triangles)
    with pytest.raises(ValueError, match="positions"):
        top_down_area(x[:, 0], mesh.triangles)


def test_decoded_trajectory_ends_at_the_decoded_goal_within_the_documented_ranges():
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (30, 55))
    actions[:2, 2:4] = [[-1, -1], [1, 1]]  # the corners of the goal range
    params = V1_ACTIONS.decode(actions, np.tile([0.1, 0.9], (30, 1)))
    for k in range(30):
        duration = float(params["duration"][k])
        path = placement_path(
            params["weights"][k], params["start"][k], params["goal"][k], duration, 1 / 60
        )
        np.testing.assert_allclose(path[0], params["start"][k], atol=1e-12)
        np.testing.assert_allclose(path[-1], params["goal"][k], atol=1e-9)
        assert len(path) == round(duration * 60) + 1
    np.testing.assert_allclose(params["goal"][0], [-0.3, 0.3])
    np.testing.assert_allclose(params["goal"][1], [0.7, 1.0])
    assert np.all((params["duration"] >= 0.5) & (params["duration"] <= 2.5))
    push = np.abs(params["weights"]) / np.array(V1_ACTIONS.weight_scales) / V1_ACTIONS.weight_range
    assert np.all(push <= 1.0)
    # A normalized weight pushes by the same distance early and late in the movement.
    assert V1_ACTIONS.weight_scales[-1] / V1_ACTIONS.weight_scales[0] == pytest.approx(np.exp(6))


def test_start_draws_sizes_materials_and_grasps_from_the_seed():
    config = FlingV1Config(**FAST)
    task = FlingV1Task(config, 3)
    task.reset(np.arange(3), np.array([5, 6, 7]))
    low, high = config.length_range
    assert np.all((task.lengths >= low) & (task.lengths <= high))
    materials = task.sim.materials
    assert len({m.areal_density for m in materials}) == 3
    assert all(0.15 <= m.areal_density <= 0.5 for m in materials)
    assert all(5e-6 <= m.bending_stiffness <= 2e-4 for m in materials)
    assert not np.any(task.sim.diverged)
    # Both grippers hold cloth near the corners of one edge, closer than the edge is wide.
    tcp = task.scene.tcp_positions()
    width = np.linalg.norm(tcp[:, 1] - tcp[:, 0], axis=1)
    assert np.all(width < task.lengths) and np.all(width > 0.8 * task.lengths - 0.06)
    held = task.sim.positions[np.arange(3)[:, None], task.held]
    assert np.all(np.linalg.norm(held - tcp, axis=2) < 0.06)
    again = FlingV1Task(config, 1)
    again.reset(np.array([0]), np.array([6]))
    assert again.lengths[0] == task.lengths[1]
    np.testing.assert_array_equal(again.observation()[0], task.observation()[1])


def test_grippers_never_go_below_the_release_height_and_keep_their_distance():
    config = FlingV1Config(**FAST)
    task = FlingV1Task(config, 2)
    task.reset(np.arange(2), np.array([0, 1]))
    width = np.linalg.norm(task._relative[:2], axis=1)
    action = np.zeros((2, 55))
    action[:, 3] = -1.0  # the lowest end point
    action[1, 4:54] = 1.0  # and the largest forcing term: the target leaves the workspace
    frames = []
    task.step(action, on_frame=lambda: frames.append(task.scene.tcp_positions().copy()))
    tcp = np.array(frames)  # (F, 2, 2, 3)
    assert tcp[..., 2].min() >= config.release_height - config.tilt / 2 - 0.01
    gap = np.linalg.norm(tcp[:, :, 1] - tcp[:, :, 0], axis=-1)
    assert np.max(np.abs(gap - width)) < 0.01
    joints = task.controller
    assert np.all(np.abs(task._joint_velocity) <= joints.max_speed + 1e-9)


def test_demonstrated_fling_releases_in_the_air_and_spreads_the_cloth():
    task = FlingV1Task(FlingV1Config(**FAST), 2)
    task.reset(np.arange(2), np.array([3, 4]))
    result = task.step(np.tile(demonstrated_action_v1(), (2, 1)))
    assert not np.any(result.info["diverged"])
    # Start 4 lands at 0.496 on an AVX2 CPU and above 0.5 on AVX-512 (the landing of a fling
    # is chaotic in the last bits of the solver's sums); the zero action covers 0.40 / 0.44.
    assert np.all(result.info["coverage"] > 0.45)
    assert np.all(result.info["coverage"] <= 1.0 + 1e-3)
    assert np.all(result.info["reward/action"] < 0)


def test_bench_reports_confidence_intervals_and_every_term_for_version_1():
    from clothlab.bench.fling import FlingBench, bootstrap_ci, run_fling_bench

    results = run_fling_bench(
        FlingBench(version=1, policy="straight", episodes=2, num_envs=2, progress=False)
    )
    assert results["version"] == 1 and len(results["episodes"]) == 2
    assert [e["seed"] for e in results["episodes"]] == [500_000, 500_001]
    low, high = results["coverage_ci95"]
    assert low <= results["coverage_mean"] <= high
    for term in ("area", "height", "corner_x", "direction", "action"):
        assert f"{term}_mean" in results and len(results[f"{term}_ci95"]) == 2
    np.testing.assert_allclose(bootstrap_ci(np.ones(10), np.mean), [1.0, 1.0])
    with pytest.raises(ValueError, match="--policy"):
        FlingBench(version=1, policy="zero")
    with pytest.raises(ValueError, match="--version"):
        FlingBench(version=2)


def test_shipped_full_policy_covers_unseen_cloths_and_outscores_the_best_straight_line():
    """Fails if the shipped Fling-v1 weights are wrong (32 fixed unseen cloths): the policy
    covers most of each cloth and earns more of the seed's reward than the best straight line
    (what PPO optimizes; on coverage alone the straight line is as good, see the README)."""
    from clothlab.bench.fling import FlingBench, run_fling_bench

    def bench(policy):
        return run_fling_bench(
            FlingBench(
                version=1, policy=policy, episodes=32, num_envs=32, seed=600_000, progress=False
            )
        )

    shipped, straight = bench("full"), bench("straight")
    assert [e["length"] for e in shipped["episodes"]] == [e["length"] for e in straight["episodes"]]
    assert shipped["coverage_mean"] >= 0.75
    assert shipped["total_mean"] > straight["total_mean"] + 0.3
