"""Settings of the picking environments (seed ``004_4cf5b7ae640a24f4.txt``)."""

from __future__ import annotations

from dataclasses import dataclass

from clothlab.tasks.pick_scene import FINGERTIPS, GRIP_COMMANDS, GRIPPERS

OBSERVATIONS = ("pose", "bbox", "rgb")
ENVIRONMENTS = ("static", "conveyor")
SPLITS = ("train", "held-out")
#: Offsets of the seed's reward terms (Table 3.1) [m].
FINGERTIP_OFFSET, LIFT_OFFSET = 0.1, 0.02


#: The reward weights every picking config carries.
REWARD_WEIGHTS = ("action_penalty", "fingertips_reward", "lift_off_reward", "success_bonus")


def check_settings(config, checks) -> None:
    """Raises ``ValueError`` naming the first failed ``(name, ok, allowed)`` check of
    ``config``, then any reward weight outside [0, 1e5]."""
    for name, ok, allowed in checks:
        if not ok:
            raise ValueError(f"{name} must be in {allowed}, got {getattr(config, name)!r}")
    for name in REWARD_WEIGHTS:
        value = getattr(config, name)
        if not 0.0 <= value <= 1e5:
            raise ValueError(f"{name} must be a weight in [0, 1e5], got {value!r}")


def proprio_slice(gripper: str) -> slice:
    """The hand's state in a state observation of ``gripper`` (after the 7 pose entries):
    TCP position and quaternion, fingertips, grip state (jaw: :data:`PROPRIO`)."""
    return slice(7, 7 + 3 + 4 + 3 * FINGERTIPS[gripper] + GRIP_COMMANDS[gripper])


#: Entries of the hand's state in a jaw's state observation (TCP position and quaternion,
#: fingertips, opening): the ``proprio`` part of an ``rgb`` observation.
PROPRIO = proprio_slice("jaw")


class ArmTiming:
    """The action size and policy period of a picking config (``orientation_dofs``,
    ``timestep``, ``control_decimation``, ``gripper``)."""

    @property
    def action_dim(self) -> int:
        """Hand translation (3), rotation (``orientation_dofs``), grip commands (jaw: the
        opening, 1; five-finger hand: its 5 servos)."""
        return 3 + self.orientation_dofs + GRIP_COMMANDS[self.gripper]

    @property
    def policy_dt(self) -> float:
        """Simulated time per policy step [s]."""
        return self.timestep * self.control_decimation


