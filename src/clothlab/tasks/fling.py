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

from dataclasses import dataclass, field

import numpy as np
from gymnasium import spaces

from clothlab.checks import require_positive
from clothlab.cloth import build_mesh, square
from clothlab.dmp import DMPConfig, rollout_batch
from clothlab.metrics import coverage
from clothlab.primitives.bimanual import from_absolute_relative
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim, GripperSpec, SimConfig

NUM_BASIS = 25
ACTION_DIM = 2 + 2 + 2 * NUM_BASIS + 1  # 55
OBS_SAMPLES = 8


@dataclass(frozen=True)
class FlingConfig:
    """Settings of ``clothlab/Fling-v0``.

    Attributes:
        length_range: Side of the square cloth [m], drawn uniformly per episode.
        fixed_length: Use this side in every episode (the seed's Single-length: 0.7).
        probing: Run the probing motion and observe it (``False``: the seed's Static-start).
        resolution: Vertices per side of the cloth mesh.
        hold_height: Height of the held edge at the start [m].
        probe_seconds: Duration of the probing phase [s].
        probe_amplitude: Amplitude of the probing swing in x [m].
        place_seconds: Duration of the placement phase [s].
        settle_seconds: Time after release before the rewards are measured [s].
        max_speed: Largest gripper speed [m/s]; faster targets are rate-limited.
        workspace_x: Reach of the absolute frame in x [m].
        workspace_z: Reach of the absolute frame in z [m].
        weights: Weights of r_area, r_height, r_corner_x, r_direction and the action penalty
            in the total reward r_T.
        divergence_penalty: Reward of an episode whose simulation diverged.
        image_size: Side of the top-down coverage image [px].
        sim: Solver settings.
    """

    length_range: tuple[float, float] = (0.45, 0.7)
    fixed_length: float | None = None
    probing: bool = True
    resolution: int = 15
    hold_height: float = 0.85
    probe_seconds: float = 3.0
    probe_amplitude: float = 0.1
    place_seconds: float = 3.0
    settle_seconds: float = 1.5
    max_speed: float = 3.0
    workspace_x: tuple[float, float] = (-0.3, 1.0)
    workspace_z: tuple[float, float] = (0.03, 1.2)
    weights: tuple[float, float, float, float, float] = (1.0, 1.0, 1.0, 1.0, 0.01)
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
        for name in ("hold_height", "probe_seconds", "place_seconds", "max_speed"):
            require_positive(name, getattr(self, name))
        if len(self.weights) != 5:
            raise ValueError(
                "weights must hold 5 numbers (area, height, corner_x, direction, action)"
            )


def decode_action(action: np.ndarray, probe_end: np.ndarray) -> dict[str, np.ndarray]:
    """DMP parameters of normalized actions.

    Args:
        action: Normalized actions in [-1, 1], shape (E, 55).
        probe_end: Absolute X-Z pose at the end of probing [m], shape (E, 2).

    Returns:
        ``start`` (E, 2): within 10 cm of ``probe_end``; ``goal`` (E, 2): x in [0, 0.9] m,
        z in [0.05, 0.65] m; ``weights`` (E, 2, 25): forcing-term weights in [-300, 300];
        ``duration`` (E,): in [1, 3] s.
    """
    action = np.asarray(action, dtype=float)
    return {
        "start": probe_end + 0.1 * action[:, 0:2],
        "goal": np.column_stack([0.45 + 0.45 * action[:, 2], 0.35 + 0.3 * action[:, 3]]),
        "weights": 300.0 * action[:, 4:54].reshape(-1, 2, NUM_BASIS),
        "duration": 2.0 + action[:, 54],
    }


def encode_action(
    start_offset: np.ndarray, goal: np.ndarray, weights: np.ndarray, duration: float
) -> np.ndarray:
    """The normalized action of DMP parameters (inverse of :func:`decode_action`).

    Args:
        start_offset: DMP start relative to the probing end pose [m], shape (2,).
        goal: DMP goal (x, z) [m], shape (2,).
        weights: Forcing-term weights, shape (2, 25).
        duration: DMP duration [s].

    Returns:
        The action, shape (55,); values beyond [-1, 1] mean the parameters are out of range.
    """
    return np.concatenate(
        [
            np.asarray(start_offset, float) / 0.1,
            [(goal[0] - 0.45) / 0.45, (goal[1] - 0.35) / 0.3],
            np.asarray(weights, float).reshape(-1) / 300.0,
            [duration - 2.0],
        ]
    )


