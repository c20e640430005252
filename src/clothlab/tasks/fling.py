"""Dynamic bimanual fling onto the table (seed ``000_d62a6d0bedc103ee.txt``, "Dynamically
spreading a cloth flat on the table").

Two grippers facing each other hold the two corners of one edge of a square cloth (side drawn
from ``length_range`` each episode), which hangs below them. An episode is one decision:

1. *probing* (``probe_seconds``): a predefined absolute motion (a sideways swing in x); the
   observation samples, at ``observation_rate``, the absolute frame's X and Z (16 values for
   8 samples) and the 3-D positions of the two free corners (48 values): 64 values. With
   ``probing=False`` (the seed's Static-start) there is no motion and the observation is zero.
2. *placement* (``place_seconds``): the action, 55 normalized numbers
   ``[y0 (2), g (2), w (25 x 2), tau]``, is decoded into DMP parameters (``decode_action``),
   integrated every frame into the absolute X-Z target; the relative posture stays fixed.
   Targets are rate-limited to ``max_speed`` and clamped to the workspace (documented
   clipping: actions outside [-1, 1] are clipped too; NaN raises).
3. the grippers open and the cloth settles (``settle_seconds``).

The reward terms of the seed are computed at the end and logged in ``info`` (``reward/area``,
``reward/height``, ``reward/corner_x``, ``reward/direction``, ``reward/action``), with the
final ``coverage``; a diverged simulation ends with ``diverged`` and ``divergence_penalty``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from gymnasium import spaces

from clothlab.checks import require_positive
from clothlab.cloth import build_mesh, square
from clothlab.dmp import DMPConfig, rollout_batch
from clothlab.metrics import coverage
from clothlab.primitives import follow
from clothlab.primitives.bimanual import from_absolute_relative
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim, GripperSpec, SimConfig
from clothlab.tasks.base import StepResult, active_mask, check_actions
from clothlab.tasks.fling_action import (
    ACTION_DIM,
    NUM_BASIS,
    decode_action,
)

OBS_SAMPLES = 8
#: Salt of the per-episode random generator that draws the cloth size from the seed.
LENGTH_SEED_SALT = 11


@dataclass(frozen=True)
class FlingRewardWeights:
    """Weights of the named reward terms in the total reward r_T (seed 000).

    Attributes:
        area: Weight of r_area (corner distances over their flat value).
        height: Weight of r_height (1 / (1 + mean height [m])).
        corner_x: Weight of r_corner-x (free corners' x over the side length).
        direction: Weight of r_direction (free minus held corners' x over the side length).
        action: Weight of the action penalty (minus the mean squared gripper speed [m^2/s^2]).
    """

    area: float = 1.0
    height: float = 1.0
    corner_x: float = 1.0
    direction: float = 1.0
    action: float = 0.01


#: The seed's training regimes as settings of :class:`FlingConfig`.
REGIMES: dict[str, dict] = {
    "full": {},
    "static-start": {"probing": False},
    "single-length": {"fixed_length": 0.7},
}


@dataclass(frozen=True)
class FlingConfig:
    """Settings of ``clothlab/Fling-v0``.

    Attributes:
        length_range: Side of the square cloth [m], drawn uniformly per episode.
        fixed_length: Use this side in every episode (the seed's Single-length: 0.7).
        probing: Run the probing motion and observe it (``False``: the seed's Static-start).
        resolution: Vertices per side of the cloth mesh.
        hold_height: Height of the held edge at the start [m].
        hang_settle_seconds: Time the hanging cloth settles before probing [s].
        probe_seconds: Duration of the probing phase [s].
        probe_amplitude: Amplitude of the probing swing in x [m].
        place_seconds: Duration of the placement phase [s].
        settle_seconds: Time after release before the rewards are measured [s].
        max_speed: Largest gripper speed [m/s]; faster targets are rate-limited.
        workspace_x: Reach of the absolute frame in x [m].
        workspace_z: Reach of the absolute frame in z [m].
        weights: Weights of the reward terms in the total reward r_T.
        divergence_penalty: Reward of an episode whose simulation diverged.
        image_size: Side of the top-down coverage image [px].
        sim: Solver settings.
    """

    length_range: tuple[float, float] = (0.45, 0.7)
    fixed_length: float | None = None
    probing: bool = True
    resolution: int = 15
    hold_height: float = 0.85
    hang_settle_seconds: float = 0.5
    probe_seconds: float = 3.0
    probe_amplitude: float = 0.1
    place_seconds: float = 3.0
    settle_seconds: float = 1.5
    max_speed: float = 3.0
    workspace_x: tuple[float, float] = (-0.3, 1.0)
    workspace_z: tuple[float, float] = (0.03, 1.2)
    weights: FlingRewardWeights = field(default_factory=FlingRewardWeights)
    divergence_penalty: float = -1.0
    image_size: int = 64
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        low, high = self.length_range
        if not 0 < low <= high:
            raise ValueError(f"length_range must be 0 < low <= high, got {self.length_range}")
        if self.fixed_length is not None:
            require_positive("fixed_length", self.fixed_length)
        if self.resolution < 3:
            raise ValueError(f"resolution must be >= 3, got {self.resolution}")
        for name in ("hold_height", "hang_settle_seconds", "probe_seconds", "place_seconds"):
            require_positive(name, getattr(self, name))
        require_positive("max_speed", self.max_speed)
        if not isinstance(self.weights, FlingRewardWeights):
            raise ValueError(
                f"weights must be a FlingRewardWeights (area, height, corner_x, direction, "
                f"action), got {self.weights!r}"
            )


def fling_result(task, origin_x: float, r_action: np.ndarray, active: np.ndarray) -> StepResult:
    """The seed's reward terms at the end of a fling (Fling-v0 and Fling-v1).

    Args:
        task: The fling task (``config.weights``, ``config.divergence_penalty``, ``sim``,
            ``held`` and ``free`` corner indices, ``lengths``, ``coverage`` already updated).
        origin_x: ``x_origin`` of r_corner-x and r_direction [m].
        r_action: The action term per environment (0 where inactive), shape (E,).
        active: Environments that acted, shape (E,).
    """
    config, x, lengths = task.config, task.sim.positions, task.lengths
    corners = np.concatenate([x[:, task.held], x[:, task.free]], axis=1)  # (E, 4, 3)
    pairs = [(i, j) for i in range(4) for j in range(i + 1, 4)]
    area = sum(np.linalg.norm(corners[:, i] - corners[:, j], axis=1) for i, j in pairs)
    r_area = area / ((4 + 2 * np.sqrt(2)) * lengths)
    height = np.maximum(x[..., 2] - task.sim.table_heights[:, None], 0.0).mean(axis=1)
    r_height = 1.0 / (1.0 + height)
    free_x = corners[:, 2:, 0].mean(axis=1) - origin_x
    held_x = corners[:, :2, 0].mean(axis=1) - origin_x
    r_corner_x = free_x / lengths
    r_direction = (free_x - held_x) / lengths
    w = config.weights
    total = w.area * r_area + w.height * r_height + w.corner_x * r_corner_x
    total = total + w.direction * r_direction
    total = total + w.action * r_action
    diverged = task.sim.diverged
    reward = np.where(diverged, config.divergence_penalty, total)
    reward = np.where(active, reward, 0.0)
    info = {
        "reward/area": r_area,
        "reward/height": r_height,
        "reward/corner_x": r_corner_x,
        "reward/direction": r_direction,
        "reward/action": r_action,
        "coverage": task.coverage.copy(),
        "cloth_length": lengths.copy(),
        "diverged": diverged,
    }
    return StepResult(reward, active.copy(), np.zeros(len(active), bool), info)


class FlingTask:
    """``num_envs`` fling episodes on one batched simulator (one decision each; the task
    contract of :mod:`clothlab.tasks.base`)."""

    name: ClassVar[str] = "fling"
    Config: ClassVar[type] = FlingConfig

    def __init__(self, config: FlingConfig, num_envs: int) -> None:
        self.config = config
        self.num_envs = int(num_envs)
        self.mesh = build_mesh(square(1.0, config.resolution))
        corners = self.mesh.corner_indices  # (-,-), (+,-), (+,+), (-,+) in the rest plane
        self.held = np.array([corners[3], corners[2]])  # the edge v = +1/2
        self.free = np.array([corners[0], corners[1]])
        self.sim = ClothSim(
            self.mesh,
            self.num_envs,
            config=config.sim,
            grippers=[GripperSpec(radius=0.02, top_layer_only=False)] * 2,
        )
        self.camera = Camera.top_down(resolution=config.image_size, extent=2.0, center=(0.45, 0.0))
        self.renderer = Renderer(self.camera, self.mesh)
        self.dmp = DMPConfig(num_basis=NUM_BASIS)
        self.observation_space = spaces.Box(-10.0, 10.0, (16 + 48,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
        self.lengths = np.full(self.num_envs, float(np.mean(config.length_range)))
        self.coverage = np.zeros(self.num_envs)
        self._obs = np.zeros((self.num_envs, 64), np.float32)
        self._pose = np.zeros((self.num_envs, 2))  # absolute X-Z
        self._last_info: dict[str, np.ndarray] = {}

    # -------------------------------------------------------------------- episodes
    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        """Starts episodes: draws the cloth sizes from the seeds, hangs the cloths, probes."""
        config = self.config
        ids = np.asarray(env_ids, dtype=np.int64)
        for env, seed in zip(ids, seeds, strict=True):
            rng = np.random.default_rng(np.random.SeedSequence([int(seed), LENGTH_SEED_SALT]))
            self.lengths[env] = config.fixed_length or rng.uniform(*config.length_range)
        self.sim.set_scales(self.lengths[ids], env_ids=ids)
        rest = self.sim.rest_positions[ids]  # (n, P, 2), scaled
        hanging = np.empty(rest.shape[:2] + (3,))
        hanging[..., 0] = 0.0
        hanging[..., 1] = rest[..., 0]
        hanging[..., 2] = config.hold_height - (0.5 * self.lengths[ids, None] - rest[..., 1])
        self.sim.reset(hanging, env_ids=ids)
        self._pose[ids] = [0.0, config.hold_height]
        grippers = self.sim.gripper_positions
        grippers[ids] = hanging[:, self.held]
        self.sim.teleport_grippers(grippers)
        mask = np.zeros((self.num_envs, 2), bool)
        mask[ids] = True
        self.sim.close_grippers(mask)
        settle = int(round(config.hang_settle_seconds / self.sim.config.frame_dt))
        self._follow(np.zeros((settle, len(ids), 2)) + self._pose[ids], ids)
        self._obs[ids] = 0.0
        if config.probing:
            self._probe(ids)
        self.coverage[ids] = 0.0

    def _probe(self, ids: np.ndarray) -> None:
        config = self.config
        frame_dt = self.sim.config.frame_dt
        frames = int(round(config.probe_seconds / frame_dt))
        t = np.arange(1, frames + 1) * frame_dt
        swing = config.probe_amplitude * np.sin(2 * np.pi * t / (config.probe_seconds / 2))
        path = np.zeros((frames, len(ids), 2))
        path[..., 0] = swing[:, None]
        path[..., 1] = config.hold_height
        every = int(round(config.probe_seconds / OBS_SAMPLES / frame_dt))
        poses, _ = self._rate_limited(path, ids)  # (frames, n, 2)
        samples_pose, samples_corners = [], []
        frame = 0

        def record() -> None:
            nonlocal frame
            if frame % every == 0 and len(samples_pose) < OBS_SAMPLES:
                pose = self._pose[ids] if frame == 0 else poses[frame - 1]
                samples_pose.append(pose.copy())
                samples_corners.append(self.sim.positions[ids][:, self.free].reshape(len(ids), 6))
            frame += 1

        record()
        self._follow(path, ids, on_frame=record)
        pose = np.stack(samples_pose, axis=1).reshape(len(ids), -1)
        corners = np.stack(samples_corners, axis=1).reshape(len(ids), -1)
        self._obs[ids] = np.concatenate([pose, corners], axis=1).astype(np.float32)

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
        frames = int(round(config.place_seconds / frame_dt))
        params = decode_action(actions[ids], self._pose[ids])
        path = np.empty((frames, len(ids), 2))
        for k in range(len(ids)):  # each DMP has its own duration
            duration = float(params["duration"][k])
            _, rollout = rollout_batch(
                self.dmp,
                params["weights"][k : k + 1],
                params["start"][k : k + 1],
                params["goal"][k : k + 1],
                duration,
                frame_dt,
            )
            rollout = rollout[1:, 0]
            count = min(len(rollout), frames)
            path[:count, k] = rollout[:count]
            path[count:, k] = rollout[count - 1]
        speeds = self._follow(path, ids, on_frame=on_frame)
        self.sim.open_grippers()
        settle = int(round(config.settle_seconds / frame_dt))
        if on_frame is None:
            self.sim.step(settle, env_mask=active)
        for _ in range(settle if on_frame is not None else 0):
            self.sim.step(1, env_mask=active)
            on_frame()
        return self._finish(active, speeds)

    def _rate_limited(self, path: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The absolute X-Z poses that ``ids`` reach following ``path`` (F, n, 2) from their
        current pose, clamped to the workspace and rate-limited to ``max_speed``, shape
        (F, n, 2), and the mean squared speed per environment [m^2/s^2], shape (n,)."""
        config = self.config
        frame_dt = self.sim.config.frame_dt
        step = config.max_speed * frame_dt
        pose = self._pose[ids].copy()
        poses = np.empty((len(path), len(ids), 2))
        squared = np.zeros(len(ids))
        for f, target in enumerate(path):
            target = np.column_stack(
                [
                    np.clip(target[:, 0], *config.workspace_x),
                    np.clip(target[:, 1], *config.workspace_z),
                ]
            )
            delta = target - pose
            norm = np.linalg.norm(delta, axis=1, keepdims=True)
            delta = np.where(norm > step, delta * step / np.maximum(norm, 1e-12), delta)
            pose += delta
            poses[f] = pose
            squared += np.sum(delta**2, axis=1) / frame_dt**2
        return poses, squared / max(1, len(path))

    def _follow(self, path, ids, on_frame=None) -> np.ndarray:
        """Moves the absolute frames of ``ids`` along ``path`` (F, n, 2), rate-limited and
        clamped, the relative posture fixed (the held edge one side length wide); returns the
        mean squared gripper speed per env of ``ids`` [m^2/s^2]."""
        poses, speeds = self._rate_limited(path, ids)
        relative = np.zeros((len(ids), 3))
        relative[:, 1] = self.lengths[ids]
        targets = np.zeros((len(path), self.num_envs, 2, 3))
        for f, pose in enumerate(poses):
            absolute = np.column_stack([pose[:, 0], np.zeros(len(ids)), pose[:, 1]])
            left, right, _, _ = from_absolute_relative(absolute, relative)
            targets[f, ids, 0], targets[f, ids, 1] = left, right
        moving = np.zeros(self.num_envs, bool)
        moving[ids] = True
        follow(self.sim, targets, [0, 1], active=moving, on_frame=on_frame)
        if len(path):
            self._pose[ids] = poses[-1]
        return speeds

    def _finish(self, active: np.ndarray, speeds: np.ndarray) -> StepResult:
        r_action = np.zeros(self.num_envs)
        r_action[active] = -speeds
        x = self.sim.positions
        images = self.renderer.render(x, self.sim.table_heights, scales=self.sim.scales)
        cover = coverage(images.mask, self.sim.flat_areas, camera=self.camera)
        self.coverage = np.where(active, cover, self.coverage)
        return fling_result(self, 0.0, r_action, active)

    def episode_info(self) -> dict[str, np.ndarray]:
        """Episode-level info of every environment (what a reset sets)."""
        return {"coverage": self.coverage.copy(), "cloth_length": self.lengths.copy()}

    def policy_context(self) -> None:
        """Fling policies need nothing besides the observation."""
        return None

    def frame_record(self) -> dict[str, np.ndarray]:
        """Both grippers' positions [m], shape (E, 2, 3), recorded every frame."""
        return {"grippers": self.sim.gripper_positions[:, :2]}

    def observation(self, env_ids: np.ndarray | None = None) -> np.ndarray:
        """The probing observation, shape (E, 64) (zeros without probing)."""
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        return np.clip(self._obs[ids], -10.0, 10.0)

    def render(self) -> np.ndarray:
        """Top-down RGB images of all environments, shape (E, H, W, 3)."""
        return self.renderer.render(self.sim.positions, scales=self.sim.scales).rgb
