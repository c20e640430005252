"""``clothlab/PickStatic-v0`` and ``clothlab/PickConveyor-v0``: learning to pick an object from a
table or a moving belt with per-step delta-pose actions (seed ``004_4cf5b7ae640a24f4.txt``).

A Panda (robots layer) with its parallel-jaw hand or (``gripper="hand"``) the five-finger hand
of :mod:`clothlab.robots.hand`; MuJoCo simulates arm, object and belt, one
``MjData`` per environment, stepped by a pool of threads (MuJoCo releases the GIL). Each policy
step: the desired hand pose (current pose + action deltas) becomes joint targets by one
damped-least-squares IK step, the grip actions set the jaw's opening or the hand's five servo
targets, then
``control_decimation`` physics steps. Reward terms (seed Table 3.1), each in
``info["reward/<term>"]``:

- ``action``: ``-action_penalty * ||a||``,
- ``fingertips``: ``fingertips_reward / (dist + 0.1)``, dist = mean fingertip–object-COM
  distance [m],
- ``lift_off``: ``lift_off_reward / (remaining + 0.02)`` once the object's lift (COM height
  above its start) exceeds ``lift_off_height``; remaining = ``max(target_height - lift, 0)``.
  The seed's table writes ``1 / (height + c2)``; read literally it would pay less the higher
  the object, so clothlab reads *height* as the height still to go,
- ``success``: ``success_bonus`` once, when the lift reaches ``target_height`` (the episode
  terminates).

A simulation that produces NaN or MuJoCo's instability warnings ends its episode with
``info["diverged"]``; its observation keeps the last valid state.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np
from gymnasium import spaces

from clothlab.tasks.base import StepResult, active_mask
from clothlab.tasks.pick_arm import OBS_BOUND, PandaArms
from clothlab.tasks.pick_config import (
    FINGERTIP_OFFSET,
    LIFT_OFFSET,
    PickConfig,
    PickConveyorConfig,
    proprio_slice,
)
from clothlab.tasks.pick_control import bounding_box_corners, hand_state_size, quaternion
from clothlab.tasks.pick_objects import PickObject, bottle_slabs, object_set
from clothlab.tasks.pick_scene import pick_model, surface_height

#: Time the dropped object settles before the episode starts [s].
SETTLE_SECONDS = 0.3
#: Height above its resting height the object is dropped from [m].
DROP_HEIGHT = 0.003
#: Mean start position of the object: table centre / upstream on the belt [m].
START_STATIC, START_CONVEYOR = (0.0, 0.0), (-0.12, 0.0)


def local_box(obj: PickObject) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half extents of an object's bounding box in its body frame [m]."""
    if obj.shape != "bottle":
        return np.zeros(3), np.asarray(obj.size, dtype=float)
    points = np.concatenate(bottle_slabs(obj))
    low, high = points.min(axis=0), points.max(axis=0)
    return (low + high) / 2, (high - low) / 2