#: A hand-made fling of the absolute frame (x, z) [m] with segment durations [s]: up, forward,
#: then down and back so the cloth lays itself out beyond the held edge.
DEMONSTRATED_FLING = (((0.0, 0.85), (0.0, 1.1), (0.4, 1.1), (0.0, 0.05)), (0.5, 0.4, 0.7))


def demonstrated_action(frame_dt: float = 1.0 / 60.0) -> np.ndarray:
    """The normalized action of :data:`DEMONSTRATED_FLING` encoded as a DMP (seed 000's
    conclusion: start the policy from a demonstrated trajectory), shape (55,). It assumes the
    probing motion ends where it starts, at (0, hold_height = 0.85)."""
    from clothlab.dmp import DMP
    from clothlab.primitives.trajectory import minimum_jerk

    waypoints, seconds = DEMONSTRATED_FLING
    parts = [np.array([waypoints[0]], dtype=float)]
    for a, b, duration in zip(waypoints[:-1], waypoints[1:], seconds, strict=True):
        parts.append(minimum_jerk(np.array(a), np.array(b), int(round(duration / frame_dt))))
    path = np.concatenate(parts)
    dmp = DMP.fit(np.arange(len(path)) * frame_dt, path, DMPConfig(num_basis=NUM_BASIS))
    action = encode_action(np.zeros(2), path[-1], dmp.weights, dmp.duration)
    if np.any(np.abs(action) > 1.0):
        raise ValueError("the demonstrated fling does not fit the action bounds")
    return action


