"""Policies of the picking environments (``clothlab/PickStatic-v0``, ``PickConveyor-v0``).

- ``scripted``: the engineered baseline (no learning): above the object, jaw turned across
  its narrower horizontal axis, down to its centre, close, lift — leading a moving object by
  its measured velocity. It reads the object's state from the task's policy context.
- ``random``: uniform random actions.
- ``fixed``: one fixed plan, blind to the object (the same grasp point every episode).
- ``ppo``: the trained state-space policy (numpy inference of an exported PPO policy).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clothlab.policies.base import Policy
from clothlab.policies.networks import StoredNetwork, forward
from clothlab.tasks.pick_control import hand_slices, hand_yaw
from clothlab.tasks.pick_scene import GRIP_COMMANDS, surface_height

ASSETS = Path(__file__).resolve().parents[1] / "assets"
#: The fixed plan's grasp per environment (x, y, z [m], jaw yaw [rad]): the best of the grid
#: of ``benchmarks/pick_fixed_search.py`` on the training bottles (textile: the training
#: cloths; ``<env>-hand``: the five-finger hand; its JSON has the grids).
FIXED_GRASPS = {
    "static": (0.0, 0.0, 0.025, 0.0),
    "conveyor": (-0.1, 0.0, 0.035, 0.0),
    "textile": (-0.15, 0.0, 0.0192, 0.0),
    # The five-finger hand (``--gripper hand``), its own grid.
    "static-hand": (0.0, 0.0, 0.025, np.pi / 2),
    "conveyor-hand": (-0.1, 0.0, 0.035, np.pi / 2),
}


#: Lowest TCP height of the scripted hand grasp above the surface [m]: the fingertips of the
#: open hand (7 mm below the TCP) dip about 5 mm as the fingers swing in, and a fingertip
#: dragged on the table stalls its finger.
HAND_GRASP_HEIGHT = 0.02
#: Widest object the scripted hand closes on along its longer horizontal axis [m].
HAND_SPAN = 0.08


@dataclass
class ScriptedPick:
    """Approach, descend, close, lift, per environment, from the task's policy context.

    Attributes:
        max_translation: The task's displacement per unit action [m].
        max_rotation: The task's rotation per unit action [rad].
        policy_dt: Simulated time per policy step [s].
        orientation_dofs: The task's rotational action dimensions (1 or 3).
        gripper: ``"jaw"`` or ``"hand"`` (all five servos closed or opened together: the
            hand closes its fingers towards the thumb across the hand's x axis, as the jaw).
        surface: Height of the surface the object lies on [m].
    """

    max_translation: float
    max_rotation: float
    policy_dt: float
    orientation_dofs: int = 1
    gripper: str = "jaw"
    surface: float = 0.0

    @classmethod
    def for_config(cls, config) -> ScriptedPick:
        """The script for a task's :class:`clothlab.tasks.pick_config.PickConfig`."""
        return cls(
            config.max_translation,
            config.max_rotation,
            config.policy_dt,
            config.orientation_dofs,
            getattr(config, "gripper", "jaw"),
            surface_height(config.env != "static"),
        )

    def __post_init__(self) -> None:
        self._tcp, self._quat = hand_slices(self.gripper)
        self._grips = GRIP_COMMANDS[self.gripper]
        self._phase: np.ndarray | None = None
        self._timer: np.ndarray | None = None
        self._last_com: np.ndarray | None = None

    def reset(self, num_envs: int, envs: np.ndarray | None = None) -> None:
        """Starts the episodes of ``envs`` (all by default)."""
        if self._phase is None or len(self._phase) != num_envs:
            self._phase = np.zeros(num_envs, np.int64)
            self._timer = np.zeros(num_envs, np.int64)
            self._last_com = np.full((num_envs, 3), np.nan)
            self._hold = np.zeros((num_envs, 3))
        ids = np.arange(num_envs) if envs is None else np.asarray(envs)
        self._phase[ids], self._timer[ids] = 0, 0
        self._last_com[ids] = np.nan

    def __call__(self, observation: np.ndarray, context: dict) -> np.ndarray:
        n = len(observation)
        if self._phase is None or len(self._phase) != n:
            self.reset(n)
        actions = np.zeros((n, 3 + self.orientation_dofs + self._grips))
        for env in range(n):
            actions[env] = self.act_one(env, observation[env], context)
        return actions

    def act_one(self, env: int, obs: np.ndarray, state: dict) -> np.ndarray:
        """The action of environment ``env`` from its observation and the batch's object
        ``state`` (:meth:`clothlab.tasks.pick.PickTask.object_state`)."""
        com, rotation, half = state["com"][env], state["rotation"][env], state["half"][env]
        tcp = obs[self._tcp]
        tcp_quat = obs[self._quat]
        velocity = np.zeros(3)
        if np.all(np.isfinite(self._last_com[env])):
            velocity = (com - self._last_com[env]) / self.policy_dt
            velocity[2] = 0.0
        self._last_com[env] = com
        phase = self._phase[env]
        # Jaw across the narrower horizontal axis of the object. The hand closes across the
        # longer one where it fits in the hand: a round cross-section (a lemon's about its
        # long axis) rolls out of a claw squeezing it.
        axes = rotation[:, :2]
        narrow_first = half[0] < half[1]
        if self.gripper == "hand" and 2 * max(half[0], half[1]) < HAND_SPAN:
            narrow_first = not narrow_first
        narrow = axes[:, 0] if narrow_first else axes[:, 1]
        jaw_yaw = np.arctan2(narrow[1], narrow[0])
        import mujoco

        tcp_rotation = np.zeros(9)
        mujoco.mju_quat2Mat(tcp_rotation, np.asarray(tcp_quat, dtype=np.float64))
        current = hand_yaw(tcp_rotation.reshape(3, 3))
        # The jaw closes along the hand's x axis; yaw is defined modulo pi for a parallel jaw.
        error = np.angle(np.exp(1j * 2 * (jaw_yaw - current))) / 2
        lead = velocity * 0.4
        grasp = com + lead
        target = tcp.copy()
        close = 1.0
        if phase == 0:  # above the object
            target = np.array([grasp[0], grasp[1], com[2] + 0.12])
            if np.linalg.norm(target[:2] - tcp[:2]) < 0.01 and abs(error) < 0.1:
                self._phase[env] = 1
        elif phase == 1:  # down to the centre (the hand: its fingertips just above the table)
            floor = self.surface + HAND_GRASP_HEIGHT
            depth = com[2] if self.gripper == "jaw" else max(com[2], floor)
            target = np.array([grasp[0], grasp[1], depth])
            centred = self.gripper == "jaw" or np.linalg.norm(target[:2] - tcp[:2]) < 0.005
            if tcp[2] - depth < 0.008 and centred:
                self._phase[env], self._timer[env] = 2, 0
                self._hold[env] = target
        elif phase == 2:  # close
            target = np.array([grasp[0], grasp[1], com[2]])
            if self.gripper == "hand":
                # The fingers push the object as they close; chasing it would push it on:
                # the hand holds where it started closing.
                target = self._hold[env].copy()
            close = -1.0
            self._timer[env] += 1
            if self._timer[env] >= (10 if self.gripper == "jaw" else 25):
                self._phase[env] = 3
        else:  # lift
            target = np.array([tcp[0], tcp[1], tcp[2] + 0.05])
            close = -1.0
        move = np.clip((target - tcp) / self.max_translation, -1.0, 1.0)
        if self.gripper == "hand" and phase == 1 and tcp[2] - target[2] < 0.06:
            # Stopping a fast descent swings the TCP sideways by centimetres (servo lag):
            # the last 6 cm slowly.
            move[2] = max(move[2], -0.3)
        turn = np.zeros(self.orientation_dofs)
        turn[-1] = np.clip(error / max(self.max_rotation, 1e-9), -1.0, 1.0)
        grip = np.full(self._grips, close)
        if self.gripper == "hand":
            grip[0] = 1.0  # thumb opposition neutral: the thumb faces the fingers across x
        return np.concatenate([move, turn, grip])


def elu(x: np.ndarray) -> np.ndarray:
    """ELU activation (torch's, alpha 1)."""
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))


