"""Manipulation primitives on arms: Cartesian moves through IK, guarded descent by force,
pick-and-place, and the two-arm motions.

They are the arm versions of :mod:`clothlab.primitives`: the same phases as its
pick-and-place (approach above, guarded descent, close, lift, carry, lower, open, retreat), the
same minimum-jerk paths (:func:`clothlab.primitives.trajectory.minimum_jerk`) and the same
absolute/relative coordinates (:mod:`clothlab.primitives.bimanual`), executed by joint targets
that IK computes every frame instead of by kinematic pinch points. The pick-and-place follows
the TIAGo++ routine of seed ``001_b15a5bf560fb09e7.txt``: pre-pick and pre-place 0.15 m above
the points, fingers pointing down, yaw perpendicular to the pick-to-place line, +-10 degree
relaxation, a descent until the vertical wrist force changes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from clothlab.primitives.bimanual import from_absolute_relative
from clothlab.primitives.trajectory import minimum_jerk
from clothlab.robots.coupling import ArmClothScene
from clothlab.robots.ik import (
    IKConfig,
    IKSolver,
    PoseTarget,
    relax_rotation,
    relaxation_offsets,
)
from clothlab.robots.planning import MotionPlanner, PlanConfig

#: Seed 001: pre-pick and pre-place poses are 0.15 m above the points.
APPROACH_HEIGHT = 0.15


@dataclass(frozen=True)
class DescentResult:
    """Outcome of a guarded descent.

    Attributes:
        contact: Whether the force changed by more than the threshold, shape (E,).
        height: TCP height where the descent stopped [m], shape (E,).
        force_change: Change of the vertical wrist force at the stop [N], shape (E,).
        frames: Frames spent.
    """

    contact: np.ndarray
    height: np.ndarray
    force_change: np.ndarray
    frames: int


@dataclass(frozen=True)
class VerticalPlan:
    """IK for a vertical move between a point and the pose above it (:func:`plan_vertical`).

    Attributes:
        success: Whether one orientation reaches the whole line on one IK branch.
        relaxation: Its (pitch, yaw) offsets from the nominal orientation [deg].
        rotation: The TCP orientation, shape (3, 3).
        above: The configuration at the pose above, shape (nq,) (the move's start).
        reason: Why it failed ('' on success).
    """

    success: bool
    relaxation: tuple[float, float]
    rotation: np.ndarray
    above: np.ndarray
    reason: str = ""


def plan_vertical(
    controller: ArmController,
    arm: str,
    point: np.ndarray,
    rotation: np.ndarray,
    initial: np.ndarray,
    height: float = APPROACH_HEIGHT,
    checks: int = 6,
    max_degrees: float = 10.0,
) -> VerticalPlan:
    """Seed 001's "IK until valid poses are found" for a descent onto ``point`` [m] (3,)
    from ``height`` [m] above it: the smallest +-``max_degrees`` pitch/yaw relaxation of
    ``rotation`` (3, 3) with which the point has an IK solution (random restarts, from
    ``initial`` (nq,)) from which the TCP can be tracked up the vertical line (``checks``
    steps, no restarts, so on the same branch) to the pose above. A pose above that IK alone
    finds may lie on a branch that cannot reach down; this one can."""
    point = np.asarray(point, dtype=float)
    best = None
    for pitch, yaw in relaxation_offsets(max_degrees):
        turned = relax_rotation(rotation, pitch, yaw)
        low = controller.solvers[arm].solve([PoseTarget(arm, point, turned)], initial)
        best = best or low
        if not low.success:
            continue
        q, tracked = low.configuration, True
        for z in np.linspace(point[2], point[2] + height, checks + 1)[1:]:
            step = controller.trackers[arm].solve(
                [PoseTarget(arm, np.array([point[0], point[1], z]), turned)], q
            )
            if not step.success:
                tracked = False
                break
            q = step.configuration
        if tracked:
            return VerticalPlan(True, (pitch, yaw), turned, q)
    reason = f"no orientation within +-{max_degrees:g} deg reaches {point.round(3).tolist()}"
    return VerticalPlan(False, (0.0, 0.0), rotation, best.configuration, f"{reason} and above it")


def grasp_rotation(pick: np.ndarray, place: np.ndarray) -> np.ndarray:
    """TCP rotation pointing down with the jaw across the pick-to-place line (seed 001's yaw
    "perpendicular to the line connecting the pick and place points"), shape (3, 3)."""
    direction = np.asarray(place, float)[:2] - np.asarray(pick, float)[:2]
    norm = np.linalg.norm(direction)
    along = np.array([1.0, 0.0]) if norm < 1e-9 else direction / norm
    jaw = np.array([-along[1], along[0], 0.0])  # the fingers close across the line
    down = np.array([0.0, 0.0, -1.0])
    return np.column_stack([jaw, np.cross(down, jaw), down])


class ArmController:
    """Moves the arms of an :class:`ArmClothScene` by TCP targets (IK per environment).

    Args:
        scene: The coupled scene.
        ik_config: IK settings of free-space moves (:meth:`move_to`, with random restarts);
            moves that follow a path every frame (:meth:`move_cartesian`, descents) solve
            from the last solution without restarts, as a jump to another IK branch would
            swing the arm through the workspace.
        on_frame: Called after every simulated frame (recording).
        plan_config: Settings of the free-space planners (default: :class:`PlanConfig`'s).
        plan_seed: Where set, OMPL's generator is reseeded before each plan (``plan_seed``,
            then ``plan_seed + 1``, ...), so that the plans do not depend on the plans made
            before in the process (with a ``max_checks`` budget in ``plan_config``, nor on
            the machine's speed).
    """

    def __init__(
        self,
        scene: ArmClothScene,
        ik_config: IKConfig | None = None,
        on_frame: Callable[[], None] | None = None,
        plan_config: PlanConfig | None = None,
        plan_seed: int | None = None,
    ) -> None:
        self.scene = scene
        config = ik_config or IKConfig(
            position_tolerance=5e-5,
            orientation_tolerance=1e-3,
            max_iterations=100,
            restarts=4,
            check_collisions=True,
        )
        fingertips = frozenset(scene.fingertip_geoms)
        tracking = replace(config, restarts=0)
        self.solvers = {
            arm: IKSolver(scene.robot, [arm], config, fingertips) for arm in scene.arm_names
        }
        self.trackers = {
            arm: IKSolver(scene.robot, [arm], tracking, fingertips) for arm in scene.arm_names
        }
        self.on_frame = on_frame
        self.ik_failures = 0
        self.last_relaxation = np.zeros((scene.num_envs, 2))
        #: Environments that :meth:`step` simulates (``None``: all); the routines set it to
        #: the environments they act in, so that the others do not advance meanwhile.
        self.running: np.ndarray | None = None
        self.planners: dict[str, MotionPlanner] = {}
        self.plan_config = plan_config
        self.plan_seed = plan_seed
        self._plans = 0

    def solve(
        self,
        arm: str,
        positions: np.ndarray,
        rotation: np.ndarray,
        relaxed: bool = False,
        active: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint targets that put ``arm``'s TCP at ``positions`` [m] (shape (E, 3)) with
        ``rotation`` (shape (3, 3), or (E, 3, 3) per environment), starting from the current
        targets; returns the targets (E, nq) and which environments succeeded (E,); an
        environment whose solve fails, or that is not ``active`` (shape (E,); default all),
        keeps its targets. ``relaxed``: a free-space goal (restarts and seed 001's
        orientation relaxation, whose offsets land in ``last_relaxation``); otherwise a step
        along a path (from the last solution)."""
        solver = self.solvers[arm] if relaxed else self.trackers[arm]
        targets = self.scene.q_target.copy()
        reached = np.zeros(self.scene.num_envs, dtype=bool)
        active = _active(active, self.scene.num_envs)
        rotations = np.broadcast_to(np.asarray(rotation, dtype=float), (self.scene.num_envs, 3, 3))
        for e, position in enumerate(np.asarray(positions, dtype=float)):
            if not active[e]:
                continue
            target = PoseTarget(arm, position, rotations[e])
            if relaxed:
                result = solver.solve_relaxed(target, initial=targets[e])
                self.last_relaxation[e] = result.relaxation
            else:
                result = solver.solve([target], targets[e])
            reached[e] = result.success
            if result.success:
                targets[e] = result.configuration
        self.ik_failures += int((active & ~reached).sum())
        return targets, reached

    def step(self, frames: int = 1) -> None:
        """Steps the scene (the environments of ``running``, default all), calling
        ``on_frame`` after each frame."""
        for _ in range(frames):
            self.scene.step(1, self.running)
            if self.on_frame is not None:
                self.on_frame()

    def move_to(
        self,
        arm: str,
        positions: np.ndarray,
        rotation: np.ndarray,
        seconds: float,
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """A free-space move of ``arm`` to the IK solution of a pose: a collision-free
        joint-space path (:class:`clothlab.robots.planning.MotionPlanner`, RRT-Connect) timed
        under the joint limits and not faster than ``seconds``, or the straight minimum-jerk
        joint path where that is collision-free. Returns which environments reached the pose
        (IK solved and a path found; the others, and those not ``active``, stay where they
        are)."""
        if not (np.isfinite(seconds) and seconds > 0):
            raise ValueError(f"seconds must be a positive duration [s], got {seconds}")
        goals, reached = self.solve(arm, positions, rotation, relaxed=True, active=active)
        return self.move_joints(arm, goals, seconds, reached)

    def move_joints(
        self, arm: str, goals: np.ndarray, seconds: float, active: np.ndarray | None = None
    ) -> np.ndarray:
        """A free-space move of ``arm``'s joints to ``goals`` (shape (E, nq); only the arm's
        joints are used), planned as :meth:`move_to` plans; returns which environments got
        there (the others, and those not ``active``, stay where they are)."""
        if not (np.isfinite(seconds) and seconds > 0):
            raise ValueError(f"seconds must be a positive duration [s], got {seconds}")
        reached = _active(active, self.scene.num_envs).copy()
        joints = self.scene.robot.arm(arm).qpos
        paths = []
        for e in range(self.scene.num_envs):
            start = self.scene.q_target[e].copy()
            path = self._free_path(arm, start, goals[e], seconds) if reached[e] else None
            reached[e] = path is not None
            paths.append(path if path is not None else start[None])
        for frame in range(max(len(p) for p in paths)):
            targets = self.scene.q_target.copy()
            for e, path in enumerate(paths):
                targets[e, joints] = path[min(frame, len(path) - 1), joints]
            self.scene.set_joint_targets(targets)
            self.step(1)
        return reached

    def _free_path(
        self, arm: str, start: np.ndarray, goal: np.ndarray, seconds: float
    ) -> np.ndarray | None:
        """Per-frame configurations from ``start`` to ``goal`` (shape (F, nq)) avoiding the
        table and the robot itself, or ``None``."""
        if arm not in self.planners:
            self.planners[arm] = MotionPlanner(self.scene.robot, [arm], self.plan_config)
        planner = self.planners[arm]
        planner.hold(start)  # the other arms where they are now
        joints = planner.joints
        dt = self.scene.sim.config.frame_dt
        straight = np.stack([start[joints], goal[joints]])
        if planner.first_collision(straight) is None:
            # A minimum-jerk move peaks at 1.875 distance / duration: stretch the duration so
            # that no joint outruns its servo's speed limit.
            fastest = float(np.max(np.abs(goal - start) / self.scene.max_speed))
            frames = max(1, int(np.ceil(max(seconds, 1.875 * fastest) / dt)))
            return minimum_jerk(start, goal, frames)
        seed = None if self.plan_seed is None else self.plan_seed + self._plans
        self._plans += 1
        result = planner.plan(start, goal[joints], seed=seed)
        if not result.success:
            return None
        samples = result.trajectory.sample(dt)
        minimum = int(np.ceil(seconds / dt))
        if len(samples) < minimum:  # slow down to the requested duration
            times = np.linspace(0.0, result.trajectory.duration, minimum)
            samples = np.array([result.trajectory.position(t) for t in times])
        path = np.repeat(start[None], len(samples), axis=0)
        path[:, joints] = samples
        return path

    def move_cartesian(
        self,
        arm: str,
        path: np.ndarray,
        rotation: np.ndarray,
        active: np.ndarray | None = None,
    ) -> None:
        """Follows TCP waypoints [m], shape (F, E, 3), one per frame, with IK every frame
        (environments not ``active`` hold still)."""
        for waypoint in np.asarray(path, dtype=float):
            targets, _ = self.solve(arm, waypoint, rotation, active=active)
            self.scene.set_joint_targets(targets)
            self.step(1)

    def guarded_descent(
        self,
        arm: str,
        rotation: np.ndarray,
        speed: float = 0.05,
        max_travel: float = 0.25,
        threshold: float = 1.0,
        active: np.ndarray | None = None,
    ) -> DescentResult:
        """Lowers the TCP at ``speed`` [m/s] until the vertical wrist force changes by more
        than ``threshold`` [N] (seed 001's "descend until a variation in the vertical force")
        or ``max_travel`` [m] is covered; each environment stops on its own (those not
        ``active`` do not move and report no contact)."""
        if not (speed > 0 and max_travel > 0 and threshold > 0):
            raise ValueError("speed, max_travel and threshold must be positive")
        scene, index = self.scene, self.scene.arm_names.index(arm)
        step = speed * scene.sim.config.frame_dt
        baseline = scene.wrist_forces()[:, index, 2].copy()
        active = _active(active, scene.num_envs)
        moving = active.copy()
        change = np.zeros(scene.num_envs)
        # Open loop along the vertical from where the descent starts: reading the TCP back
        # every frame would let the servo's lag accumulate into a sideways drift.
        goal = scene.tcp_positions()[:, index].copy()
        spent = 0
        for _ in range(int(np.ceil(max_travel / step))):
            spent += 1
            goal[moving, 2] -= step
            targets, _ = self.solve(arm, goal, rotation, active=moving)
            scene.set_joint_targets(np.where(moving[:, None], targets, scene.q))
            self.step(1)
            change = scene.wrist_forces()[:, index, 2] - baseline
            moving &= np.abs(change) <= threshold
            if not moving.any():
                break
        # Hold where contact was felt (the servo target is the present configuration).
        scene.set_joint_targets(np.where(active[:, None], scene.q, scene.q_target))
        return DescentResult(active & ~moving, scene.tcp_positions()[:, index, 2], change, spent)


@dataclass(frozen=True)
class PickPlaceResult:
    """Outcome of :func:`arm_pick_and_place`.

    Attributes:
        grasped: Particles grasped per environment, shape (E,).
        pick: The descent onto the pick point.
        place: The descent onto the place point (``None`` when it went to a fixed height).
    """

    grasped: np.ndarray
    pick: DescentResult
    place: DescentResult | None


def arm_pick_and_place(
    controller: ArmController,
    arm: str,
    pick: np.ndarray,
    place: np.ndarray,
    place_height: float = 0.02,
    seconds: float = 1.0,
    active: np.ndarray | None = None,
    rotations: np.ndarray | None = None,
    approach: np.ndarray | None = None,
    approach_height: float = APPROACH_HEIGHT,
    place_by_force: bool = False,
    home: np.ndarray | None = None,
) -> PickPlaceResult:
    """Seed 001's routine with one arm in every environment: pre-pick, guarded descent,
    close, back to pre-pick, to pre-place, down (to ``place_height`` [m] above the place
    point, or with ``place_by_force`` until the wrist feels the surface, as the seed does),
    open, back up (and to ``home``). The vertical moves keep the orientation the free-space
    move to the pose above reached (within seed 001's +-10 degree relaxation).

    Args:
        controller: The arm controller.
        arm: Arm to use.
        pick: Pick points [m], shape (E, 3).
        place: Place points [m], shape (E, 3).
        place_height: Release height above the place point [m] (without ``place_by_force``).
        seconds: Duration of each free-space move [s].
        active: Environments that run the routine, shape (E,); the others' arms hold still
            (their gripper opens and closes where it is); default: all.
        rotations: TCP orientations of the pick and of the place moves, shape (E, 2, 3, 3)
            (e.g. relaxed ones found beforehand); default: fingers down, yaw across the
            pick-to-place line (:func:`grasp_rotation`).
        approach: Joint configurations at the poses above the pick and the place, shape
            (E, 2, nq) (:func:`plan_vertical`'s ``above``, with ``rotations``); default: IK
            of those poses within seed 001's relaxation.
        approach_height: Height of the poses above the points [m] (seed 001: 0.15).
        place_by_force: Descend onto the place point until the vertical force changes.
        home: Joint configurations to return to at the end, shape (E, nq) (seed 001: the
            initial one); default: stay above the place point.
    """
    pick, place = np.asarray(pick, dtype=float), np.asarray(place, dtype=float)
    scene = controller.scene
    if pick.shape != (scene.num_envs, 3) or place.shape != pick.shape:
        raise ValueError(f"pick and place must have shape ({scene.num_envs}, 3)")
    if not (np.all(np.isfinite(pick)) and np.all(np.isfinite(place))):
        raise ValueError("pick and place contain NaN or infinite values")
    if rotations is None:
        rotation = np.stack([grasp_rotation(a, b) for a, b in zip(pick, place, strict=True)])
        rotations = np.stack([rotation, rotation], axis=1)
    rotations = np.asarray(rotations, dtype=float)
    if rotations.shape != (scene.num_envs, 2, 3, 3):
        raise ValueError(f"rotations must have shape ({scene.num_envs}, 2, 3, 3)")
    if not (np.isfinite(approach_height) and approach_height > 0):
        raise ValueError(f"approach_height must be a positive height [m], got {approach_height}")
    above = np.array([0.0, 0.0, approach_height])
    active = _active(active, scene.num_envs)
    index = scene.arm_names.index(arm)
    frames = max(1, int(round(0.5 * seconds / scene.sim.config.frame_dt)))

    def go_above(k: int, point: np.ndarray) -> np.ndarray:
        """The free-space move to the pose above ``point``; the orientation it reached."""
        if approach is not None:
            controller.move_joints(arm, approach[:, k], seconds, active)
            return rotations[:, k]
        controller.move_to(arm, point + above, rotations[:, k], seconds, active)
        offsets = controller.last_relaxation
        return np.stack(
            [relax_rotation(r, *o) for r, o in zip(rotations[:, k], offsets, strict=True)]
        )

    def vertical(target: np.ndarray, rotation: np.ndarray) -> None:
        tcp = scene.tcp_positions()[:, index]
        controller.move_cartesian(arm, minimum_jerk(tcp, target, frames), rotation, active)

    previous, controller.running = controller.running, active  # the others wait
    try:
        at_pick = go_above(0, pick)
        travel = approach_height + 0.1
        pick_descent = controller.guarded_descent(arm, at_pick, max_travel=travel, active=active)
        grasped = np.where(active, scene.close(arm), 0)
        vertical(scene.tcp_positions()[:, index] + above, at_pick)
        at_place = go_above(1, place)
        place_descent = None
        if place_by_force:
            place_descent = controller.guarded_descent(
                arm, at_place, max_travel=travel, active=active
            )
        else:
            vertical(place + np.array([0.0, 0.0, place_height]), at_place)
        scene.open(arm)
        vertical(scene.tcp_positions()[:, index] + above, at_place)
        if home is not None:
            controller.move_joints(arm, np.asarray(home, dtype=float), seconds, active)
        return PickPlaceResult(grasped, pick_descent, place_descent)
    finally:
        controller.running = previous


def _active(active: np.ndarray | None, num_envs: int) -> np.ndarray:
    if active is None:
        return np.ones(num_envs, dtype=bool)
    active = np.asarray(active, dtype=bool)
    if active.shape != (num_envs,):
        raise ValueError(f"active must have shape ({num_envs},), got {active.shape}")
    return active


def move_bimanual(
    controller: ArmController,
    arms: tuple[str, str],
    absolute: np.ndarray,
    relative: np.ndarray,
    rotation: np.ndarray,
) -> None:
    """Moves the absolute frame of two TCPs along ``absolute`` [m] (shape (F, E, 3)) keeping
    their relative position ``relative`` [m] (shape (E, 3)), both TCPs at ``rotation``
    (shape (3, 3) or (E, 3, 3))."""
    first, second = arms
    for y_a in np.asarray(absolute, dtype=float):
        y1, y2, _, _ = from_absolute_relative(y_a, relative)
        targets, _ = controller.solve(first, y1, rotation)
        controller.scene.set_joint_targets(targets)
        targets, _ = controller.solve(second, y2, rotation)
        controller.scene.set_joint_targets(targets)
        controller.step(1)


def stretch_until(
    controller: ArmController,
    arms: tuple[str, str],
    rotation: np.ndarray,
    tension: float = 2.0,
    speed: float = 0.02,
    max_travel: float = 0.3,
) -> tuple[np.ndarray, np.ndarray]:
    """Moves two grippers apart along the line between them, the absolute frame fixed, until
    the cloth's tension (the pull along that line, mean of both grippers) exceeds ``tension``
    [N] (ICRA 2024 unfolding protocol: "stretch until tension > 2 N").

    Returns:
        The tension reached [N] and whether it was reached, each shape (E,).
    """
    for name, value in (("tension", tension), ("speed", speed), ("max_travel", max_travel)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive, got {value}")
    scene = controller.scene
    first, second = (scene.arm_names.index(a) for a in arms)
    step = speed * scene.sim.config.frame_dt
    reached = np.zeros(scene.num_envs, dtype=bool)
    pull = np.zeros(scene.num_envs)
    for _ in range(int(np.ceil(max_travel / step))):
        tcp = scene.tcp_positions()
        line = tcp[:, second] - tcp[:, first]
        line[:, 2] = 0.0
        line /= np.maximum(np.linalg.norm(line, axis=1, keepdims=True), 1e-9)
        forces = scene.sim.gripper_forces
        pull = 0.5 * (
            np.sum(forces[:, second] * line, axis=1) * -1.0
            + np.sum(forces[:, first] * line, axis=1)
        )
        reached |= pull > tension
        if reached.all():
            break
        widen = (step * ~reached)[:, None] * line
        y_a = 0.5 * (tcp[:, first] + tcp[:, second])
        relative = tcp[:, second] - tcp[:, first] + 2.0 * widen
        move_bimanual(controller, arms, y_a[None], relative, rotation)
    return pull, reached