@dataclass(frozen=True)
class PickConfig(ArmTiming):
    """A picking environment: a Panda with its parallel-jaw hand lifts an object from a table
    or a moving belt.

    Defaults follow the seed: policy at 50 Hz (control decimation 5 on a 4 ms physics step;
    the seed: 350 steps over 7 s), an episode ends at 350 steps or on success (object lifted
    by ``target_height``), the object is dropped at a fixed height with a 5 cm lateral
    standard deviation, the reward weights are the fixed values of Table 2.3.

    Attributes:
        env: ``"static"`` (table) or ``"conveyor"`` (belt moving along +x).
        objects: Object set (:func:`clothlab.tasks.pick_objects.object_set`).
        split: ``"train"`` or ``"held-out"`` objects of the set.
        obs: ``"pose"`` (object position + quaternion) or ``"bbox"`` (the 8 corners of its
            oriented bounding box) beside the hand's state; ``"rgb"``: the seed's front camera
            image (``image_size`` square, 87 degrees) and the hand's state (``proprio``, 14).
        image_size: Side of the ``rgb`` image [px] (seed: 224).
        camera_offset: Displacement of the camera from its calibrated position [m] (the
            seed's miscalibration test, Tables 3.2/3.3: 2 mm and 1 mm).
        gripper: ``"jaw"`` (the Panda hand) or ``"hand"`` (the five-finger hand of
            :mod:`clothlab.robots.hand`, built after the seed's Schunk SIH: 5 servos).
        belt_speed: Belt speed [m/s] (conveyor; seed: 0.05).
        target_height: Lift above the starting height that counts as success [m]
            (seed: about 0.15 static, 0.10 on the belt).
        lift_off_height: Lift above which the lift-off term is paid [m].
        action_penalty: Weight of the ‖a‖ penalty.
        fingertips_reward: Scale of ``1 / (dist + 0.1)``, dist = mean fingertip–object
            distance [m].
        lift_off_reward: Scale of ``1 / (remaining + 0.02)``, remaining = target height minus
            lift [m], paid once the lift exceeds ``lift_off_height``.
        success_bonus: Paid once, on success.
        max_episode_steps: Policy steps per episode.
        control_decimation: Physics steps per policy step.
        timestep: Physics step [s].
        max_translation: Largest hand displacement per policy step [m] (an action of 1).
        max_rotation: Largest hand rotation per policy step [rad].
        orientation_dofs: 1: the hand points down and the action turns it about the vertical
            (yaw); 3: the action rotates it freely (the seed's full delta pose).
        start_std: Standard deviation of the object's start position on the table, per
            horizontal axis [m].
        threads: Threads that step the MuJoCo environments (their results do not depend on
            it).
    """

    env: str = "static"
    objects: str = "lemon"
    split: str = "train"
    obs: str = "pose"
    gripper: str = "jaw"
    image_size: int = 224
    camera_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    belt_speed: float = 0.05
    target_height: float = 0.15
    lift_off_height: float = 0.03
    action_penalty: float = 0.0
    fingertips_reward: float = 0.05
    lift_off_reward: float = 0.25
    success_bonus: float = 1000.0
    max_episode_steps: int = 350
    control_decimation: int = 5
    timestep: float = 0.004
    max_translation: float = 0.015
    max_rotation: float = 0.1
    orientation_dofs: int = 1
    start_std: float = 0.05
    threads: int = 2

    def __post_init__(self) -> None:
        for field, allowed in (
            ("env", ENVIRONMENTS),
            ("split", SPLITS),
            ("obs", OBSERVATIONS),
            ("gripper", GRIPPERS),
        ):
            value = getattr(self, field)
            if value not in allowed:
                raise ValueError(f"{field} must be one of {allowed}, got {value!r}")
        if self.objects not in ("lemon", "shapes", "bottles"):
            raise ValueError(
                f"objects must be 'lemon', 'shapes' or 'bottles', got {self.objects!r}"
            )
        checks = (
            ("belt_speed", 0.0 <= self.belt_speed <= 0.5, "[0, 0.5] m/s"),
            ("target_height", 0.02 <= self.target_height <= 0.3, "[0.02, 0.3] m"),
            ("lift_off_height", 0.0 <= self.lift_off_height < self.target_height, "[0, target)"),
            ("max_episode_steps", 1 <= self.max_episode_steps <= 10_000, "[1, 10000]"),
            ("control_decimation", 1 <= self.control_decimation <= 100, "[1, 100]"),
            ("timestep", 0.0005 <= self.timestep <= 0.005, "[0.0005, 0.005] s"),
            ("max_translation", 0.001 <= self.max_translation <= 0.05, "[0.001, 0.05] m"),
            ("max_rotation", 0.0 <= self.max_rotation <= 0.5, "[0, 0.5] rad"),
            ("orientation_dofs", self.orientation_dofs in (1, 3), "1 or 3"),
            ("start_std", 0.0 <= self.start_std <= 0.1, "[0, 0.1] m"),
            ("threads", 1 <= self.threads <= 64, "[1, 64]"),
            ("image_size", 32 <= self.image_size <= 512, "[32, 512] px"),
            (
                "camera_offset",
                len(self.camera_offset) == 3
                and all(abs(float(v)) <= 0.1 for v in self.camera_offset),
                "3 values within +-0.1 m",
            ),
        )
        check_settings(self, checks)


@dataclass(frozen=True)
class PickConveyorConfig(PickConfig):
    """:class:`PickConfig` on the belt: the seed's 5 cm/s and 10 cm target height."""

    env: str = "conveyor"
    target_height: float = 0.10
