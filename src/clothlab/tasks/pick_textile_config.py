"""Settings of ``clothlab/PickTextile-v0``: a crumpled cloth picked from the moving belt."""

from __future__ import annotations

from dataclasses import dataclass

from clothlab.cloth import MaterialRanges
from clothlab.tasks.pick_config import SPLITS, ArmTiming, check_settings

OBSERVATIONS = ("pose", "bbox")

#: Materials drawn per episode: rags to light towels (density, bending, friction on the belt).
TEXTILE_MATERIALS = MaterialRanges(
    areal_density=(0.1, 0.4),
    bending_stiffness=(5e-6, 1e-4),
    damping=None,
    friction=(0.3, 0.8),
    self_friction=None,
    normal_coefficient=None,
)


@dataclass(frozen=True)
class PickTextileConfig(ArmTiming):
    """A Panda with its parallel-jaw hand picks a crumpled cloth off a moving belt.

    The action, observation and reward design of ``clothlab/PickConveyor-v0`` (seed
    ``004_4cf5b7ae640a24f4.txt``), with the cloth in clothlab's solver: the object's COM is the
    cloth's centroid, its pose the centroid and the principal axes of the cloth, its box the
    box along those axes. The jaw pinches the cloth within ``pinch_radius`` of the TCP when it
    closes; success is the cloth lifted clear of the belt (every particle ``clearance`` above
    it) while held.

    Attributes:
        env: Always ``"textile"`` (the policies and benchmarks key on it).
        objects: Always ``"rags"``: a square cloth of ``cloth_side``, scaled per episode.
        split: ``"train"`` or ``"held-out"``: crumpled starts of another seed.
        obs: ``"pose"`` or ``"bbox"`` beside the hand's state.
        gripper: ``"jaw"`` (the Panda hand; the only gripper of this task).
        belt_speed: Belt speed along +x [m/s] (seed: 0.05).
        target_height: Centroid rise the lift-off term aims for [m].
        clearance: Height above the belt of the cloth's lowest particle that counts as lifted
            clear [m].
        lift_off_height: Centroid rise above which the lift-off term is paid [m] (the cloth
            must also be held).
        action_penalty, fingertips_reward, lift_off_reward, success_bonus: Reward weights
            (those of the rigid picking tasks, seed Table 2.3).
        max_episode_steps: Policy steps per episode (350 = 7 s).
        control_decimation: Arm physics steps per policy step; the cloth takes one frame of
            ``policy_dt`` per policy step.
        timestep: Arm physics step [s].
        max_translation: Largest hand displacement per policy step [m].
        max_rotation: Largest hand rotation per policy step [rad].
        orientation_dofs: 1 (yaw, hand pointing down) or 3 (free delta rotation).
        cloth_side: Side of the cloth at scale 1 [m].
        resolution: Vertices per side of the cloth mesh.
        size_range: Scale of the cloth drawn per episode (uniform) [-].
        materials: Material ranges drawn per episode (``None``: the default cloth).
        num_starts: Crumpled starts per split (generated once and cached; each episode turns
            and shifts one).
        start_spread: Half ranges of the cloth's uniform start position along the belt and
            across it [m] (items arrive anywhere on it, at any time).
        pinch_radius: Reach of the pinch at the TCP [m].
        substeps: Cloth solver substeps per policy step.
        threads: Threads that step the arms.
    """

    env: str = "textile"
    objects: str = "rags"
    split: str = "train"
    obs: str = "pose"
    gripper: str = "jaw"
    belt_speed: float = 0.05
    target_height: float = 0.15
    clearance: float = 0.02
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
    cloth_side: float = 0.25
    resolution: int = 13
    size_range: tuple[float, float] = (0.8, 1.2)
    materials: MaterialRanges | None = TEXTILE_MATERIALS
    num_starts: int = 64
    start_spread: tuple[float, float] = (0.25, 0.08)
    pinch_radius: float = 0.025
    substeps: int = 8
    threads: int = 2

    def __post_init__(self) -> None:
        for field, allowed in (
            ("env", ("textile",)),
            ("objects", ("rags",)),
            ("split", SPLITS),
            ("obs", OBSERVATIONS),
            # The cloth is pinched at the jaw's TCP; the five-finger hand is for rigid objects.
            ("gripper", ("jaw",)),
        ):
            if getattr(self, field) not in allowed:
                raise ValueError(f"{field} must be one of {allowed}, got {getattr(self, field)!r}")
        low, high = self.size_range
        checks = (
            ("belt_speed", 0.0 <= self.belt_speed <= 0.5, "[0, 0.5] m/s"),
            ("target_height", 0.02 <= self.target_height <= 0.3, "[0.02, 0.3] m"),
            ("clearance", 0.0 < self.clearance <= 0.1, "(0, 0.1] m"),
            ("lift_off_height", 0.0 <= self.lift_off_height < self.target_height, "[0, target)"),
            ("max_episode_steps", 1 <= self.max_episode_steps <= 10_000, "[1, 10000]"),
            ("control_decimation", 1 <= self.control_decimation <= 100, "[1, 100]"),
            ("timestep", 0.0005 <= self.timestep <= 0.005, "[0.0005, 0.005] s"),
            ("max_translation", 0.001 <= self.max_translation <= 0.05, "[0.001, 0.05] m"),
            ("max_rotation", 0.0 <= self.max_rotation <= 0.5, "[0, 0.5] rad"),
            ("orientation_dofs", self.orientation_dofs in (1, 3), "1 or 3"),
            ("cloth_side", 0.1 <= self.cloth_side <= 0.35, "[0.1, 0.35] m"),
            ("resolution", 5 <= self.resolution <= 25, "[5, 25]"),
            ("size_range", 0.5 <= low <= high <= 1.4, "0.5 <= low <= high <= 1.4"),
            ("num_starts", 1 <= self.num_starts <= 4096, "[1, 4096]"),
            (
                "start_spread",
                0.0 <= self.start_spread[0] <= 0.3 and 0.0 <= self.start_spread[1] <= 0.08,
                "[0, 0.3] x [0, 0.08] m",
            ),
            ("pinch_radius", 0.005 <= self.pinch_radius <= 0.05, "[0.005, 0.05] m"),
            ("substeps", 1 <= self.substeps <= 64, "[1, 64]"),
            ("threads", 1 <= self.threads <= 64, "[1, 64]"),
        )
        check_settings(self, checks)
