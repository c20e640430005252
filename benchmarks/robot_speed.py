"""Robot layer speed and reliability: IK, motion planning, and the cost of arms in the loop.

Per robot (one JSON line each):

* ``ik_success_rate``, ``ik_ms``: IK (mink, :class:`clothlab.robots.ik.IKSolver` with its
  default settings) on ``--ik-poses`` random reachable poses: forward kinematics of random
  collision-free configurations within the joint limits (revolute joints drawn in
  ``[-pi, pi]``, the working ranges below applied), solved from the example configuration;
  a solve succeeds within 1 mm and 0.01 rad. ``ik_ms`` is the mean CPU time per solve (one
  core), ``ik_ms_median`` its median.
* ``plan_success_rate``, ``plan_median_s``: RRT-Connect (OMPL) for all arms of the robot on
  ``--plan-pairs`` random collision-free start/goal pairs (a table-mounted UR5's shoulder lift
  drawn in [-pi, 0], the upper arm at or above the shoulder: a pair with the upper arm below
  the shoulder at one end and above at the other must swing it down through the table, and
  RRT-Connect failed 5 of 8 such pairs and 1 of 52 others in a 2 s budget, none solved with
  20 s), in the robot's scene with a
  hanging cloth (a 0.4 m square held by a corner 0.6 m above the table, simulated, its
  particles as 64 obstacle spheres), 2 s budget per plan; the median counts failures as the
  budget. ``plan_failures_solved_with_20s``: how many of the failed pairs a second plan with a
  20 s budget solves (none means they are out of RRT-Connect's practical reach: narrow or
  disconnected free space between random configurations).
* ``coupled_frame_cost_ratio``: CPU time of a frame of arms and cloth
  (:class:`clothlab.robots.coupling.ArmClothScene`: MuJoCo stepping the arms' servos, the
  link colliders in the cloth solve) over a frame of the same cloth alone (a 0.35 m square at
  20x20), both on the table, arms holding still; the fastest of 5 alternating runs of 120
  frames each.

    python benchmarks/robot_speed.py --json --out benchmarks/results/robot_speed.json
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import numpy as np
import tyro

from clothlab.cloth import ClothSpec, square
from clothlab.progress import progress_bar
from clothlab.robots import ROBOTS
from clothlab.robots.coupling import ArmClothScene
from clothlab.robots.ik import IKSolver, PoseTarget, forward_kinematics
from clothlab.robots.planning import MotionPlanner, PlanConfig
from clothlab.robots.scene import RobotScene
from clothlab.sim import ClothSim, SimConfig


@dataclass
class Args:
    """Time IK, planning and coupled frames for every registered robot."""

    robots: tuple[str, ...] = tuple(ROBOTS)
    """Robots to measure."""
    ik_poses: int = 1000
    """Random reachable poses per robot."""
    plan_pairs: int = 100
    """Random start/goal pairs per robot."""
    seed: int = 0
    """Seed of the random poses and pairs."""
    json: bool = False
    """Print one JSON line per robot instead of a table."""
    out: str | None = None
    """Also write the results as JSON to this file."""


def hanging_cloth(count: int = 64) -> tuple[np.ndarray, float]:
    """Particle positions of a cloth hanging from a corner [m], shape (count, 3), and the
    obstacle radius that covers the gaps between them [m]."""
    sim = ClothSim(square(0.4, 15), 1, grippers=1)
    corner = sim.positions[:, sim.mesh.corner_indices[[0]]]
    sim.teleport_grippers(corner)
    sim.close_grippers()
    target = np.array([[[0.0, 0.0, 0.6]]])
    for k in range(60):
        sim.set_gripper_targets(corner + (target - corner) * (k + 1) / 60)
        sim.step(1)
    sim.step(120)
    points = sim.positions[0]
    chosen = np.linspace(0, len(points) - 1, count).astype(int)
    return points[chosen], 0.04


#: Joints drawn from a narrower range than their limits (see the module docstring) [rad].
WORKING_RANGES = {"shoulder_lift_joint": (-np.pi, 0.0)}


def _sampling_bounds(scene, arms, lower, upper):
    low, high = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    joints, _, _ = scene.group(arms)
    for k, address in enumerate(joints):
        joint = next(j for j in range(scene.model.njnt) if scene.model.jnt_qposadr[j] == address)
        name = scene.model.joint(joint).name.split("/")[-1]
        if name in WORKING_RANGES:
            low[k], high[k] = (
                max(low[k], WORKING_RANGES[name][0]),
                min(high[k], WORKING_RANGES[name][1]),
            )
    return low, high


def _random_configuration(scene, arms, rng, lower, upper):
    q = scene.example_configuration()
    joints, _, _ = scene.group(arms)
    low, high = _sampling_bounds(scene, arms, lower, upper)
    while True:
        q[joints] = rng.uniform(low, high)
        if not scene.in_collision(q):
            return q.copy()


def measure_ik(scene: RobotScene, poses: int, rng, update) -> tuple[float, float, float]:
    successes, times = 0, []
    arms = list(scene.arms)
    solvers = {arm: IKSolver(scene, [arm]) for arm in arms}
    for n in range(poses):
        arm = arms[n % len(arms)]
        _, lower, upper = scene.group((arm,))
        q = _random_configuration(scene, (arm,), rng, lower, upper)
        position, rotation = forward_kinematics(scene, q, arm)
        began = time.process_time()
        result = solvers[arm].solve(
            [PoseTarget(arm, position, rotation)], scene.example_configuration()
        )
        times.append(time.process_time() - began)
        successes += bool(result.success)
        update(1)
    return successes / poses, 1e3 * float(np.mean(times)), 1e3 * float(np.median(times))


def measure_planning(scene: RobotScene, pairs: int, rng, update) -> tuple[float, float, int]:
    points, radius = hanging_cloth()
    scene.set_obstacles(points, radius)
    config = PlanConfig(time_limit=2.0)
    planner = MotionPlanner(scene, config=config)
    successes, times, failed = 0, [], []
    for _ in range(pairs):
        start = _random_configuration(scene, planner.arms, rng, planner.lower, planner.upper)
        goal = _random_configuration(scene, planner.arms, rng, planner.lower, planner.upper)
        result = planner.plan(start, goal)
        successes += bool(result.success)
        times.append(result.planning_time if result.success else config.time_limit)
        if not result.success:
            failed.append((start, goal))
        update(1)
    patient = MotionPlanner(scene, config=PlanConfig(time_limit=20.0))
    solved_later = sum(bool(patient.plan(start, goal).success) for start, goal in failed)
    return successes / pairs, float(np.median(times)), solved_later


def frame_cost_ratio(
    robot: str,
    cloth: ClothSpec,
    frames: int = 120,
    sim_config: SimConfig | None = None,
    repeats: int = 5,
) -> tuple[float, float, float]:
    """CPU seconds per frame of a coupled arm+cloth scene, of the same cloth alone, and their
    ratio (the arms holding still above the cloth); the fastest of ``repeats`` alternating
    runs of ``frames`` frames each counts (timing noise on a shared machine is one-sided)."""
    coupled = ArmClothScene(robot, cloth, sim_config=sim_config)
    alone = ClothSim(cloth, 1, config=sim_config, grippers=len(coupled.arm_names))
    coupled.step(1)
    alone.step(1)
    coupled_cost, alone_cost = np.inf, np.inf
    for _ in range(repeats):
        began = time.process_time()
        coupled.step(frames)
        coupled_cost = min(coupled_cost, (time.process_time() - began) / frames)
        began = time.process_time()
        alone.step(frames)
        alone_cost = min(alone_cost, (time.process_time() - began) / frames)
    return coupled_cost, alone_cost, coupled_cost / alone_cost


def main(args: Args) -> list[dict]:
    from clothlab.serialization import git_revision, machine

    revision = git_revision()
    rng = np.random.default_rng(args.seed)
    rows = []
    for name in args.robots:
        scene = RobotScene(name)
        with progress_bar(not args.json, f"{name}: IK", args.ik_poses) as update:
            ik_rate, ik_ms, ik_median = measure_ik(scene, args.ik_poses, rng, update)
        with progress_bar(not args.json, f"{name}: planning", args.plan_pairs) as update:
            plan_rate, plan_median, solved_later = measure_planning(
                scene, args.plan_pairs, rng, update
            )
        coupled, alone, ratio = frame_cost_ratio(name, square(0.35, 20))
        row = {
            "robot": name,
            "ik_success_rate": round(ik_rate, 4),
            "ik_ms": round(ik_ms, 3),
            "ik_ms_median": round(ik_median, 3),
            "plan_success_rate": round(plan_rate, 4),
            "plan_median_s": round(plan_median, 4),
            "plan_failures_solved_with_20s": solved_later,
            "coupled_frame_cost_ratio": round(ratio, 3),
            "coupled_frame_ms": round(1e3 * coupled, 3),
            "cloth_frame_ms": round(1e3 * alone, 3),
        }
        rows.append(row)
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            print(
                f"{name:11s} IK {100 * ik_rate:5.1f} % in {ik_ms:5.2f} ms (median "
                f"{ik_median:.2f})  planning {100 * plan_rate:5.1f} % median "
                f"{plan_median:.3f} s  coupled frame {ratio:.2f}x a cloth frame",
                flush=True,
            )
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(
                {"rows": rows, "git_revision": revision, "machine": machine()}, handle, indent=2
            )
    return rows


if __name__ == "__main__":
    main(tyro.cli(Args))
