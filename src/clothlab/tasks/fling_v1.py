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
from typing import ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from clothlab.cloth import Material, square
from clothlab.metrics import exact_coverage
from clothlab.render import Camera, Renderer
from clothlab.sim import GripperSpec
from clothlab.tasks.base import StepResult, active_mask, check_actions
from clothlab.tasks.fling import OBS_SAMPLES, fling_result
from clothlab.tasks.fling_action import ACTION_DIM
from clothlab.tasks.fling_v1_config import (  # noqa: F401 (re-exported)
    DEMONSTRATED_FLING_V1,
    FLING_MATERIALS,
    NUM_BASIS,
    START_SEED_SALT,
    V1_ACTIONS,
    V1_DMP,
    WEIGHT_DISPLACEMENT,
    FlingV1Config,
    demonstrated_action_v1,
    placement_path,
)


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
        cover = exact_coverage(self.sim.positions, self.mesh.triangles, self.sim.flat_areas)
        self.coverage = np.where(active, cover, self.coverage)
        r_action = np.where(active, -speeds, 0.0)
        return fling_result(self, self.config.hold_x, r_action, active)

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
