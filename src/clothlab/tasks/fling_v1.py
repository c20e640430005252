"""Dynamic bimanual fling by two arms (seed ``000_d62a6d0bedc103ee.txt``): ``clothlab/Fling-v1``.

Two UR5 arms (:data:`clothlab.robots.models.ROBOTS` ``"fling_ur5"``) face each other across the
landing area on pedestals 0.55 m above the surface; their grippers hold a square cloth (side
and material drawn per episode) near two adjacent corners. The absolute frame of the two TCPs
(their midpoint) moves in the X-Z plane while the relative posture stays fixed, both arms
driven at once through the absolute/relative Jacobians
(:class:`clothlab.robots.bimanual.BimanualController`), within the UR5's joint speed and
acceleration limits. The grippers never go below ``release_height`` above the surface (the
pedestals and wrists must clear the cloth and the surface): the cloth has to be flung and let
go in the air, not laid down.

An episode is one decision:

1. start: the cloth hangs from grasp points 0-3 cm in from its corners, the grippers drift to
   a random slack (85-100 % of the grasped width) and tilt (up to 3 cm height difference), then
   a short random pre-swing (0.6 s) leaves it swinging;
2. *probing* (``probe_seconds``, as Fling-v0): a predefined sideways swing; the observation is
   the absolute frame's X, Z (16 values) and the two free corners (48 values) at 2.5 Hz;
   zeros with ``probing=False`` (the seed's Static-start);
3. *placement*: the action, 55 numbers ``[y0 (2), g (2), w (25 x 2), tau]`` in [-1, 1], is
   decoded by :data:`V1_ACTIONS` into a DMP (:data:`V1_DMP`, ``alpha_x = 6`` so that the
   forcing term has died out at ``tau`` and the trajectory ends at its goal); the grippers open
   at ``tau``, and the cloth settles until ``place_seconds + settle_seconds`` after the start of
   placement (the same length for every action).

Rewards are the seed's terms (``reward/area``, ``reward/height``, ``reward/corner_x``,
``reward/direction``; ``reward/action`` = minus the mean squared joint velocity [rad^2/s^2]
during placement) and ``coverage`` is the exact top-down area over the flat area
(:func:`clothlab.metrics.exact_coverage`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from clothlab.checks import require_positive
from clothlab.cloth import Material, MaterialRanges, square
from clothlab.dmp import DMPConfig, rollout_batch
from clothlab.metrics import exact_coverage
from clothlab.render import Camera, Renderer
from clothlab.sim import GripperSpec, SimConfig
from clothlab.tasks.base import StepResult, active_mask, check_actions
from clothlab.tasks.fling import OBS_SAMPLES, REGIMES, FlingRewardWeights
from clothlab.tasks.fling_action import (
    ACTION_DIM,
    NUM_BASIS,
    DMPActionMap,
    demonstrated_action,
    phase_compensated_scales,
)

#: The placement DMP: the phase decays to exp(-6) = 0.25 % at tau (Fling-v0's alpha_x = 1 left
#: 37 % of the forcing term active at the end, so its trajectory ended up to 0.5 m from its goal).
V1_DMP = DMPConfig(num_basis=NUM_BASIS, alpha_x=6.0)
#: Largest quasi-static push of one forcing-term weight on the trajectory [m].
WEIGHT_DISPLACEMENT = 1.2
#: Fling-v1's action ranges: start within 10 cm of the probing end pose; the end point ("goal")
#: x in [-0.3, 0.7] m, z in [0.3, 1.0] m; weights phase-compensated, each pushing the
#: trajectory by up to WEIGHT_DISPLACEMENT around its basis (the demonstrated fling needs up to
#: 0.94 of that); duration tau in [0.5, 2.5] s.
V1_ACTIONS = DMPActionMap(
    start_range=0.1,
    goal_x=(0.2, 0.5),
    goal_z=(0.65, 0.35),
    weight_range=V1_DMP.alpha * V1_DMP.spring * WEIGHT_DISPLACEMENT,
    duration=(1.5, 1.0),
    weight_scales=phase_compensated_scales(V1_DMP),
)
#: Fling-v1's hand-made fling of the absolute frame (x, z) [m] with segment durations [s]: from
#: the probing end pose up, forward, then down and back to the rear of the workspace at the
#: release height (the policies start from its DMP, :func:`demonstrated_action_v1`).
DEMONSTRATED_FLING_V1 = (((0.1, 0.9), (0.0, 1.0), (0.5, 1.0), (-0.3, 0.3)), (0.3, 0.35, 0.8))
#: Salt of the per-episode generator that draws the cloth and the start.
START_SEED_SALT = 13
#: Randomized material fields around the cotton-towel preset (documented ranges).
FLING_MATERIALS = MaterialRanges(
    areal_density=(0.15, 0.5),
    bending_stiffness=(5e-6, 2e-4),
    damping=None,
    friction=(0.3, 0.8),
    self_friction=None,
    normal_coefficient=(0.9, 1.3),
    lift_slope=(1.2, 1.9),
)


@dataclass(frozen=True)
class FlingV1Config:
    """Settings of ``clothlab/Fling-v1``.

    Attributes:
        length_range: Side of the square cloth [m], drawn per episode (the seed's range).
        fixed_length: Use this side in every episode (the seed's Single-length: 0.7).
        materials: Ranges of the material fields drawn per episode (``None``: the towel).
        probing: Run the probing motion and observe it (``False``: the seed's Static-start).
        resolution: Vertices per side of the cloth mesh.
        release_height: Lowest height of the absolute frame above the surface [m].
        hold_x: Absolute frame's x at the start (and origin of the x rewards) [m].
        hold_height: Absolute frame's height at the start [m].
        grasp_offset: Largest offset of a grasp point from its corner along each edge [m].
        slack_range: Gripper distance over the grasped width, drawn per episode [-].
        tilt: Largest height difference between the grippers [m].
        hang_settle_seconds: Time in which the grippers reach their slack and tilt [s].
        pre_swing_seconds: Duration of the random pre-swing [s].
        pre_swing_amplitude: Largest pre-swing amplitude in x [m].
        probe_seconds: Duration of the probing phase [s].
        probe_amplitude: Amplitude of the probing swing in x [m].
        place_seconds: Placement phase (at least the longest DMP) [s].
        settle_seconds: Settling after the placement phase [s].
        workspace_x: Reach of the absolute frame in x [m].
        max_height: Highest absolute frame [m].
        weights: Weights of the reward terms.
        divergence_penalty: Reward of an episode whose simulation diverged.
        image_size: Side of the top-down ``render()`` image [px] (not used for coverage).
        sim: Solver settings.
    """

    length_range: tuple[float, float] = (0.45, 0.7)
    fixed_length: float | None = None
    materials: MaterialRanges | None = FLING_MATERIALS
    probing: bool = True
    resolution: int = 15
    release_height: float = 0.3
    hold_x: float = 0.1
    hold_height: float = 0.9
    grasp_offset: float = 0.03
    slack_range: tuple[float, float] = (0.85, 1.0)
    tilt: float = 0.03
    hang_settle_seconds: float = 0.5
    pre_swing_seconds: float = 0.6
    pre_swing_amplitude: float = 0.06
    probe_seconds: float = 3.0
    probe_amplitude: float = 0.1
    place_seconds: float = 2.5
    settle_seconds: float = 1.5
    workspace_x: tuple[float, float] = (-0.3, 0.7)
    max_height: float = 1.0
    weights: FlingRewardWeights = field(default_factory=FlingRewardWeights)
    divergence_penalty: float = -1.0
    image_size: int = 64
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        low, high = self.length_range
        if not 0 < low <= high:
            raise ValueError(f"length_range must be 0 < low <= high [m], got {self.length_range}")
        if self.fixed_length is not None:
            require_positive("fixed_length", self.fixed_length)
        if self.resolution < 3:
            raise ValueError(f"resolution must be >= 3, got {self.resolution}")
        for name in ("release_height", "hold_height", "probe_seconds", "settle_seconds"):
            require_positive(name, getattr(self, name))
        if not self.release_height < self.hold_height <= self.max_height:
            raise ValueError(
                "need release_height < hold_height <= max_height [m], got "
                f"{self.release_height}, {self.hold_height}, {self.max_height}"
            )
        if self.place_seconds < V1_ACTIONS.bounds("duration")[1]:
            raise ValueError(
                f"place_seconds must cover the longest DMP ({V1_ACTIONS.bounds('duration')[1]} s)"
            )
        slack_low, slack_high = self.slack_range
        if not 0.5 <= slack_low <= slack_high <= 1.0:
            raise ValueError(f"slack_range must lie in [0.5, 1], got {self.slack_range}")
        if not 0.0 <= self.grasp_offset <= 0.1 or not 0.0 <= self.tilt <= 0.1:
            raise ValueError("grasp_offset and tilt must lie in [0, 0.1] m")


def demonstrated_action_v1(frame_dt: float = 1.0 / 60.0) -> np.ndarray:
    """The normalized action of :data:`DEMONSTRATED_FLING_V1`, shape (55,)."""
    return demonstrated_action(frame_dt, DEMONSTRATED_FLING_V1, V1_DMP, V1_ACTIONS)


def placement_path(
    weights: np.ndarray, start: np.ndarray, end: np.ndarray, duration: float, dt: float
) -> np.ndarray:
    """The placement trajectory of :data:`V1_DMP` that ends exactly at ``end``.

    The DMP is linear in its attractor ``g``: its position at ``duration`` is the position
    reached with ``g = end`` plus ``s (g - end)``, where ``s`` is the step response of the
    unforced system at ``duration``. So the attractor is shifted by ``(end - y(tau)) / s``
    (a few cm at most: the forcing term has died out to 0.25 %) and the trajectory is the
    superposition of the two rollouts, which ends at ``end`` to rounding.

    Args:
        weights: Forcing-term weights, shape (2, 25).
        start: Start (x, z) [m], shape (2,).
        end: Where the trajectory ends (x, z) [m], shape (2,).
        duration: tau [s].
        dt: Sample period [s].

    Returns:
        Positions at ``0, dt, ..., duration``, shape (T, 2).
    """
    batch_weights = np.stack([weights, np.zeros_like(weights)])
    starts = np.stack([start, np.zeros(2)])
    goals = np.stack([end, np.ones(2)])
    _, rollouts = rollout_batch(V1_DMP, batch_weights, starts, goals, duration, dt)
    path, unit = rollouts[:, 0], rollouts[:, 1]  # (T, 2) each; unit: response to g = 1
    shift = (np.asarray(end, float) - path[-1]) / unit[-1]
    return path + unit * shift


class FlingV1Task:
    """``num_envs`` two-arm flings on one batched arm-and-cloth scene (one decision each;
    the task contract of :mod:`clothlab.tasks.base`)."""

    name: ClassVar[str] = "fling-v1"
    Config: ClassVar[type] = FlingV1Config

    def __init__(self, config: FlingV1Config, num_envs: int) -> None:
        from clothlab.robots.bimanual import BimanualController
        from clothlab.robots.coupling import ArmClothScene

        self.config = config
        self.num_envs = int(num_envs)
        gripper = GripperSpec(radius=0.035, top_layer_only=False)
        self.scene = ArmClothScene(
            "fling_ur5",
            square(1.0, config.resolution),
            self.num_envs,
            sim_config=config.sim,
            gripper=gripper,
            arms="kinematic",
        )
        self.sim = self.scene.sim
        self.mesh = self.sim.mesh
        self.controller = BimanualController(self.scene.robot)
        corners = self.mesh.corner_indices  # (-,-), (+,-), (+,+), (-,+) in the rest plane
        self.held = np.array([corners[3], corners[2]])  # near the grasp points, edge v = +1/2
        self.free = np.array([corners[0], corners[1]])
        self.camera = Camera.top_down(resolution=config.image_size, extent=2.0, center=(0.5, 0.0))
        self.renderer = Renderer(self.camera, self.mesh)
        self.observation_space = spaces.Box(-10.0, 10.0, (16 + 48,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
        self.lengths = np.full(self.num_envs, float(np.mean(config.length_range)))
        self.coverage = np.zeros(self.num_envs)
        self._obs = np.zeros((self.num_envs, 64), np.float32)
        self._pose = np.zeros((self.num_envs, 2))  # absolute X-Z target now
        self._relative = np.zeros((self.num_envs, 3))
        self._rotations = np.tile(np.eye(3), (self.num_envs, 2, 1, 1))
        self._joint_velocity = np.zeros((self.num_envs, len(self.controller.qpos)))
        self._material = [self.sim.materials[0]] * self.num_envs

    # -------------------------------------------------------------------- episodes
    def _draw(self, seed: int) -> dict:
        config = self.config
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), START_SEED_SALT]))
        length = config.fixed_length or rng.uniform(*config.length_range)
        base = Material()
        material = base if config.materials is None else config.materials.sample(base, rng)
        return {
            "length": float(length),
            "material": material,
            "offsets": rng.uniform(0.0, config.grasp_offset, (2, 2)),  # (grasp, [along, down])
            "slack": rng.uniform(*config.slack_range),
            "tilt": rng.uniform(-config.tilt, config.tilt),
            "swing": rng.uniform(-config.pre_swing_amplitude, config.pre_swing_amplitude),
        }

    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        """Starts episodes: draws cloths and starts from the seeds, grasps, pre-swings, probes."""
        config = self.config
        ids = np.asarray(env_ids, dtype=np.int64)
        draws = [self._draw(s) for s in seeds]
        self.lengths[ids] = [d["length"] for d in draws]
        for env, draw in zip(ids, draws, strict=True):
            self._material[env] = draw["material"]
        self.sim.set_cloth(
            scales=self.lengths[ids], materials=[d["material"] for d in draws], env_ids=ids
        )
        self.scene.reset_arms(ids)
        rest = self.sim.rest_positions[ids]  # (n, P, 2) in [-L/2, L/2]^2
        half = 0.5 * self.lengths[ids]
        offsets = np.array([d["offsets"] for d in draws])  # (n, 2, 2)
        grasp_u = np.column_stack([-half + offsets[:, 0, 0], half - offsets[:, 1, 0]])
        grasp_v = half[:, None] - offsets[:, :, 1]  # (n, 2)
        hanging = np.empty(rest.shape[:2] + (3,))
        hanging[..., 0] = config.hold_x
        hanging[..., 1] = rest[..., 0] - grasp_u.mean(axis=1)[:, None]
        hanging[..., 2] = config.hold_height + rest[..., 1] - grasp_v.mean(axis=1)[:, None]
        tcp = np.empty((len(ids), 2, 3))
        tcp[..., 0] = config.hold_x
        tcp[..., 1] = grasp_u - grasp_u.mean(axis=1, keepdims=True)
        tcp[..., 2] = config.hold_height + grasp_v - grasp_v.mean(axis=1, keepdims=True)
        self._place_arms(ids, tcp)
        self.sim.reset(hanging, env_ids=ids)
        grippers = self.sim.gripper_positions
        grippers[ids] = self.scene.tcp_positions()[ids]
        self.sim.teleport_grippers(grippers)
        mask = np.zeros((self.num_envs, 2), bool)
        mask[ids] = True
        self.sim.close_grippers(mask)
        self._pose[ids] = [config.hold_x, config.hold_height]
        self._joint_velocity[ids] = 0.0
        # Slack and tilt, reached while the cloth settles; then the relative posture is fixed.
        frame_dt = self.sim.config.frame_dt
        frames = max(1, int(round(config.hang_settle_seconds / frame_dt)))
        start = self._relative[ids].copy()
        goal = start.copy()
        goal[:, 1] *= [d["slack"] for d in draws]
        goal[:, 2] = [d["tilt"] for d in draws]
        still = np.broadcast_to(self._pose[ids], (frames, len(ids), 2))
        ramp = np.linspace(0.0, 1.0, frames + 1)[1:, None, None]
        self._drive(ids, still, relative=start + ramp * (goal - start))
        swing_frames = int(round(config.pre_swing_seconds / frame_dt))
        t = np.arange(1, swing_frames + 1) * frame_dt
        path = np.broadcast_to(self._pose[ids], (swing_frames, len(ids), 2)).copy()
        amplitude = np.array([d["swing"] for d in draws])
        path[..., 0] += np.sin(2 * np.pi * t / config.pre_swing_seconds)[:, None] * amplitude
        self._drive(ids, path)
        self._obs[ids] = 0.0
        if config.probing:
            self._probe(ids)
        self.coverage[ids] = 0.0

    def _place_arms(self, ids: np.ndarray, tcp: np.ndarray) -> None:
        """Puts the arms of ``ids`` at rest with their TCPs at ``tcp`` (n, 2, 3) [m], tools
        pointing down as in the rest configuration (static resolved-rate IK from rest)."""
        model, controller = self.scene.robot.model, self.controller
        q = self.scene.q[ids].copy()
        for k, env in enumerate(ids):
            data = self.scene.datas[env]
            _, r1, _, r2 = controller.tcp_poses(data)
            self._rotations[env] = (r1, r2)
            self._relative[env] = tcp[k, 1] - tcp[k, 0]
            for _ in range(200):
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                velocity = controller.command(
                    data, tcp[k].mean(axis=0), np.zeros(3), (r1, r2), self._relative[env]
                )
                data.qpos[controller.qpos] += 0.05 * velocity
            mujoco.mj_kinematics(model, data)
            p1, _, p2, _ = controller.tcp_poses(data)
            error = max(np.linalg.norm(p1 - tcp[k, 0]), np.linalg.norm(p2 - tcp[k, 1]))
            if error > 1e-3:
                raise RuntimeError(f"the fling arms cannot reach the start pose ({error:.3f} m)")
            q[k] = data.qpos
        self.scene.set_configuration(q, ids)

    def _probe(self, ids: np.ndarray) -> None:
        config = self.config
        frame_dt = self.sim.config.frame_dt
        frames = int(round(config.probe_seconds / frame_dt))
        t = np.arange(1, frames + 1) * frame_dt
        swing = config.probe_amplitude * np.sin(2 * np.pi * t / (config.probe_seconds / 2))
        path = np.broadcast_to(self._pose[ids], (frames, len(ids), 2)).copy()
        path[..., 0] += swing[:, None]
        every = int(round(config.probe_seconds / OBS_SAMPLES / frame_dt))
        samples_pose, samples_corners = [], []
        frame = 0

        def record() -> None:
            nonlocal frame
            if frame % every == 0 and len(samples_pose) < OBS_SAMPLES:
                tcp = self.scene.tcp_positions()[ids]
                samples_pose.append(tcp.mean(axis=1)[:, [0, 2]])
                samples_corners.append(self.sim.positions[ids][:, self.free].reshape(len(ids), 6))
            frame += 1

        record()
        self._drive(ids, path, on_frame=record)
        pose = np.stack(samples_pose, axis=1).reshape(len(ids), -1)
        corners = np.stack(samples_corners, axis=1).reshape(len(ids), -1)
        self._obs[ids] = np.concatenate([pose, corners], axis=1).astype(np.float32)

    def _drive(
        self,
        ids: np.ndarray,
        path: np.ndarray,
        relative: np.ndarray | None = None,
        on_frame: Callable[[], None] | None = None,
        release_frames: np.ndarray | None = None,
    ) -> np.ndarray:
        """Moves the absolute frames of ``ids`` along ``path`` (F, n, 2) [m] (clamped to the
        workspace), the relative posture fixed (or following ``relative``, (F, n, 3)); opens
        the grippers of env k after ``release_frames[k]`` frames. Returns the mean squared
        joint velocity per env of ``ids`` [rad^2/s^2]."""
        config, controller = self.config, self.controller
        model = self.scene.robot.model
        frame_dt = self.sim.config.frame_dt
        lower = np.array([config.workspace_x[0], config.release_height])
        upper = np.array([config.workspace_x[1], config.max_height])
        path = np.clip(path, lower, upper)
        active = np.zeros(self.num_envs, bool)
        active[ids] = True
        squared = np.zeros(len(ids))
        limited = model.jnt_limited.astype(bool)
        low, high = model.jnt_range[:, 0], model.jnt_range[:, 1]
        limits_q = np.full((model.nq, 2), [-np.inf, np.inf])
        limits_q[model.jnt_qposadr[limited]] = np.column_stack([low[limited], high[limited]])
        for f, target in enumerate(path):
            if relative is not None:
                self._relative[ids] = relative[f]
            velocity = (target - self._pose[ids]) / frame_dt
            targets = self.scene.q.copy()
            for k, env in enumerate(ids):
                data = self.scene.datas[env]
                mujoco.mj_comPos(model, data)
                qd = controller.command(
                    data,
                    np.array([target[k, 0], 0.0, target[k, 1]]),
                    np.array([velocity[k, 0], 0.0, velocity[k, 1]]),
                    (self._rotations[env, 0], self._rotations[env, 1]),
                    self._relative[env],
                    self._joint_velocity[env],
                    frame_dt,
                    floor=config.release_height,
                )
                self._joint_velocity[env] = qd
                squared[k] += float(np.mean(qd**2))
                targets[env, controller.qpos] = self.scene.q[env, controller.qpos] + qd * frame_dt
            targets = np.clip(targets, limits_q[:, 0], limits_q[:, 1])
            self.scene.set_joint_targets(targets)
            self.scene.step(1, env_mask=active)
            self._pose[ids] = target
            if release_frames is not None:
                opening = np.zeros((self.num_envs, 2), bool)
                opening[ids[release_frames == f + 1]] = True
                if np.any(opening):
                    self.sim.open_grippers(opening)
            if on_frame is not None:
                on_frame()
        return squared / max(1, len(path))

    def step(
        self,
        actions: np.ndarray,
        active: np.ndarray | None = None,
        on_frame: Callable[[], None] | None = None,
    ) -> StepResult:
        """Runs the placement, release and settling of every active environment
        (``on_frame()`` is called after every simulated frame, e.g. to record a video)."""
        config = self.config
        actions = check_actions(
            actions, (self.num_envs, ACTION_DIM), "[y0 (2), g (2), w (50), tau] per environment"
        )
        active = active_mask(active, self.num_envs)
        ids = np.nonzero(active)[0]
        frame_dt = self.sim.config.frame_dt
        place = int(round(config.place_seconds / frame_dt))
        settle = int(round(config.settle_seconds / frame_dt))
        params = V1_ACTIONS.decode(actions[ids], self._pose[ids])
        path = np.empty((place + settle, len(ids), 2))
        release = np.empty(len(ids), dtype=np.int64)
        for k in range(len(ids)):  # each DMP has its own duration
            rollout = placement_path(
                params["weights"][k],
                params["start"][k],
                params["goal"][k],
                float(params["duration"][k]),
                frame_dt,
            )[1:]
            release[k] = len(rollout)
            path[: len(rollout), k] = rollout
            path[len(rollout) :, k] = rollout[-1]
        squared = np.zeros(len(ids))
        moving = self._drive(ids, path[:place], on_frame=on_frame, release_frames=release)
        squared += moving * place
        squared += self._drive(ids, path[place:], on_frame=on_frame) * settle
        speeds = np.zeros(self.num_envs)
        speeds[ids] = squared / (place + settle)
        return self._finish(active, speeds)

    def _finish(self, active: np.ndarray, speeds: np.ndarray) -> StepResult:
        config = self.config
        x = self.sim.positions
        corners = np.concatenate([x[:, self.held], x[:, self.free]], axis=1)  # (E, 4, 3)
        lengths = self.lengths
        pairs = [(i, j) for i in range(4) for j in range(i + 1, 4)]
        area = sum(np.linalg.norm(corners[:, i] - corners[:, j], axis=1) for i, j in pairs)
        r_area = area / ((4 + 2 * np.sqrt(2)) * lengths)
        height = np.maximum(x[..., 2] - self.sim.table_heights[:, None], 0.0).mean(axis=1)
        r_height = 1.0 / (1.0 + height)
        free_x = corners[:, 2:, 0].mean(axis=1) - config.hold_x
        held_x = corners[:, :2, 0].mean(axis=1) - config.hold_x
        r_corner_x = free_x / lengths
        r_direction = (free_x - held_x) / lengths
        r_action = np.where(active, -speeds, 0.0)
        w = config.weights
        total = w.area * r_area + w.height * r_height + w.corner_x * r_corner_x
        total = total + w.direction * r_direction + w.action * r_action
        cover = exact_coverage(x, self.mesh.triangles, self.sim.flat_areas)
        diverged = self.sim.diverged
        self.coverage = np.where(active, cover, self.coverage)
        reward = np.where(diverged, config.divergence_penalty, total)
        reward = np.where(active, reward, 0.0)
        info = {
            "reward/area": r_area,
            "reward/height": r_height,
            "reward/corner_x": r_corner_x,
            "reward/direction": r_direction,
            "reward/action": r_action,
            "coverage": self.coverage.copy(),
            "cloth_length": lengths.copy(),
            "diverged": diverged,
        }
        return StepResult(reward, active.copy(), np.zeros(self.num_envs, bool), info)

    def episode_info(self) -> dict[str, np.ndarray]:
        """Episode-level info of every environment (what a reset sets)."""
        return {"coverage": self.coverage.copy(), "cloth_length": self.lengths.copy()}

    def policy_context(self) -> None:
        """Fling policies need nothing besides the observation."""
        return None

    def frame_record(self) -> dict[str, np.ndarray]:
        """Both TCPs' positions [m], shape (E, 2, 3), recorded every frame."""
        return {"grippers": self.scene.tcp_positions()}

    def observation(self, env_ids: np.ndarray | None = None) -> np.ndarray:
        """The probing observation, shape (E, 64) (zeros without probing)."""
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        return np.clip(self._obs[ids], -10.0, 10.0)

    def render(self) -> np.ndarray:
        """Top-down RGB images of all environments, shape (E, H, W, 3)."""
        return self.renderer.render(self.sim.positions, scales=self.sim.scales).rgb


#: Fling-v1's training regimes (the seed's), as settings of :class:`FlingV1Config`.
V1_REGIMES: dict[str, dict] = dict(REGIMES)