class PickNetwork:
    """An exported deterministic PPO picking policy: observations (B, D) -> actions (B, A).

    Args:
        path: ``pick_<name>.npz`` written by ``clothlab train pick``.
    """

    def __init__(self, path: Path | str) -> None:
        def check(meta: dict, layers, extras: dict) -> None:
            inputs, outputs = layers[0][0].shape[1], layers[-1][0].shape[0]
            expected = {"mean_offset": outputs, "obs_mean": inputs, "obs_var": inputs}
            for name, size in expected.items():
                if extras[name].shape != (size,):
                    raise ValueError(f"{name} has shape {extras[name].shape}, expected ({size},)")
            if np.any(extras["obs_var"] < 0):
                raise ValueError("obs_var holds negative variances")
            if meta.get("config", {}).get("activation", "tanh") not in ("tanh", "elu"):
                raise ValueError("meta names an unknown activation")
            if "env_kwargs" not in meta:
                raise ValueError("meta lacks env_kwargs (not a picking policy)")

        stored = StoredNetwork(
            path,
            "clothlab-ppo-policy-1",
            "picking policy",
            "clothlab train pick",
            extras=("mean_offset", "obs_mean", "obs_var"),
            check=check,
        )
        self.path, self.meta, self.layers = stored.path, stored.meta, stored.layers
        self.offset = stored.extras["mean_offset"]
        self.obs_mean, self.obs_var = stored.extras["obs_mean"], stored.extras["obs_var"]
        self.input_dim = stored.input_dim
        self.activation = elu if self.meta["config"].get("activation") == "elu" else np.tanh
        self.normalize = bool(self.meta["config"].get("normalize_observations", True))

    @property
    def env_kwargs(self) -> dict:
        """The environment settings the policy was trained with."""
        return dict(self.meta["env_kwargs"])

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        x = np.asarray(observation, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.input_dim:
            raise ValueError(
                f"observations must have shape (B, {self.input_dim}), got {x.shape}; was the "
                f"policy trained with another --obs?"
            )
        if self.normalize:
            x = np.clip((x - self.obs_mean) / np.sqrt(self.obs_var + 1e-8), -10.0, 10.0)
        x = x.astype(np.float32).astype(np.float64)  # the network saw float32 inputs
        return np.clip(forward(x, self.layers, self.activation) + self.offset, -1.0, 1.0)


def shipped_policy(env: str, objects: str, obs: str = "pose", gripper: str = "jaw") -> Path:
    """Path of the shipped policy of an environment, object set, observation and gripper
    (``pick_<env>_<objects>[_<obs>][_hand].npz``)."""
    suffix = ("" if obs == "pose" else f"_{obs}") + ("" if gripper == "jaw" else f"_{gripper}")
    return ASSETS / f"pick_{env}_{objects}{suffix}.npz"


class PPOPickPolicy(Policy):
    """The shipped PPO policy of the task's environment/objects/observation (``weights=``
    another ``pick_*.npz``)."""

    name = "ppo"

    def __init__(self, context, num_envs: int, weights: Path | str | None = None) -> None:
        super().__init__(context, num_envs)
        config = context.config
        gripper = getattr(config, "gripper", "jaw")
        path = weights or shipped_policy(config.env, config.objects, config.obs, gripper)
        if not Path(path).is_file():
            raise FileNotFoundError(
                f"no picking policy at {path}; train one with `clothlab train pick --env "
                f"{config.env} --objects {config.objects} --obs {config.obs} --gripper "
                f"{gripper}`"
            )
        self.network = PickNetwork(path)

    def act(self, observation, env_ids):
        return self.network(np.asarray(observation)[np.asarray(env_ids)])


class ScriptedPickPolicy(Policy):
    """The engineered baseline (:class:`ScriptedPick`) reading the live task state."""

    name = "scripted"

    def __init__(self, context, num_envs: int) -> None:
        super().__init__(context, num_envs)
        self.script = ScriptedPick.for_config(context.config)
        self.script.reset(num_envs)

    def reset(self, env_ids, seeds) -> None:
        super().reset(env_ids, seeds)
        self.script.reset(self.num_envs, np.asarray(env_ids))

    def object_state(self) -> dict[str, np.ndarray]:
        """What the script aims at: the task's object state."""
        return self.context.state()

    def act(self, observation, env_ids):
        state = self.object_state()
        obs = np.asarray(observation)
        return np.stack([self.script.act_one(int(e), obs[e], state) for e in env_ids])


class RandomPickPolicy(Policy):
    """Uniform random actions in [-1, 1]."""

    name = "random"

    def act(self, observation, env_ids):
        dim = self.context.config.action_dim
        return np.stack([self.rng(int(e)).uniform(-1.0, 1.0, dim) for e in env_ids])


class FixedPickPolicy(ScriptedPickPolicy):
    """The best fixed plan, blind to the object: the same grasp every episode (over a fixed
    point, down, close, lift), servoed on the hand's own position only. ``grasp=`` sets the
    grasp point (x, y, z) [m] and jaw yaw [rad]; the default is the environment's entry of
    :data:`FIXED_GRASPS` (``<env>-hand`` for the five-finger hand)."""

    name = "fixed"

    def __init__(self, context, num_envs: int, grasp=None) -> None:
        super().__init__(context, num_envs)
        config = context.config
        gripper = getattr(config, "gripper", "jaw")
        if grasp is None:
            grasp = FIXED_GRASPS[config.env + ("" if gripper == "jaw" else f"-{gripper}")]
        chosen = np.asarray(grasp, dtype=float)
        if chosen.shape != (4,) or not np.all(np.isfinite(chosen)):
            raise ValueError(f"a fixed grasp is (x, y, z, yaw), got {chosen}")
        self.grasp = chosen

    def object_state(self) -> dict[str, np.ndarray]:
        """A phantom object at the fixed grasp point: the script goes there and lifts."""
        x, y, z, yaw = self.grasp
        rotation = np.array(
            [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
        )
        return {
            "com": np.tile([x, y, z], (self.num_envs, 1)),
            "rotation": np.tile(rotation, (self.num_envs, 1, 1)),
            "half": np.tile([0.01, 0.02, 0.01], (self.num_envs, 1)),
        }