class PickTask(PandaArms):
    """``num_envs`` picking episodes (the task contract of :mod:`clothlab.tasks.base`)."""

    name: ClassVar[str] = "pick"
    Config: ClassVar[type] = PickConfig

    def __init__(self, config: PickConfig, num_envs: int) -> None:
        self.config = config
        train, held_out = object_set(config.objects)
        self.objects = train if config.split == "train" else held_out
        self.conveyor = config.env == "conveyor"
        self.surface = surface_height(self.conveyor)
        self.boxes = [local_box(obj) for obj in self.objects]
        obs_dim = (24 if config.obs == "bbox" else 7) + hand_state_size(config.gripper)
        self._proprio = proprio_slice(config.gripper)
        # Positions [m], unit quaternions and the opening [m]: all within +-OBS_BOUND.
        state_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (obs_dim,), np.float32)
        self.observation_space = state_space
        if config.obs == "rgb":
            size = config.image_size
            self.observation_space = spaces.Dict(
                {
                    "rgb": spaces.Box(0, 255, (size, size, 3), np.uint8),
                    "proprio": spaces.Box(
                        -OBS_BOUND,
                        OBS_BOUND,
                        (self._proprio.stop - self._proprio.start,),
                        np.float32,
                    ),
                }
            )
            self._images = np.zeros((num_envs, size, size, 3), np.uint8)
        self.action_space = spaces.Box(-1.0, 1.0, (config.action_dim,), np.float32)
        first_model, index = pick_model(
            self.objects[0], self.conveyor, config.timestep, config.gripper
        )
        self._init_arms(first_model, index, num_envs, config.threads)
        n = self.num_envs
        self.object_id = np.zeros(n, np.int64)
        self.start_height = np.zeros(n)
        self.steps = np.zeros(n, np.int64)
        self.succeeded = np.zeros(n, bool)
        self.diverged = np.zeros(n, bool)
        self.time_to_lift = np.full(n, np.nan)
        self._obs = np.zeros((n, obs_dim), np.float32)

    # ------------------------------------------------------------------ episodes
    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        mujoco, config, index = self._mujoco, self.config, self.index
        for env, seed in zip(np.asarray(env_ids), np.asarray(seeds), strict=True):
            rng = np.random.default_rng(int(seed))
            k = int(rng.integers(len(self.objects))) if len(self.objects) > 1 else 0
            model, _ = pick_model(self.objects[k], self.conveyor, config.timestep, config.gripper)
            if model is not self.models[env]:
                self.models[env], self.datas[env] = model, mujoco.MjData(model)
            self._home(env)
            data = self.datas[env]
            centre = START_CONVEYOR if self.conveyor else START_STATIC
            xy = np.asarray(centre) + rng.normal(0.0, config.start_std, 2)
            if self.conveyor:
                xy[1] = np.clip(xy[1], -0.1, 0.1)  # on the 30 cm belt
            yaw = rng.uniform(-np.pi, np.pi)
            centre_z, half = self.boxes[k]
            rest = self.surface + half[2] - centre_z[2]
            q = index.object_qpos
            data.qpos[q : q + 3] = [xy[0], xy[1], rest + DROP_HEIGHT]
            data.qpos[q + 3 : q + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
            if self.conveyor:
                data.ctrl[index.belt_ctrl] = config.belt_speed
                data.qvel[index.belt_dof] = config.belt_speed
                # Fed onto the belt at its speed (a ball dropped on a moving belt would roll
                # off; the seed's objects ride at the belt's constant velocity).
                data.qvel[index.object_dof] = config.belt_speed
            for _ in range(int(round(SETTLE_SECONDS / config.timestep))):
                mujoco.mj_step(model, data)
            self._measure(env)
            self._unpack(np.array([env]))
            self.object_id[env] = k
            self.start_height[env] = self.com[env, 2]
            self.steps[env] = 0
            self.succeeded[env] = self.diverged[env] = False
            self.time_to_lift[env] = np.nan
        self._observe(np.asarray(env_ids))

    def step(
        self,
        actions: np.ndarray,
        active: np.ndarray | None = None,
        on_frame: Callable[[], None] | None = None,
    ) -> StepResult:
        config, n = self.config, self.num_envs
        mask = active_mask(active, n)
        actions = np.asarray(actions, dtype=np.float64)
        ids = np.nonzero(mask)[0]
        self._command(ids, actions[ids], self.surface)
        self._step_arms(ids)
        if on_frame is not None:
            on_frame()
        self.steps[ids] += 1
        sick = ids[~self.healthy[ids]]
        self.diverged[sick] = True
        ok = ids[self.healthy[ids]]
        self._observe(ok)
        distance, lift = np.zeros(n), np.zeros(n)
        distance[ok] = np.linalg.norm(self.tips[ok] - self.com[ok, None, :], axis=2).mean(axis=1)
        lift[ok] = self.com[ok, 2] - self.start_height[ok]
        terms = {k: np.zeros(n) for k in ("action", "fingertips", "lift_off", "success")}
        terms["action"][ok] = -config.action_penalty * np.linalg.norm(actions[ok], axis=1)
        terms["fingertips"][ok] = config.fingertips_reward / (distance[ok] + FINGERTIP_OFFSET)
        remaining = np.maximum(config.target_height - lift, 0.0)
        lifted = np.zeros(n, bool)
        lifted[ok] = lift[ok] > config.lift_off_height
        terms["lift_off"][lifted] = config.lift_off_reward / (remaining[lifted] + LIFT_OFFSET)
        success_now = np.zeros(n, bool)
        success_now[ok] = lift[ok] >= config.target_height
        terms["success"][success_now] = config.success_bonus
        self.succeeded |= success_now
        self.time_to_lift[success_now] = self.steps[success_now] * config.policy_dt
        terminated = success_now.copy()
        terminated[sick] = True
        truncated = np.zeros(n, bool)
        truncated[ok] = ~terminated[ok] & (self.steps[ok] >= config.max_episode_steps)
        reward = sum(terms.values())
        info = {f"reward/{k}": v for k, v in terms.items()}
        info.update(
            {
                "success": success_now,
                "lift": lift,
                "fingertip_distance": distance,
                "time": self.steps * config.policy_dt,
                # [s] from the start to success; 0 until the object is lifted
                "time_to_lift": np.nan_to_num(self.time_to_lift, nan=0.0),
                "diverged": self.diverged.copy(),
                "object": self.object_id.copy(),
            }
        )
        return StepResult(reward, terminated, truncated, info)

    # ------------------------------------------------------------------ observations
    def _observe(self, ids: np.ndarray) -> None:
        """Writes the observations of ``ids`` (healthy environments only)."""
        if len(ids) == 0:
            return
        rotation = self.object_rotation[ids]
        if self.config.obs != "bbox":
            pose = np.concatenate([self.com[ids], quaternion(rotation)], axis=1)
        else:
            boxes = [self.boxes[k] for k in self.object_id[ids]]
            centres = np.array([b[0] for b in boxes])
            halves = np.array([b[1] for b in boxes])
            origin = self.object_origin[ids] + np.einsum("nij,nj->ni", rotation, centres)
            pose = bounding_box_corners(origin, rotation, halves).reshape(len(ids), -1)
        self._obs[ids] = self._state_vector(ids, pose, self.com[ids])
        if self.config.obs == "rgb":
            from clothlab.tasks.pick_render import render_pick

            for env in ids:
                self._images[env] = render_pick(
                    self, int(env), self.config.image_size, self.config.camera_offset
                )

    def observation(self, env_ids: np.ndarray | None = None) -> np.ndarray | dict:
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        if self.config.obs == "rgb":
            proprio = self._obs[ids, self._proprio].copy()
            return {"rgb": self._images[ids].copy(), "proprio": proprio}
        return self._obs[ids].copy()

    def state_observation(self, env_ids: np.ndarray | None = None) -> np.ndarray:
        """The ``pose`` observation of ``env_ids`` whatever ``obs`` is, shape (E, 24) for the
        jaw (labels for a visual policy's pose head; ``bbox`` tasks: their 41-vector)."""
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        return self._obs[ids].copy()

    def episode_info(self) -> dict[str, np.ndarray]:
        return {"object": self.object_id.copy(), "start_height": self.start_height.copy()}

    def render(self) -> np.ndarray:
        from clothlab.tasks.pick_render import render_pick

        return np.stack([render_pick(self, env) for env in range(self.num_envs)])

    def policy_context(self) -> PickContext:
        """The task's settings and, for the scripted baseline, the live object state."""
        return PickContext(self)

    def object_state(self) -> dict[str, np.ndarray]:
        """Object COM [m] (num_envs, 3), body rotation (num_envs, 3, 3), box half extents [m]
        (num_envs, 3)."""
        halves = np.array([self.boxes[k][1] for k in self.object_id])
        return {"com": self.com.copy(), "rotation": self.object_rotation.copy(), "half": halves}

    def frame_record(self) -> dict[str, np.ndarray]:
        return {}


class PickContext:
    """What picking policies may know: the settings, and (scripted baseline only) the
    object's state at the time of asking."""

    def __init__(self, task: PickTask) -> None:
        self._task = task
        self.config = task.config

    def state(self) -> dict[str, np.ndarray]:
        """:meth:`PickTask.object_state` now."""
        return self._task.object_state()


class PickConveyorTask(PickTask):
    """:class:`PickTask` on the belt (``clothlab/PickConveyor-v0``)."""

    name: ClassVar[str] = "pick"
    Config: ClassVar[type] = PickConveyorConfig


def pick_task_class(env: str) -> type:
    """The task class of a picking environment: ``static``, ``conveyor`` or ``textile``."""
    if env == "textile":
        from clothlab.tasks.pick_textile import PickTextileTask

        return PickTextileTask
    if env not in ("static", "conveyor"):
        raise ValueError(f"env must be static, conveyor or textile, got {env!r}")
    return PickConveyorTask if env == "conveyor" else PickTask
