"""Declarative robot specs and the registry of the robots the seed systems use.

A :class:`RobotSpec` names a description of ``example-robot-data``, the joints clothlab
drives, the arms (joints, flange, tool centre point) and an example configuration, which IK
keeps solutions closest to (seed ``000_d62a6d0bedc103ee.txt``: "redundant system - closest
solution to predefined example"). A rig mounts one or more robots at poses in a world whose
table top is the plane ``z = 0`` (clothlab's table), cloth workspace centred at the origin.

Sources of the layouts: seed ``003_6657a2c65b0f0622.txt`` (two UR5e arms 90 cm apart with
Robotiq 2F-85 grippers, table-mounted), seed ``001_b15a5bf560fb09e7.txt`` (TIAGo++ at a
table), seed ``004_4cf5b7ae640a24f4.txt`` (a 6-DoF arm with the Franka Panda parallel-jaw
gripper above a conveyor; the Panda arm here, which the seed names as the swappable arm).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ParallelGripperSpec:
    """A two-finger parallel gripper built from boxes (dimensions of a Robotiq 2F-85).

    Attributes:
        length: Flange to fingertip [m].
        max_opening: Largest distance between the finger pads [m].
        finger_size: Half extents of one finger (x: across the jaw, y, z: along the tool) [m].
        palm_size: Half extents of the palm [m].
    """

    length: float = 0.15
    max_opening: float = 0.085
    finger_size: tuple[float, float, float] = (0.006, 0.011, 0.025)
    palm_size: tuple[float, float, float] = (0.045, 0.035, 0.05)


@dataclass(frozen=True)
class ArmSpec:
    """One arm of a robot.

    Attributes:
        name: ``"arm"``, ``"left"`` or ``"right"``.
        joints: The arm's joints, base to tip.
        flange: Body the tool is mounted on.
        tcp_offset: Tool centre point in the flange frame [m] for a description's own hand
            (a built gripper puts the TCP at its fingertips, ``length`` along
            ``approach_axis``, and ignores it).
        finger_joints: Joints of the description's own fingers (opened/closed, not planned).
        gripper: A built parallel gripper on the flange, or ``None`` if the description
            has its own hand.
        wrist_frame: Body that carries the wrist force/torque sensor (for reference: wrist
            forces are reported in the world frame).
        approach_axis: Axis of the flange frame that points out of the gripper (the TCP
            frame's z axis is aligned with it).
        max_speed: Joint speed limit for time parametrization [rad/s] (datasheet values).
        max_acceleration: Joint acceleration limit [rad/s^2].
        cloth_links: Bodies near the cloth whose collision geoms become moving cloth
            colliders (a built gripper's palm and fingers are added to them).
        drop_links: Links of the description removed with their subtrees (a hand that the
            built gripper replaces).
    """

    name: str
    joints: tuple[str, ...]
    flange: str
    tcp_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    finger_joints: tuple[str, ...] = ()
    gripper: ParallelGripperSpec | None = None
    wrist_frame: str = ""
    approach_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    max_speed: float = 1.5
    max_acceleration: float = 3.0
    cloth_links: tuple[str, ...] = ()
    drop_links: tuple[str, ...] = ()


@dataclass(frozen=True)
class Mount:
    """Where one robot of a rig stands: base position [m] and heading about z [rad]."""

    prefix: str
    position: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True)
class RobotSpec:
    """A robot description and how clothlab drives it.

    Attributes:
        name: Registry name.
        description: URDF path inside ``example-robot-data``'s robots folder.
        arms: The arms (per mounted copy, their names gain the mount's prefix).
        extra_joints: Other driven joints (torso, head); kept at the example configuration
            unless a task moves them.
        example: Example configuration, joint name -> value [rad or m].
        mounts: Copies of the robot in the rig (one for a single robot).
        cameras: Cameras on robot bodies: (name, body, field of view [deg]); the body's
            z axis is the optical axis (ROS optical frame convention).
        table_half_extents: Half extents of the table whose top is ``z = 0`` [m].
    """

    name: str
    description: str
    arms: tuple[ArmSpec, ...]
    extra_joints: tuple[str, ...] = ()
    example: tuple[tuple[str, float], ...] = ()
    mounts: tuple[Mount, ...] = (Mount("", (0.0, 0.0, 0.0)),)
    cameras: tuple[tuple[str, str, float], ...] = field(default=())
    table_half_extents: tuple[float, float, float] = (0.8, 0.6, 0.02)

    @property
    def driven_joints(self) -> tuple[str, ...]:
        """Joints kept movable in the description (before mount prefixes)."""
        joints = list(self.extra_joints)
        for arm in self.arms:
            joints += list(arm.joints) + list(arm.finger_joints)
        return tuple(joints)

    def example_configuration(self) -> dict[str, float]:
        """The example configuration as a dict (joint name -> value)."""
        return dict(self.example)


UR5_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
# Elbow up, tool pointing down in front of the base.
UR5_EXAMPLE = (1.5708, -1.9, 1.9, -1.5708, -1.5708, 0.0)
#: Base of each fling arm [m]: x, distance from the middle plane, height above the surface.
FLING_BASE_X, FLING_BASE_Y, FLING_BASE_Z = 0.2, 0.72, 0.55
#: Base of each unfolding arm [m]: distance from the middle plane, height above the table.
UNFOLD_BASE_Y, UNFOLD_BASE_Z = 0.45, 0.3
PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
PANDA_EXAMPLE = (0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785)


def _tiago_joints(side: str) -> tuple[str, ...]:
    return tuple(f"arm_{side}_{i}_joint" for i in range(1, 8))


def _tiago_arm(side: str) -> ArmSpec:
    # Seed 001's TIAGo++ carries "two grippers as end-effectors"; example-robot-data's
    # description has five-finger hands instead, replaced here by a parallel gripper on the
    # wrist force/torque sensor (PAL's gripper: about 0.16 m long, 0.09 m stroke).
    return ArmSpec(
        name=side,
        joints=_tiago_joints(side),
        flange=f"wrist_{side}_ft_tool_link",
        gripper=ParallelGripperSpec(length=0.16, max_opening=0.09),
        wrist_frame=f"wrist_{side}_ft_tool_link",
        approach_axis=(1.0, 0.0, 0.0),
        max_speed=1.5,
        max_acceleration=3.0,
        cloth_links=(f"arm_{side}_7_link", f"arm_{side}_6_link"),
        drop_links=(f"hand_{side}_palm_link", f"hand_{side}_safety_box"),
    )


def _ur5_arm(name: str = "arm") -> ArmSpec:
    return ArmSpec(
        name=name,
        joints=UR5_JOINTS,
        flange="tool0",
        gripper=ParallelGripperSpec(),
        wrist_frame="tool0",
        max_speed=3.15,
        max_acceleration=5.0,
        cloth_links=("wrist_3_link",),
    )


ROBOTS: dict[str, RobotSpec] = {
    "ur5": RobotSpec(
        name="ur5",
        description="ur_description/urdf/ur5_robot.urdf",
        arms=(_ur5_arm(),),
        example=tuple(zip(UR5_JOINTS, UR5_EXAMPLE, strict=True)),
        mounts=(Mount("", (0.0, -0.45, 0.0), yaw=0.0),),
    ),
    "dual_ur5": RobotSpec(
        name="dual_ur5",
        description="ur_description/urdf/ur5_robot.urdf",
        arms=(_ur5_arm(),),
        example=tuple(zip(UR5_JOINTS, UR5_EXAMPLE, strict=True)),
        # Seed 003: two arms 90 cm apart, behind the cloth's workspace.
        mounts=(Mount("left/", (-0.45, -0.35, 0.0)), Mount("right/", (0.45, -0.35, 0.0))),
    ),
    "fling_ur5": RobotSpec(
        name="fling_ur5",
        description="ur_description/urdf/ur5_robot.urdf",
        arms=(_ur5_arm(),),
        example=tuple(zip(UR5_JOINTS, UR5_EXAMPLE, strict=True)),
        # Seed 000: two arms facing each other across the landing area, on pedestals 0.55 m
        # above the surface the cloth is spread on (the fling's mounting, clothlab/Fling-v1).
        mounts=(
            Mount("left/", (FLING_BASE_X, -FLING_BASE_Y, FLING_BASE_Z)),
            Mount("right/", (FLING_BASE_X, FLING_BASE_Y, FLING_BASE_Z), yaw=np.pi),
        ),
        table_half_extents=(1.2, 0.6, 0.02),
    ),
    "unfold_ur5": RobotSpec(
        name="unfold_ur5",
        description="ur_description/urdf/ur5_robot.urdf",
        arms=(_ur5_arm(),),
        example=tuple(zip(UR5_JOINTS, UR5_EXAMPLE, strict=True)),
        # Seed 000 / ICRA 2024 unfolding: two arms 0.9 m apart on either side of the hang pose
        # (0, 0, 0.9), facing each other, on pedestals 0.3 m above the table the cloth lies on;
        # the front camera looks at them from +x (clothlab/UnfoldAir-v0).
        mounts=(
            Mount("left/", (0.0, -UNFOLD_BASE_Y, UNFOLD_BASE_Z)),
            Mount("right/", (0.0, UNFOLD_BASE_Y, UNFOLD_BASE_Z), yaw=np.pi),
        ),
        table_half_extents=(0.8, 0.6, 0.02),
    ),
    "panda": RobotSpec(
        name="panda",
        description="panda_description/urdf/panda.urdf",
        arms=(
            ArmSpec(
                name="arm",
                joints=PANDA_JOINTS,
                flange="panda_hand_tcp",
                finger_joints=("panda_finger_joint1", "panda_finger_joint2"),
                wrist_frame="panda_link8",
                max_speed=2.1,
                max_acceleration=5.0,
                # The hand mesh's bounding box reaches past the fingertips; the fingers and the
                # last link stand in for it.
                cloth_links=("panda_leftfinger", "panda_rightfinger", "panda_link7"),
            ),
        ),
        example=tuple(zip(PANDA_JOINTS, PANDA_EXAMPLE, strict=True)),
        mounts=(Mount("", (0.0, -0.5, 0.0), yaw=np.pi / 2),),
    ),
    "tiago_dual": RobotSpec(
        name="tiago_dual",
        description="tiago_description/robots/tiago_dual.urdf",
        arms=(_tiago_arm("left"), _tiago_arm("right")),
        extra_joints=("torso_lift_joint", "head_1_joint", "head_2_joint"),
        # Both grippers 25 cm above the table, pointing down, 40 cm apart (found with IKSolver).
        example=(
            ("torso_lift_joint", 0.3),
            ("head_2_joint", -0.75),
            *zip(
                _tiago_joints("left"),
                (0.906, -1.106, 1.988, 1.663, -2.009, 1.304, 0.569),
                strict=True,
            ),
            *zip(
                _tiago_joints("right"),
                (0.892, -1.051, 1.921, 1.649, -2.072, 1.332, 0.622),
                strict=True,
            ),
        ),
        # Seed 001: TIAGo++ in front of a table (75 cm high), the cloth within reach.
        mounts=(Mount("", (0.0, -0.62, -0.75), yaw=np.pi / 2),),
        cameras=(("head", "xtion_rgb_optical_frame", 58.0),),
        table_half_extents=(0.6, 0.4, 0.02),
    ),
}


def robot_spec(name: str) -> RobotSpec:
    """The registered robot ``name``.

    Raises:
        KeyError: Naming the registered robots.
    """
    if name not in ROBOTS:
        raise KeyError(f"unknown robot {name!r}; registered: {sorted(ROBOTS)}")
    return ROBOTS[name]
