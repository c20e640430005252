"""The robot side of the learned grasp in ``clothlab/UnfoldAir-v0`` (seed 000: "analytical
inverse kinematics ... closest solution to predefined example; RRT-connect to plan the motion;
real-time collision checking against ... both robot arms, table and detected cloth").

Two UR5 arms (:data:`clothlab.robots.models.ROBOTS` ``"unfold_ur5"``) stand 0.9 m apart on
either side of the hang pose. Before the right arm may grasp, its grasp pose and its pre-grasp
pose (``pre_grasp`` back along the approach) must have IK solutions near the example
configuration, neither may collide with the table, the robots or the cloth (the cloth's
particles as spheres, except those within :data:`GRASP_CLEARANCE` of the grasp point, which
the jaws are meant to reach), and RRT-Connect (OMPL) must find a path from the arm's home to
the pre-grasp pose with the left arm holding the cloth where it is. A failed plan is typed
(``unreachable``, ``collision``, ``no path``) and the arm never moves.

What is simulated and what is not: the planned pose is where the right gripper then grasps and
the stretch starts; the arms' links are checked against the cloth when planning but do not push
it in the simulation (the cloth moves with the grippers only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Plan outcomes (``info["plan"]``).
PLAN_OUTCOMES = ("ok", "unreachable", "collision", "no path")
#: Cloth particles within this distance of the grasp point are not obstacles [m].
GRASP_CLEARANCE = 0.06
#: Radius of the cloth's obstacle spheres [m].
CLOTH_RADIUS = 0.01
#: The left gripper holds the cloth with its jaws horizontal, approaching along +x.
HOLD_ROTATION = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
#: The right arm waits at home pointing down (``unfold_air_procedure.HOME``).
HOME_ROTATION = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class GraspPlan:
    """A planned grasp: outcome code (index into :data:`PLAN_OUTCOMES`), why, path length."""

    outcome: int
    reason: str
    waypoints: int = 0

    @property
    def ok(self) -> bool:
        return self.outcome == 0


class ArmGraspPlanner:
    """IK and RRT-Connect for the right arm's grasp, the left arm holding the cloth.

    Args:
        num_particles: Cloth particles (obstacle capacity).
        pre_grasp: Pre-grasp distance back along the approach [m] (ICRA 2024: 5-25 cm).
        max_checks: RRT-Connect's budget of collision checks per plan.
        time_limit: Safety net on a plan's wall time [s].
    """

    def __init__(
        self,
        num_particles: int,
        pre_grasp: float = 0.1,
        max_checks: int = 20_000,
        time_limit: float = 10.0,
    ):
        from clothlab.robots.ik import IKConfig, IKSolver
        from clothlab.robots.planning import MotionPlanner, PlanConfig
        from clothlab.robots.scene import RobotScene

        if not (np.isfinite(pre_grasp) and 0.0 <= pre_grasp <= 0.5):
            raise ValueError(f"pre_grasp must lie in [0, 0.5] m, got {pre_grasp}")
        self.scene = RobotScene("unfold_ur5", max_obstacles=num_particles)
        self.pre_grasp = float(pre_grasp)
        config = IKConfig(position_tolerance=2e-3, orientation_tolerance=2e-2, restarts=8)
        checked = IKConfig(
            position_tolerance=2e-3, orientation_tolerance=2e-2, restarts=8, check_collisions=True
        )
        self.ik = IKSolver(self.scene, ["right"], config)
        self.free_ik = IKSolver(self.scene, ["right"], checked)
        self.hold_ik = IKSolver(self.scene, ["left"], checked)
        # A check budget and a reseeded generator per plan: the outcome does not depend on the
        # machine's speed or on the plans before it (only whether a path exists matters here,
        # so no time-budgeted smoothing).
        self.planner = MotionPlanner(
            self.scene,
            ["right"],
            PlanConfig(time_limit=time_limit, max_checks=max_checks, simplify=False),
        )
        from clothlab.robots.ik import PoseTarget
        from clothlab.tasks.unfold_air_procedure import HOME

        home = self.free_ik.solve([PoseTarget("right", HOME, HOME_ROTATION)])
        if not home.success:
            raise RuntimeError(f"the right arm cannot reach its home {HOME}: {home.reason}")
        self.home = home.configuration
        self._holds: dict[tuple, np.ndarray] = {}

    def _holding(self, held_tcp: np.ndarray) -> np.ndarray:
        """The configuration with the left gripper at ``held_tcp`` (cached per millimetre:
        the cloth is held at the hang pose) and the right arm at home."""
        from clothlab.robots.ik import PoseTarget

        key = tuple(np.round(held_tcp, 3))
        if key not in self._holds:
            self.hold_ik.reseed(0)
            holding = self.hold_ik.solve([PoseTarget("left", held_tcp, HOLD_ROTATION)], self.home)
            if not holding.success:
                raise RuntimeError(f"the left arm cannot hold the cloth at {key}: {holding.reason}")
            q = holding.configuration.copy()
            right = self.scene.arm("right").qpos
            q[right] = self.home[right]
            self._holds[key] = q
        return self._holds[key]

    def plan(
        self,
        held_tcp: np.ndarray,
        tcp: np.ndarray,
        rotation: np.ndarray,
        cloth: np.ndarray,
        seed: int,
    ) -> GraspPlan:
        """Plans one grasp.

        Args:
            held_tcp: Where the left gripper holds the cloth [m], shape (3,).
            tcp: Grasp TCP position [m], shape (3,).
            rotation: Grasp rotation (columns: closing, finger width, approach), (3, 3).
            cloth: Particle positions [m], shape (P, 3).
            seed: Seeds the IK restarts (a trial's plan does not depend on earlier ones).
        """
        from clothlab.robots.ik import PoseTarget

        self.ik.reseed([int(seed), 1])
        self.free_ik.reseed([int(seed), 3])
        self.scene.set_obstacles(np.zeros((0, 3)), CLOTH_RADIUS)
        start = self._holding(np.asarray(held_tcp, dtype=float)).copy()
        right = self.scene.arm("right").qpos
        target = PoseTarget("right", np.asarray(tcp), rotation)
        if not self.ik.solve([target], start).success:
            return GraspPlan(1, "no IK solution for the grasp pose")
        grasp = self.free_ik.solve([target], start)
        if not grasp.success:
            return GraspPlan(2, "every IK solution of the grasp pose hits the table or a robot")
        pre_tcp = np.asarray(tcp) - self.pre_grasp * np.asarray(rotation)[:, 2]
        pre_target = PoseTarget("right", pre_tcp, rotation)
        pre = self.free_ik.solve([pre_target], grasp.configuration)
        if not pre.success:
            if not self.ik.solve([pre_target], grasp.configuration).success:
                return GraspPlan(1, "no IK solution for the pre-grasp pose")
            return GraspPlan(2, "the pre-grasp configuration hits the table or a robot")
        far = np.linalg.norm(cloth - np.asarray(tcp), axis=1) > GRASP_CLEARANCE
        self.scene.set_obstacles(cloth[far], CLOTH_RADIUS)
        try:
            if self.scene.in_collision(pre.configuration):
                return GraspPlan(2, "the pre-grasp configuration hits the cloth")
            self.planner.hold(start)
            result = self.planner.plan(start, pre.configuration[right], seed=seed)
            if not result.success:
                return GraspPlan(3, result.reason)
            return GraspPlan(0, "", len(result.path))
        finally:
            self.scene.set_obstacles(np.zeros((0, 3)), CLOTH_RADIUS)