class FlingTask:
    """``num_envs`` fling episodes on one batched simulator (one decision each)."""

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
            rng = np.random.default_rng(np.random.SeedSequence([int(seed), 11]))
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
        run = np.zeros(self.num_envs, bool)
        run[ids] = True
        self._follow(np.zeros((30, len(ids), 2)) + self._pose[ids], ids, run)  # settle
        self._obs[ids] = 0.0
        if config.probing:
            self._probe(ids, run)
        self.coverage[ids] = 0.0

    def _probe(self, ids: np.ndarray, run: np.ndarray) -> None:
        config = self.config
        frame_dt = self.sim.config.frame_dt
        frames = int(round(config.probe_seconds / frame_dt))
        t = np.arange(1, frames + 1) * frame_dt
        swing = config.probe_amplitude * np.sin(2 * np.pi * t / (config.probe_seconds / 2))
        path = np.zeros((frames, len(ids), 2))
        path[..., 0] = swing[:, None]
        path[..., 1] = config.hold_height
        every = int(round(config.probe_seconds / OBS_SAMPLES / frame_dt))
        samples_pose, samples_corners = [], []

        def record(frame: int) -> None:
            if frame % every == 0 and len(samples_pose) < OBS_SAMPLES:
                samples_pose.append(self._pose[ids].copy())
                samples_corners.append(self.sim.positions[ids][:, self.free].reshape(len(ids), 6))

        record(0)
        self._follow(path, ids, run, on_frame=record)
        pose = np.stack(samples_pose, axis=1).reshape(len(ids), -1)
        corners = np.stack(samples_corners, axis=1).reshape(len(ids), -1)
        self._obs[ids] = np.concatenate([pose, corners], axis=1).astype(np.float32)

    def step(
        self, actions: np.ndarray, active: np.ndarray | None = None, on_frame=None
    ) -> dict[str, np.ndarray]:
        """Runs the placement, release and settling of every active environment
        (``on_frame()`` is called after every simulated frame, e.g. to record a video)."""
        config = self.config
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, ACTION_DIM):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, {ACTION_DIM}): [y0 (2), g (2), "
                f"w (50), tau], got {actions.shape}"
            )
        if not np.all(np.isfinite(actions)):
            raise ValueError("actions contain NaN or infinite values; expected numbers in [-1, 1]")
        actions = np.clip(actions, -1.0, 1.0)
        active = np.ones(self.num_envs, bool) if active is None else np.asarray(active, bool)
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
        speeds = self._follow(path, ids, active, on_frame=on_frame and (lambda _: on_frame()))
        self.sim.open_grippers()
        settle = int(round(config.settle_seconds / frame_dt))
        if on_frame is None:
            self.sim.step(settle, env_mask=active)
        for _ in range(settle if on_frame is not None else 0):
            self.sim.step(1, env_mask=active)
            on_frame()
        return self._finish(active, speeds)

    def _follow(self, path, ids, run, on_frame=None) -> np.ndarray:
        """Moves the absolute frames of ``ids`` along ``path`` (F, n, 2), rate-limited and
        clamped; returns the mean squared gripper speed per env of ``ids`` [m^2/s^2]."""
        config = self.config
        frame_dt = self.sim.config.frame_dt
        step = config.max_speed * frame_dt
        squared = np.zeros(len(ids))
        relative = np.zeros((len(ids), 3))
        relative[:, 1] = self.lengths[ids]
        for f, target in enumerate(path):
            target = np.column_stack(
                [
                    np.clip(target[:, 0], *config.workspace_x),
                    np.clip(target[:, 1], *config.workspace_z),
                ]
            )
            delta = target - self._pose[ids]
            norm = np.linalg.norm(delta, axis=1, keepdims=True)
            delta = np.where(norm > step, delta * step / np.maximum(norm, 1e-12), delta)
            self._pose[ids] += delta
            squared += np.sum(delta**2, axis=1) / frame_dt**2
            absolute = np.column_stack([self._pose[ids, 0], np.zeros(len(ids)), self._pose[ids, 1]])
            left, right, _, _ = from_absolute_relative(absolute, relative)
            grippers = self.sim.gripper_positions
            grippers[ids, 0], grippers[ids, 1] = left, right
            self.sim.set_gripper_targets(grippers)
            self.sim.step(1, env_mask=run)
            if on_frame is not None:
                on_frame(f + 1)
        return squared / max(1, len(path))

    def _finish(self, active: np.ndarray, speeds: np.ndarray) -> dict[str, np.ndarray]:
        config = self.config
        x = self.sim.positions
        corners = np.concatenate([x[:, self.held], x[:, self.free]], axis=1)  # (E, 4, 3)
        lengths = self.lengths
        pairs = [(i, j) for i in range(4) for j in range(i + 1, 4)]
        area = sum(np.linalg.norm(corners[:, i] - corners[:, j], axis=1) for i, j in pairs)
        r_area = area / ((4 + 2 * np.sqrt(2)) * lengths)
        height = np.maximum(x[..., 2] - self.sim.table_heights[:, None], 0.0).mean(axis=1)
        r_height = 1.0 / (1.0 + height)
        free_x = corners[:, 2:, 0].mean(axis=1)
        held_x = corners[:, :2, 0].mean(axis=1)
        r_corner_x = free_x / lengths
        r_direction = (free_x - held_x) / lengths
        r_action = np.zeros(self.num_envs)
        r_action[active] = -speeds
        w = config.weights
        total = w[0] * r_area + w[1] * r_height + w[2] * r_corner_x + w[3] * r_direction
        total = total + w[4] * r_action
        images = self.renderer.render(x, self.sim.table_heights, scales=self.sim.scales)
        cover = coverage(images.mask, self.sim.flat_areas, camera=self.camera)
        diverged = self.sim.diverged
        self.coverage = np.where(active, cover, self.coverage)
        reward = np.where(diverged, config.divergence_penalty, total)
        reward = np.where(active, reward, 0.0)
        return {
            "reward": reward,
            "terminated": active.copy(),
            "truncated": np.zeros(self.num_envs, bool),
            "reward/area": r_area,
            "reward/height": r_height,
            "reward/corner_x": r_corner_x,
            "reward/direction": r_direction,
            "reward/action": r_action,
            "coverage": self.coverage.copy(),
            "cloth_length": lengths.copy(),
            "diverged": diverged,
        }

    def episode_info(self) -> dict[str, np.ndarray]:
        return {"coverage": self.coverage.copy(), "cloth_length": self.lengths.copy()}

    def observation(self, env_ids: np.ndarray | None = None) -> np.ndarray:
        """The probing observation, shape (E, 64) (zeros without probing)."""
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        return np.clip(self._obs[ids], -10.0, 10.0)

    def render(self) -> np.ndarray:
        """Top-down RGB images of all environments, shape (E, H, W, 3)."""
        return self.renderer.render(self.sim.positions, scales=self.sim.scales).rgb
