"""Robot models, IK and motion planning (clothlab.robots)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mink")
pytest.importorskip("ompl")

from clothlab.primitives.bimanual import to_absolute_relative  # noqa: E402
from clothlab.robots import ROBOTS, robot_spec  # noqa: E402
from clothlab.robots.ik import (  # noqa: E402
    AbsoluteRelativeTask,
    IKConfig,
    IKSolver,
    PoseTarget,
    forward_kinematics,
)
from clothlab.robots.planning import MotionPlanner, PlanConfig  # noqa: E402
from clothlab.robots.scene import RobotScene  # noqa: E402
from clothlab.robots.trajectory import time_parametrize  # noqa: E402
from clothlab.robots.urdf import urdf_text  # noqa: E402


@pytest.fixture(scope="module")
def scenes():
    return {name: RobotScene(name) for name in ROBOTS}


def _random_configuration(scene, arm, rng):
    qpos, lower, upper = scene.group((arm,))
    q = scene.example_configuration()
    q[qpos] = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi))
    return q


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_every_robot_compiles_collision_free_above_the_table(scenes, name):
    scene = scenes[name]
    assert not scene.in_collision(scene.example_configuration()), scene.contacts()
    # Excluded pairs (touching at the example configuration) are links of one robot only.
    assert all(a.split("/")[0] == b.split("/")[0] for a, b in scene.default_exclusions)
    for arm in scene.arms:
        position, rotation = scene.tcp_pose(arm)
        assert 0.1 < position[2] < 1.0, (arm, position)  # fling_ur5 stands on pedestals
        assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-9)
        assert rotation[2, 2] < -0.5  # the gripper points down in the example configuration


def test_dual_ur5_bases_stand_90_cm_apart():
    mounts = robot_spec("dual_ur5").mounts
    assert abs(mounts[1].position[0] - mounts[0].position[0]) == pytest.approx(0.9)


def test_unknown_robot_and_description_errors_name_the_problem():
    with pytest.raises(KeyError, match="registered"):
        robot_spec("nao")
    with pytest.raises(FileNotFoundError, match="no robot description"):
        urdf_text("nao_description/robots/nao.urdf")
    with pytest.raises(ValueError, match="no movable joints"):
        urdf_text("ur_description/urdf/ur5_robot.urdf", ["wrist_9_joint"])


def test_tiago_collada_meshes_are_converted_and_joints_frozen(scenes):
    scene = scenes["tiago_dual"]
    # torso, head (2), two 7-DoF arms, two fingers per parallel gripper; wheels fixed, hands off
    assert scene.model.nq == 21
    assert "head" in [scene.model.camera(i).name.split("/")[-1] for i in range(scene.model.ncam)]


@pytest.mark.parametrize("name", ["ur5", "panda", "tiago_dual"])
def test_ik_round_trip_reaches_forward_kinematics_poses(scenes, name):
    scene = scenes[name]
    rng = np.random.default_rng(3)
    arm = next(iter(scene.arms))
    solver = IKSolver(scene, [arm])
    reached = 0
    for _ in range(12):
        position, rotation = forward_kinematics(scene, _random_configuration(scene, arm, rng), arm)
        result = solver.solve([PoseTarget(arm, position, rotation)], scene.example_configuration())
        if result.success:
            reached += 1
            got_position, got_rotation = forward_kinematics(scene, result.configuration, arm)
            assert np.linalg.norm(got_position - position) <= 1e-3
            angle = np.arccos(np.clip((np.trace(got_rotation.T @ rotation) - 1) / 2, -1, 1))
            assert angle <= 1e-2
            qpos, lower, upper = scene.group((arm,))
            q = result.configuration[qpos]
            assert np.all(q >= lower - 1e-6) and np.all(q <= upper + 1e-6)
    assert reached >= 11


def test_ik_moves_only_the_chosen_arm(scenes):
    scene = scenes["dual_ur5"]
    solver = IKSolver(scene, ["left"])
    position, rotation = scene.tcp_pose("left")
    start = scene.example_configuration()
    result = solver.solve([PoseTarget("left", position + [0.05, 0.1, -0.05], rotation)], start)
    assert result.success
    right = scene.arm("right").qpos
    assert np.array_equal(result.configuration[right], start[right])


def test_ik_failures_are_results_and_bad_targets_raise(scenes):
    scene = scenes["ur5"]
    solver = IKSolver(scene, config=IKConfig(restarts=2))
    result = solver.solve([PoseTarget("arm", [3.0, 0.0, 0.5])])
    assert not result.success and "out of reach" in result.reason
    with pytest.raises(ValueError, match="finite"):
        PoseTarget("arm", [np.nan, 0.0, 0.3])
    with pytest.raises(ValueError, match="rotation matrix"):
        PoseTarget("arm", [0.1, 0.0, 0.3], np.ones((3, 3)))
    with pytest.raises(ValueError, match="determinant"):
        PoseTarget("arm", [0.1, 0.0, 0.3], np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(ValueError, match="finite"):
        scene.in_collision(np.full(scene.model.nq, np.nan))
    with pytest.raises(ValueError, match="not one of"):
        solver.solve([PoseTarget("left", [0.1, 0.0, 0.3])])


def test_orientation_relaxation_reports_the_offsets_it_used(scenes):
    scene = scenes["tiago_dual"]
    solver = IKSolver(scene, ["left"])
    position, rotation = scene.tcp_pose("left")
    result = solver.solve_relaxed(PoseTarget("left", position + [0.0, 0.05, 0.0], rotation))
    assert result.success and result.relaxation == (0.0, 0.0)
    # Beyond the arm's reach no orientation helps; the reason says so.
    far = solver.solve_relaxed(PoseTarget("left", [0.0, 1.5, 0.2], rotation), step_degrees=10)
    assert not far.success and "within +-10" in far.reason


def test_bimanual_absolute_relative_task_reaches_both_poses(scenes):
    scene = scenes["dual_ur5"]
    rng = np.random.default_rng(5)
    q_target = scene.example_configuration()
    for arm in ("left", "right"):
        qpos = scene.arm(arm).qpos
        q_target[qpos] += rng.uniform(-0.3, 0.3, len(qpos))
    (y1, r1), (y2, r2) = (forward_kinematics(scene, q_target, a) for a in ("left", "right"))
    y_a, y_r, r_a, r_r = to_absolute_relative(y1, y2, r1, r2)
    task = AbsoluteRelativeTask(scene, "left", "right")
    task.set_target(y_a, r_a, y_r, r_r)
    solver = IKSolver(scene, ["left", "right"], IKConfig(max_iterations=60))
    result = solver.solve([], scene.example_configuration(), extra_tasks=[task])
    assert result.success, result.reason
    for arm, (position, rotation) in zip(("left", "right"), ((y1, r1), (y2, r2)), strict=True):
        got_position, got_rotation = forward_kinematics(scene, result.configuration, arm)
        assert np.linalg.norm(got_position - position) < 2e-3
        angle = np.arccos(np.clip((np.trace(got_rotation.T @ rotation) - 1) / 2, -1, 1))
        assert angle < 0.02


def _wall_scene():
    scene = RobotScene("dual_ur5")
    u, v = np.meshgrid(np.linspace(-0.25, 0.25, 8), np.linspace(0.15, 0.65, 8))
    scene.set_obstacles(np.stack([u.ravel(), np.full(u.size, 0.15), v.ravel()], 1), 0.035)
    return scene


def test_planned_paths_are_collision_free_under_dense_rechecking():
    scene = _wall_scene()
    planner = MotionPlanner(scene, ["left"], PlanConfig(time_limit=5.0))
    rng = np.random.default_rng(11)
    planned = 0
    for _ in range(4):
        start, goal = (_valid(planner, rng) for _ in range(2))
        result = planner.plan(start, goal)
        if not result.success:
            continue
        planned += 1
        assert np.allclose(result.path[0], start) and np.allclose(result.path[-1], goal)
        assert planner.first_collision(result.path, step=0.003) is None
        trajectory = result.trajectory
        samples = trajectory.sample(0.002)
        speed = np.abs(np.diff(samples, axis=0)) / 0.002
        assert np.all(speed <= planner.max_speed * 1.01)
    assert planned >= 3


def _valid(planner, rng):
    lower, upper = np.maximum(planner.lower, -np.pi), np.minimum(planner.upper, np.pi)
    while True:
        q = rng.uniform(lower, upper)
        if planner.is_valid(q):
            return q


def test_planning_failures_are_results_with_reasons():
    scene = _wall_scene()
    planner = MotionPlanner(scene, ["left"])
    good = scene.example_configuration()[scene.arm("left").qpos]
    colliding = good.copy()
    colliding[1] = 0.3  # shoulder lifted down through the table
    result = planner.plan(colliding, good)
    assert not result.success and "start configuration in collision" in result.reason
    beyond = good.copy()
    beyond[0] = 10.0
    assert "outside the joint limits" in planner.plan(good, beyond).reason
    with pytest.raises(ValueError, match="NaN"):
        planner.plan(good, np.full_like(good, np.nan))
    with pytest.raises(ValueError, match="shape"):
        planner.plan(good, good[:3])


def test_time_parametrization_keeps_speed_and_acceleration_limits():
    path = np.array([[0.0, 0.0], [1.0, -0.5], [1.2, 0.7]])
    trajectory = time_parametrize(path, np.array([1.0, 2.0]), np.array([2.0, 2.0]))
    dt = 1e-3
    samples = trajectory.sample(dt)
    assert np.allclose(samples[0], path[0]) and np.allclose(samples[-1], path[-1])
    velocity = np.diff(samples, axis=0) / dt
    acceleration = np.diff(velocity, axis=0) / dt
    assert np.all(np.abs(velocity) <= np.array([1.0, 2.0]) * 1.01)
    assert np.all(np.abs(acceleration) <= 2.0 * 1.05)
    assert np.allclose(trajectory.velocity(trajectory.times[1]), 0.0)
    with pytest.raises(ValueError):
        time_parametrize(path, 0.0, 1.0)
