"""Seed 003's two arms in the towel pipeline's loop: a :class:`TowelCell` whose grippers are
the fingertips of the robot layer's ``dual_ur5`` rig (two UR5 arms 90 cm apart, 35 cm behind
the table's centre; seed ``003_6657a2c65b0f0622.txt``, "Hardware").

:class:`ArmTowelCell` takes over a floating-gripper cell's towel as it lies (positions and
velocities) and offers the same motions: a grasp is a planned free-space move of the arm to
above the point (:meth:`clothlab.robots.primitives.ArmController.move_to`, RRT-Connect where
the straight joint path collides) and a descent along a Cartesian path; moves and fold arcs
follow the fingertip waypoints with IK every frame; a parked gripper opens, rises 10 cm and
its arm returns to its rest pose. The arms' fingers, palms and wrists collide with the cloth
(:class:`clothlab.robots.coupling.ArmClothScene`). The stages are unchanged: the alignment
and folding stages (:class:`clothlab.pipeline.towel_folding.Folding`) talk to the cell
only through its methods.

Only the stages on the table run on the arms (``clothlab bench towel-pipeline --fold-arms``:
the two folds): in the air the pipeline's motions leave the arms' reach
(``benchmarks/towel_reach.py``). Gripper 1 is the left arm's, gripper 0 the right arm's, as
in that benchmark; of a pair of grasps, each arm takes the one that keeps the farther
reach shorter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clothlab.pipeline.towel_scene import GRIP_RADIUS, REGRASP_REACH, TowelCell
from clothlab.primitives.trajectory import minimum_jerk
from clothlab.robots.coupling import ArmClothScene
from clothlab.robots.ik import PoseTarget
from clothlab.robots.planning import PlanConfig
from clothlab.robots.primitives import ArmController, grasp_rotation
from clothlab.sim import GripperSpec

#: The arm that carries each of the cell's grippers.
ARM_OF_GRIPPER = {0: "right", 1: "left"}
#: The robot layer's rig of seed 003.
RIG = "dual_ur5"
#: Height a parked gripper rises before its arm goes to rest [m].
PARK_RISE = 0.1
#: Duration of a free-space move to above a grasp [s] (at least: the planner slows it to
#: the joints' speed limits).
APPROACH_SECONDS = 1.5
#: Height above the seen cloth surface at which the fingertips close [m]: the pinch
#: reaches the cloth below (:data:`~clothlab.pipeline.towel_scene.GRIP_RADIUS`). Pads driven
#: onto the surface point, or down until the wrist felt 1 N (a guarded descent), pressed the
#: cloth into the table, and the simulator flagged the squeezed particles.
CLEARANCE = 0.002
#: Tilts of the fingertips away from the arm's base a grasp tries, in turn [deg]: a point
#: the arm cannot reach pointing straight down it may reach as a slide grasp (the seed slides
#: its grasps under the edges).
GRASP_TILTS = (0.0, 15.0, 30.0, 45.0)
#: Duration of the descent from above a grasp to the cloth [s]: in 0.3 s (the floating
#: grippers' descent) the arm's servos overshoot by the clearance.
DESCENT_SECONDS = 0.8
#: Duration of an arm's move from above its fingertips to its rest pose [s] (at least).
PARK_SECONDS = 1.5


@dataclass
class ArmStats:
    """What the arms could not do in one cell.

    Attributes:
        unreached: Free-space moves to above a grasp that found no IK solution or no
            collision-free path (the grasp then closes on nothing).
        turned: Frames of a tracked path (descent, move, fold arc) in which an arm's
            fingertips could not keep their rotation (they kept only their position).
        ik_failures: Frames of a tracked path whose position IK failed too for an arm (it
            then holds its last solution).
        parks_failed: Returns to the rest pose that found no path (the arm stays above the
            cloth).
        tilted: Grasps made with the fingertips tilted (:data:`GRASP_TILTS`).
    """

    unreached: int = 0
    tilted: int = 0
    turned: int = 0
    ik_failures: int = 0
    parks_failed: int = 0

    def to_json(self) -> dict[str, int]:
        return {
            "unreached": self.unreached,
            "ik_failures": self.ik_failures,
            "parks_failed": self.parks_failed,
            "tilted": self.tilted,
            "turned": self.turned,
        }


@dataclass
class ArmTowelCell(TowelCell):
    """A :class:`TowelCell` whose two grippers the ``dual_ur5`` arms carry.

    Attributes:
        scene: The arms and the towel, stepped together.
        controller: Moves the arms by fingertip targets (IK per frame).
        stats: What the arms could not reach.
    """

    scene: ArmClothScene | None = None
    controller: ArmController | None = None
    stats: ArmStats = field(default_factory=ArmStats)
    _rotations: dict = field(default_factory=dict)

    @classmethod
    def from_cell(cls, cell: TowelCell, arms: str = "dynamic") -> ArmTowelCell:
        """The towel of ``cell`` as it is now (no gripper may hold it), on the arms at rest.

        Raises:
            ValueError: ``cell`` still holds the towel.
        """
        if len(cell.held(0)) or len(cell.held(1)):
            raise ValueError("the towel is handed to the arms as it lies: release it first")
        scene = ArmClothScene(
            RIG, cell.sim.mesh.spec, gripper=GripperSpec(radius=GRIP_RADIUS), arms=arms
        )
        scene.sim.reset(cell.sim.positions, cell.sim.velocities)
        scene.sim.teleport_grippers(scene.tcp_positions())
        arm_cell = cls(cell.towel, scene.sim, cell.hang_height, cell.on_frame, cell.frames)
        arm_cell.scene = scene
        # Planned with a budget of checks, reseeded before each plan and without time-boxed
        # smoothing: a trial's plans depend neither on the trials before it in the process
        # nor on the machine's speed.
        arm_cell.controller = ArmController(
            scene,
            on_frame=arm_cell._count,
            plan_config=PlanConfig(time_limit=30.0, max_checks=20_000, simplify=False),
            plan_seed=0,
        )
        return arm_cell

    # ------------------------------------------------------------------ grippers and arms
    def _index(self, gripper: int) -> int:
        """The simulator's index of the cell's gripper ``gripper``."""
        return self.scene.arm_names.index(ARM_OF_GRIPPER[gripper])

    def _base(self, gripper: int) -> np.ndarray:
        """Where the arm of ``gripper`` stands on the table plane [m], shape (2,)."""
        prefix = f"{ARM_OF_GRIPPER[gripper]}/"
        mount = next(m for m in self.scene.robot.robot.mounts if m.prefix == prefix)
        return np.asarray(mount.position[:2], dtype=float)

    def _rotation(self, gripper: int) -> np.ndarray:
        """The fingertips' rotation of ``gripper`` (pointing down), shape (3, 3)."""
        if gripper not in self._rotations:
            self._rotations[gripper] = self._down(gripper, self.gripper_positions()[gripper])
        return self._rotations[gripper]

    def _down(self, gripper: int, point: np.ndarray, tilt: float = 0.0) -> np.ndarray:
        """Pointing down, the jaw closing across the line from the arm's base to ``point``
        (the wrist's natural pose there), the fingertips tilted ``tilt`` [rad] away from the
        base (a slide grasp, which reaches farther), shape (3, 3)."""
        down = grasp_rotation(self._base(gripper), np.asarray(point, dtype=float))
        outward = np.append(np.asarray(point, dtype=float)[:2] - self._base(gripper), 0.0)
        outward /= max(float(np.linalg.norm(outward)), 1e-9)
        approach = np.cos(tilt) * down[:, 2] + np.sin(tilt) * outward
        jaw = down[:, 0]
        return np.column_stack([jaw, np.cross(approach, jaw), approach])

    def gripper_positions(self) -> np.ndarray:
        return self.sim.gripper_positions[0][[self._index(0), self._index(1)]].copy()

    def held(self, gripper: int) -> np.ndarray:
        return np.nonzero(self.sim.attachments[0] == self._index(gripper))[0]

    def open(self, gripper: int) -> None:
        self.scene.open(ARM_OF_GRIPPER[gripper])

    # ------------------------------------------------------------------ motion
    def step(self, frames: int = 1) -> None:
        self.controller.step(int(frames))

    def teleport(self, gripper: int, position) -> None:
        raise RuntimeError("an arm cannot teleport its gripper; move it (ArmTowelCell.move)")

    def move(self, grippers: list[int], targets: np.ndarray, seconds: float) -> None:
        start = self.gripper_positions()[list(grippers)]
        targets = np.asarray(targets, dtype=float).reshape(len(grippers), 3)
        self.follow(minimum_jerk(start, targets, self.frames_for(seconds)), grippers)

    def follow(self, path: np.ndarray, grippers: list[int]) -> None:
        """Tracks fingertip waypoints [m], shape (frames, len(grippers), 3), with IK every
        frame, never lower than :data:`CLEARANCE` above the table; the fingertips keep their
        rotation, or, where no pose with it is found, only their position (the wrist turns;
        :attr:`ArmStats.turned`)."""
        controller, scene = self.controller, self.scene
        path = np.array(path, dtype=float)
        # Fingertips driven into the table would press the cloth under them through it (a
        # retreat lowers two grippers by their mean height above the stack: the lower one
        # reached the table in a trial of start set 0).
        floor = float(self.sim.table_heights[0]) + CLEARANCE
        path[..., 2] = np.maximum(path[..., 2], floor)
        for waypoint in path:
            targets = scene.q_target.copy()
            for gripper, point in zip(grippers, waypoint, strict=True):
                arm = ARM_OF_GRIPPER[gripper]
                joints = scene.robot.arm(arm).qpos
                solved, reached = controller.solve(arm, point[None], self._rotation(gripper))
                configuration = solved[0]
                if not reached[0]:
                    # The fingertips' position is what moves the cloth: let the wrist turn.
                    result = controller.trackers[arm].solve(
                        [PoseTarget(arm, point)], scene.q_target[0]
                    )
                    self.stats.turned += 1
                    if result.success:
                        configuration = result.configuration
                    else:
                        self.stats.ik_failures += 1
                targets[0, joints] = configuration[joints]
            scene.set_joint_targets(targets)
            controller.step(1)

    def park(self, gripper: int) -> None:
        """Opens the gripper, lifts it :data:`PARK_RISE` and takes its arm to rest."""
        self.open(gripper)
        arm = ARM_OF_GRIPPER[gripper]
        rest = self.scene.rest_configuration
        joints = self.scene.robot.arm(arm).qpos
        if np.allclose(self.scene.q_target[0, joints], rest[joints]):
            return
        rise = self.gripper_positions()[gripper] + [0.0, 0.0, PARK_RISE]
        self.move([gripper], rise[None], 0.4)
        goals = self.scene.q_target.copy()
        goals[0, joints] = rest[joints]
        if not self.controller.move_joints(arm, goals, PARK_SECONDS)[0]:
            self.stats.parks_failed += 1

    def grasp(
        self,
        gripper: int,
        point,
        approach=(0.0, 0.0, -1.0),
        depth: float = 0.05,
        layers: int | None = None,
    ) -> int:
        """A top-down grasp at ``point`` [m]: the arm moves to ``depth`` [m] above it, the
        fingertips pointing down (or tilted, :data:`GRASP_TILTS`, where it reaches no other
        way), descends (:data:`DESCENT_SECONDS`) to :data:`CLEARANCE` above it and closes
        there (on ``layers`` layers); the particles grasped (0 for a miss, or when the arm
        cannot get above the point).

        Raises:
            ValueError: ``approach`` is not straight down (the arms grasp only from above).
        """
        approach = np.asarray(approach, dtype=float) / np.linalg.norm(approach)
        if not np.allclose(approach, [0.0, 0.0, -1.0]):
            raise ValueError("the arms grasp only from above: approach must be (0, 0, -1)")
        point = np.asarray(point, dtype=float)
        arm = ARM_OF_GRIPPER[gripper]
        self.open(gripper)
        above = point + [0.0, 0.0, depth]
        for tilt in GRASP_TILTS:
            rotation = self._down(gripper, point, np.radians(tilt))
            if self.controller.move_to(arm, above[None], rotation, APPROACH_SECONDS)[0]:
                break
        else:
            self.stats.unreached += 1
            return 0
        self.stats.tilted += tilt > 0
        self._rotations[gripper] = rotation
        self.move([gripper], (point + [0.0, 0.0, CLEARANCE])[None], DESCENT_SECONDS)
        self.step(self.frames_for(0.1))  # the servo's overshoot dies out
        return int(self.scene.close(arm, layers=layers)[0])

    def _swapped(self, points: np.ndarray) -> bool:
        """Whether grippers 1 and 0 should take ``points`` (2, 2+) [m] the other way round:
        the farther of the two grasps is then nearer its arm's base."""
        points = np.asarray(points, dtype=float)[:, :2]
        bases = np.stack([self._base(1), self._base(0)])
        kept = np.linalg.norm(points - bases, axis=1).max()
        return bool(np.linalg.norm(points[::-1] - bases, axis=1).max() < kept)

    def reach_share(self, path: np.ndarray, grippers: tuple[int, int] = (1, 0)) -> float:
        """The share of the waypoints [m], shape (frames, 2, 3), that the arms reach, each
        point solved (position only) from the last, the first from the arms' pose now; the
        arms take the grasps as :meth:`grasp_pair` gives them out."""
        path = np.asarray(path, dtype=float)
        if self._swapped(path[0]):
            path = path[:, ::-1]
        reached = 0
        for k, gripper in enumerate(grippers):
            arm = ARM_OF_GRIPPER[gripper]
            configuration = self.scene.q_target[0].copy()
            for frame, point in enumerate(path[:, k]):
                solver = self.controller.solvers if frame == 0 else self.controller.trackers
                result = solver[arm].solve([PoseTarget(arm, point)], configuration)
                if result.success:
                    configuration = result.configuration
                    reached += 1
        return reached / (path.shape[0] * len(grippers))

    def grasp_pair(
        self,
        points: np.ndarray,
        inset: float,
        layers: int = 1,
        reaches: tuple[float, float] = (REGRASP_REACH, REGRASP_REACH),
    ) -> list[int]:
        """As :meth:`TowelCell.grasp_pair`, each arm taking the point that keeps the farther
        of the two grasps nearer its arm's base (gripper 1, the left arm, takes ``points[0]``
        unless that is farther); the counts in the order of ``points``."""
        points = np.asarray(points, dtype=float)
        if not self._swapped(points):
            return super().grasp_pair(points, inset, layers, reaches)
        counts = super().grasp_pair(points[::-1], inset, layers, reaches[::-1])
        return counts[::-1]
