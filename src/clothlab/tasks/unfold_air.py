"""Unfolding in the air (seed ``000_d62a6d0bedc103ee.txt``): ``clothlab/UnfoldAir-v0``.

An episode is one decision, the competition's (``../shared/specs/icra2024-unfolding.md``):

1. reset: an item (:data:`~clothlab.tasks.unfold_air_config.ITEMS`, cycled by seed) is dropped
   crumpled on the table; gripper 0 (right) grasps its highest point seen by a top-down depth
   camera (5 cm below it, at least 1 cm above the table) and lifts it to the hang pose;
   gripper 1 (left) grasps the lowest point seen by a side depth camera (2.5 cm above it); the
   right gripper lets go and goes home, the left one takes the cloth to the hang pose and it
   swings out. The observation is then taken: the front camera's RGB-D image, its intrinsics
   and extrinsics, and the grippers' state.
2. step: the action is a 6-DoF grasp pose for the right gripper (``decode_grasp``: world
   position in a box around the hang pose, x-y-z Euler angles relative to the front camera's
   axes). The parallel jaws pinch what lies between them (``jaw_grasp``); then both grippers
   stretch the cloth toward the camera until the smoothed tension exceeds 2 N, they are 0.9 m
   apart or 15 s pass. The reward is ``coverage``: the front camera's cloth area
   (``sum z^2 / (f_x f_y)``) over the area of the same item held by two top corners and
   stretched the same way (``reference_areas``).

The grippers are the simulator's kinematic grippers. With ``plan_arms`` (default) the right
UR5 arm must reach the grasp first (:mod:`clothlab.tasks.unfold_air_arms`: IK near the
example configuration, RRT-Connect around the left arm, the table and the cloth); a grasp it
cannot reach is not tried. Failure modes reported in ``info["failure"]``: :data:`FAILURES`
(``missed``: the jaws closed on nothing; ``slipped``: the grasp slipped out in the stretch).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np
from gymnasium import spaces

from clothlab.render import Appearance, Renderer
from clothlab.sim import ClothSim, GripperSpec
from clothlab.tasks import unfold_air_config as C
from clothlab.tasks import unfold_air_procedure as P
from clothlab.tasks.base import StepResult, active_mask, check_actions
from clothlab.tasks.unfold_air_config import UnfoldAirConfig
from clothlab.tasks.unfold_air_reference import reference_areas

#: ``info["failure"]`` codes.
FAILURES = ("none", "missed", "slipped", "diverged", "unreachable", "collision", "no path")
#: ``FAILURES`` index of each planning outcome (``unfold_air_arms.PLAN_OUTCOMES``).
PLAN_FAILURE = {1: 4, 2: 5, 3: 6}
START_SEED_SALT = 14_000


class UnfoldAirTask:
    """``num_envs`` unfold-in-the-air trials on one batched simulator (one decision each)."""

    name: ClassVar[str] = "unfold-air"
    Config: ClassVar[type] = UnfoldAirConfig

    def __init__(self, config: UnfoldAirConfig, num_envs: int) -> None:
        self.config = config
        self.num_envs = int(num_envs)
        self.cloth = C.garment_cloth(config.garment)
        gripper = GripperSpec(radius=0.03, top_layer_only=False)
        self.sim = ClothSim(self.cloth, self.num_envs, config=config.sim, grippers=[gripper] * 2)
        self.mesh = self.sim.mesh
        self.items = config.items
        self.camera = C.front_camera(config.image_downscale)
        self.coverage_camera = C.front_camera()
        self.top_renderer = Renderer(C.top_camera(), self.mesh)
        self.side_renderer = Renderer(C.side_camera(320), self.mesh)
        self._coverage = Renderer(self.coverage_camera, self.mesh)
        h, w = self.camera.height, self.camera.width
        self.observation_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
                "depth": spaces.Box(0.0, C.MAX_DEPTH, (h, w), np.float32),
                "intrinsics": spaces.Box(-1e4, 1e4, (3, 3), np.float32),
                "extrinsics": spaces.Box(-10.0, 10.0, (4, 4), np.float32),
                "grippers": spaces.Box(-10.0, 10.0, (2, 3), np.float32),
                "held": spaces.Box(0.0, 1.0, (2,), np.float32),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (6,), np.float32)
        self.item_index = np.zeros(self.num_envs, dtype=np.int64)
        self.appearances = [Appearance()] * self.num_envs
        self.references = reference_areas(self.items, config.sim)
        self._info = {
            "item": np.zeros(self.num_envs, dtype=np.int64),
            "seen": np.zeros(self.num_envs, dtype=bool),
            "highest_found": np.zeros(self.num_envs, dtype=bool),
            "lowest_found": np.zeros(self.num_envs, dtype=bool),
        }
        self.planner = None
        if config.plan_arms:
            from clothlab.tasks.unfold_air_arms import ArmGraspPlanner

            self.planner = ArmGraspPlanner(self.sim.num_particles, config.pre_grasp)
        self.seeds = np.zeros(self.num_envs, dtype=np.int64)
        self.highest = np.zeros((self.num_envs, 3))
        self.lowest = np.zeros((self.num_envs, 3))
        #: Called after every frame simulated by :meth:`reset` (recording the scripted part).
        self.reset_on_frame: Callable[[], None] | None = None

    # -------------------------------------------------------------------- episodes
    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        """Starts trials: item by seed, crumpled drop, highest grasp, lowest grasp, swing-out."""
        config, sim = self.config, self.sim
        ids = np.asarray(env_ids, dtype=np.int64)
        rngs = [
            np.random.default_rng(np.random.SeedSequence([int(s), START_SEED_SALT])) for s in seeds
        ]
        items = np.array([int(s) % len(self.items) for s in seeds], dtype=np.int64)
        self.item_index[ids] = items
        self.seeds[ids] = seeds
        self._info["item"][ids] = [self._global_item(i) for i in items]
        self._info["seen"][ids] = [self.items[i].seen for i in items]
        for e, rng in zip(ids, rngs, strict=True):
            self.appearances[e] = (
                Appearance.random(rng) if config.randomize_appearance else Appearance()
            )
        sim.set_cloth(
            scales=[self.items[i].scale for i in items],
            materials=[C.item_material(self.items[i]) for i in items],
            env_ids=ids,
        )
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[ids] = True
        yaw = np.zeros(self.num_envs)
        center = np.zeros((self.num_envs, 2))
        yaw[ids] = [rng.uniform(-np.pi, np.pi) for rng in rngs]
        center[ids] = [rng.uniform(-0.1, 0.1, 2) for rng in rngs]
        sim.reset(sim.flat_positions(yaw=yaw, center=center)[ids], env_ids=ids)
        self._crumple(mask, ids, rngs)
        self._grasp_highest(mask)
        self._grasp_lowest(mask)

    def _global_item(self, local: int) -> int:
        return C.ITEMS.index(self.items[local])

    def _crumple(self, mask: np.ndarray, ids: np.ndarray, rngs) -> None:
        config, sim = self.config, self.sim
        x = sim.positions
        picks = np.array([rng.integers(sim.num_particles) for rng in rngs])
        start = sim.gripper_positions[:, 0]
        start[ids] = x[ids, picks]
        P.teleport(sim, 0, start, mask)
        P.close_at(sim, 0, mask)
        extent = sim.scales * np.ptp(self.mesh.rest_positions, axis=0).max()
        lift = start.copy()
        lift[ids, 2] = extent[ids] * np.array([rng.uniform(*config.crumple_height) for rng in rngs])
        P.move(sim, lift[:, None], [0], 0.8, mask, self.reset_on_frame)
        drift = lift.copy()
        drift[ids, :2] += np.array([rng.uniform(-0.15, 0.15, 2) for rng in rngs])
        P.move(sim, drift[:, None], [0], 0.4, mask, self.reset_on_frame)
        P.open_gripper(sim, 0, mask)
        P.settle(sim, config.settle_seconds + 0.6, mask, self.reset_on_frame)

    def _grasp_highest(self, mask: np.ndarray) -> None:
        config, sim = self.config, self.sim
        points, found = P.extreme_point(
            self.top_renderer, sim.positions, C.HIGHEST_BOX, highest=True
        )
        self.highest[mask] = points[mask]
        self._info["highest_found"][mask] = found[mask]
        grasp = points.copy()
        grasp[:, 2] = np.maximum(points[:, 2] - C.HIGHEST_GRASP_DEPTH, C.MIN_GRASP_HEIGHT)
        above = grasp + np.array([0.0, 0.0, 0.1])  # pre-grasp 10 cm back along the approach
        P.teleport(sim, 0, above, mask)
        P.move(sim, grasp[:, None], [0], 0.4, mask, self.reset_on_frame)
        P.close_at(sim, 0, mask)
        hang = np.broadcast_to(np.asarray(C.HANG_POSE), (self.num_envs, 1, 3))
        P.move(sim, hang, [0], config.move_seconds, mask, self.reset_on_frame)
        P.settle(sim, config.settle_seconds, mask, self.reset_on_frame)

    def _grasp_lowest(self, mask: np.ndarray) -> None:
        config, sim = self.config, self.sim
        points, found = P.extreme_point(
            self.side_renderer, sim.positions, C.LOWEST_BOX, highest=False
        )
        self.lowest[mask] = points[mask]
        self._info["lowest_found"][mask] = found[mask]
        # Horizontal approach along +x: the fingers sweep the cloth under the TCP.
        grasp = points + np.array([C.LOWEST_GRASP_REACH, 0.0, C.LOWEST_GRASP_RISE])
        P.capsule_grasp(sim, 1, grasp, np.array([1.0, 0.0, 0.0]), 0.1, 0.03, mask)
        P.open_gripper(sim, 0, mask)
        P.teleport(sim, 0, np.broadcast_to(P.HOME, (self.num_envs, 3)), mask)
        hang = np.broadcast_to(np.asarray(C.HANG_POSE), (self.num_envs, 1, 3))
        P.move(sim, hang, [1], config.move_seconds, mask, self.reset_on_frame)
        P.settle(sim, config.swing_seconds, mask, self.reset_on_frame)

    def step(
        self,
        actions: np.ndarray,
        active: np.ndarray | None = None,
        on_frame: Callable[[], None] | None = None,
    ) -> StepResult:
        """Grasps at the decoded poses, stretches, and measures coverage (one decision)."""
        config, sim = self.config, self.sim
        actions = check_actions(actions, (self.num_envs, 6), "[x, y, z, roll, pitch, yaw]")
        mask = active_mask(active, self.num_envs)
        tcp, rotation = C.decode_grasp(actions)
        plan = self.plan(tcp, rotation, mask)
        pinched, stretch = P.grasp_and_stretch(
            sim,
            tcp,
            rotation,
            mask,
            config.move_seconds,
            config.settle_seconds,
            on_frame,
            grasping=plan == 0,
        )
        both = pinched.any(axis=1) & mask & ~stretch["slipped"]
        coverage = self.coverage()
        diverged = sim.diverged
        coverage = np.where(diverged, 0.0, coverage)
        failure = np.where(both, 0, np.where(stretch["slipped"], 2, 1))
        for outcome, code in PLAN_FAILURE.items():
            failure = np.where(plan == outcome, code, failure)
        failure = np.where(diverged, 3, failure)
        reward = np.where(mask, coverage, 0.0)
        info = {
            "reward/coverage": reward.copy(),
            "coverage": coverage,
            "grasp_success": both & ~diverged,
            "failure": failure,
            "pinched": pinched.sum(axis=1),
            "plan": plan,
            "diverged": diverged,
            "item": self._info["item"].copy(),
            "seen": self._info["seen"].copy(),
            **stretch,
        }
        return StepResult(reward, mask.copy(), np.zeros(self.num_envs, bool), info)

    def plan(self, tcp: np.ndarray, rotation: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Plans the right arm to each grasp (``plan_arms``); outcome per environment, index
        into ``unfold_air_arms.PLAN_OUTCOMES`` (0 everywhere without planning)."""
        outcome = np.zeros(self.num_envs, dtype=np.int64)
        if self.planner is None:
            return outcome
        x, grippers = self.sim.positions, self.sim.gripper_positions
        for e in np.flatnonzero(mask & ~self.sim.diverged):
            result = self.planner.plan(
                grippers[e, 1], tcp[e], rotation[e], x[e], seed=int(self.seeds[e])
            )
            outcome[e] = result.outcome
        return outcome

    def coverage(self) -> np.ndarray:
        """The competition's coverage of every environment now, shape (num_envs,)."""
        out = self._coverage.render(self.sim.positions)
        area = P.hanging_area(self.coverage_camera, out.depth, out.mask)
        return area / self.references[self.item_index]

    # -------------------------------------------------------------------- observations
    def observation(self, env_ids: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Front RGB-D, camera matrices and the grippers' state of ``env_ids`` (default all)."""
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        renderer = Renderer(self.camera, self.mesh, [self.appearances[e] for e in ids])
        out = renderer.render(self.sim.positions[ids], scales=self.sim.scales[ids])
        extrinsics = np.eye(4)
        extrinsics[:3, :3] = self.camera.rotation_matrix
        extrinsics[:3, 3] = self.camera.position
        n = len(ids)
        depth = np.where(out.depth <= C.MAX_DEPTH, out.depth, 0.0)  # out of range: no reading
        return {
            "rgb": out.rgb,
            "depth": depth.astype(np.float32),
            "intrinsics": np.repeat(self.camera.intrinsics[None], n, 0).astype(np.float32),
            "extrinsics": np.repeat(extrinsics[None], n, 0).astype(np.float32),
            "grippers": self.sim.gripper_positions[ids].astype(np.float32),
            "held": (self.sim.grasped_counts[ids] > 0).astype(np.float32),
        }

    def episode_info(self) -> dict[str, np.ndarray]:
        """Item index (into ``ITEMS``), split and whether the scripted grasps saw cloth."""
        return {key: value.copy() for key, value in self._info.items()}

    def render(self) -> np.ndarray:
        """Front camera RGB of all environments, shape (num_envs, H, W, 3)."""
        return self.observation()["rgb"]

    def policy_context(self) -> UnfoldAirTask:
        """Scripted policies (the oracle) may simulate candidate grasps on the task."""
        return self

    def frame_record(self) -> dict[str, np.ndarray]:
        """The grippers' positions after every frame [m], shape (num_envs, 2, 3)."""
        return {"grippers": self.sim.gripper_positions}
