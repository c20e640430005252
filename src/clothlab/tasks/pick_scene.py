"""The MuJoCo scene of the picking environments: the Panda of the robots layer with its
parallel-jaw hand or the five-finger hand of :mod:`clothlab.robots.hand`, a table or a belt,
one object; compiled once per object, belt and gripper, and cached.

The belt (seed ``004_4cf5b7ae640a24f4.txt``: panels driven at one target speed) is a long
slab on a slide joint whose velocity servo holds the belt speed, so objects ride on it by
friction, as on a real belt; it is 2 m long, enough for any episode at the speeds allowed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from clothlab.tasks.pick_objects import PickObject, bottle_slabs

ROBOT = "panda"
PREFIX = "panda/"
#: Height of the belt's surface above the table [m] and its half extents [m].
BELT_TOP = 0.01
BELT_HALF = (1.0, 0.15, 0.005)
BELT_MASS = 100.0
#: Fingertip pad centres in the finger frames [m] (the Panda finger is 54 mm long).
FINGERTIP = (0.0, 0.0, 0.045)
#: Largest opening of the Panda hand [m] (two fingers of 4 cm stroke).
MAX_OPENING = 0.08
#: Grippers: the Panda's parallel jaw, or the five-finger hand on the Panda's flange.
GRIPPERS = ("jaw", "hand")
#: Fingertips and grip commands of each gripper.
FINGERTIPS = {"jaw": 2, "hand": 5}
GRIP_COMMANDS = {"jaw": 1, "hand": 5}


@dataclass(frozen=True)
class SceneIndex:
    """Where things live in a compiled pick model (the same for every object).

    Attributes:
        gripper: ``"jaw"`` or ``"hand"``.
        arm_qpos: ``qpos`` (= ``qvel``) indices of the 7 arm joints.
        finger_qpos: ``qpos`` indices of the finger joints (jaw: its two slides; hand: its
            eleven hinges).
        arm_ctrl: Actuator indices of the arm servos.
        finger_ctrl: Actuator indices of the gripper's servos (jaw: 2, hand: 5).
        finger_home: The gripper servos' targets at home (open), shape (len(finger_ctrl),).
        grip_matrix: The gripper's observed state from its joint positions,
            ``grip = grip_matrix @ qpos[finger_qpos]``, shape (G, len(finger_qpos)) (jaw: the
            opening [m], G = 1; hand: the five actuated coordinates [rad], G = 5).
        lower, upper: Arm joint limits [rad], shape (7,).
        tcp_site: Site between the fingertips (z: approach direction).
        tip_sites: The fingertip sites (jaw: 2; hand: 5, thumb first).
        object_body: Body id of the object (-1 without one).
        object_qpos: First ``qpos`` index of the object's free joint (7 numbers; -1).
        object_dof: First ``qvel`` index of the free joint (6 numbers; -1).
        belt_qpos: ``qpos`` index of the belt's slide joint (-1 without a belt).
        belt_dof: ``qvel`` index of the belt (-1 without a belt).
        belt_ctrl: Actuator of the belt (-1 without a belt).
        home: The robot's home configuration (example configuration, hand open), shape (nq,).
    """

    gripper: str
    arm_qpos: np.ndarray
    finger_qpos: np.ndarray
    arm_ctrl: np.ndarray
    finger_ctrl: np.ndarray
    finger_home: np.ndarray
    grip_matrix: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tcp_site: int
    tip_sites: tuple[int, ...]
    object_body: int
    object_qpos: int
    object_dof: int
    belt_qpos: int
    belt_dof: int
    belt_ctrl: int
    home: np.ndarray


@cache
def _default_exclusions() -> tuple[tuple[str, str], ...]:
    from clothlab.robots.scene import RobotScene

    return tuple(RobotScene(ROBOT, max_obstacles=0).default_exclusions)


def _arm_robot(gripper: str):
    """The Panda of the robots layer; for the five-finger hand without its own hand (the
    TCP site ``arm_tcp`` then sits on the flange, :data:`clothlab.robots.hand.TCP_DEPTH`
    along the approach)."""
    from clothlab.robots.hand import TCP_DEPTH
    from clothlab.robots.models import robot_spec

    robot = robot_spec(ROBOT)
    if gripper == "jaw":
        return robot
    arm = replace(
        robot.arms[0],
        flange="panda_link8",
        finger_joints=(),
        drop_links=("panda_hand",),
        tcp_offset=(0.0, 0.0, TCP_DEPTH),
        cloth_links=("panda_link7",),
    )
    return replace(robot, arms=(arm,))


def _add_object(world, obj: PickObject) -> None:
    import mujoco

    body = world.worldbody.add_body(name="object", pos=[0, 0, 0.5])
    body.add_freejoint(name="object_free")
    common = {
        "contype": 1,
        "conaffinity": 3,
        # Torsional and rolling friction (condim 6): a fruit on a belt does not roll forever.
        "condim": 6,
        "friction": [obj.friction, 0.005, 0.002],
        "rgba": [0.95, 0.8, 0.1, 1.0] if obj.shape != "bottle" else [0.5, 0.8, 0.9, 1.0],
    }
    lying = [np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0]  # cylinder axis z -> x
    sx, sy, sz = obj.size
    if obj.shape == "ellipsoid":
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_ELLIPSOID, size=[sx, sy, sz], mass=obj.mass, **common
        )
    elif obj.shape == "box":
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[sx, sy, sz], mass=obj.mass, **common)
    elif obj.shape == "cylinder":
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[sy, sx, 0],
            quat=lying,
            mass=obj.mass,
            **common,
        )
    elif obj.shape == "capsule":
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[sy, max(sx - sy, 0.001), 0],
            quat=lying,
            mass=obj.mass,
            **common,
        )
    else:
        slabs = bottle_slabs(obj)
        for k, vertices in enumerate(slabs):
            mesh = world.add_mesh(name=f"object_slab_{k}")
            mesh.uservert = vertices.astype(np.float64).ravel().tolist()
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=f"object_slab_{k}",
                mass=obj.mass / len(slabs),
                **common,
            )


def _add_belt(world) -> None:
    import mujoco

    hx, hy, hz = BELT_HALF
    belt = world.worldbody.add_body(name="belt", pos=[0, 0, BELT_TOP - hz])
    belt.add_joint(name="belt_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    belt.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, hz],
        mass=BELT_MASS,
        contype=0,
        conaffinity=1,
        friction=[1.0, 0.01, 0.0001],
        rgba=[0.15, 0.15, 0.15, 1.0],
    )
    servo = world.add_actuator(
        name="belt_drive", target="belt_slide", trntype=mujoco.mjtTrn.mjTRN_JOINT
    )
    servo.set_to_velocity(kv=100.0 * BELT_MASS)


@cache
def pick_model(obj: PickObject | None, conveyor: bool, timestep: float, gripper: str = "jaw"):
    """The compiled scene with ``obj`` (cached per object, belt, step and gripper); ``None``:
    no rigid object (the textile task's cloth lives in clothlab's solver).

    Returns:
        ``(mujoco.MjModel, SceneIndex)``.
    """
    import mujoco

    from clothlab.robots.scene import build_spec

    if gripper not in GRIPPERS:
        raise ValueError(f"gripper must be one of {GRIPPERS}, got {gripper!r}")
    world = build_spec(_arm_robot(gripper), max_obstacles=0)
    world.modelname = f"clothlab_pick_{obj.name if obj is not None else 'textile'}"
    world.option.timestep = timestep
    # Elliptic friction cones and a high impedance ratio keep a pinched object from creeping
    # out of the jaw (MuJoCo's documented recommendation for grasping).
    world.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    world.option.impratio = 5.0
    bodies = {body.name for body in world.bodies}
    for first, second in _default_exclusions():
        if first in bodies and second in bodies:
            world.add_exclude(bodyname1=first, bodyname2=second)
    # Only the hand and fingers collide: the links above stay far from the table in this
    # workspace, and mesh contacts of seven links cost more than the grasp itself.
    for geom in world.geoms:
        body = geom.parent.name if hasattr(geom, "parent") else ""
        if body.startswith(PREFIX) and not body.endswith(("hand", "finger", "hand_tcp")):
            geom.contype = geom.conaffinity = 0
    if gripper == "jaw":
        for side, k in (("left", 0), ("right", 1)):
            world.body(f"{PREFIX}panda_{side}finger").add_site(name=f"tip_{k}", pos=list(FINGERTIP))
    else:
        from clothlab.robots.hand import add_five_finger_hand

        add_five_finger_hand(world, f"{PREFIX}panda_link8")
    if conveyor:
        _add_belt(world)
    if obj is not None:
        _add_object(world, obj)
    model = world.compile()
    return model, _index(model, conveyor, obj is not None, gripper)


def _gripper_index(model, gripper: str, actuator: dict[str, int]) -> dict:
    """The gripper's joints, servos, observed state and fingertips in a compiled model."""
    if gripper == "jaw":
        fingers = [model.joint(f"{PREFIX}panda_finger_joint{i}") for i in (1, 2)]
        return {
            "finger_qpos": np.array([j.qposadr[0] for j in fingers]),
            "finger_ctrl": np.array(
                [actuator[f"{PREFIX}panda_finger_joint{i}_servo"] for i in (1, 2)]
            ),
            "finger_home": np.full(2, MAX_OPENING / 2),
            "grip_matrix": np.ones((1, 2)),
            "tip_sites": (model.site("tip_0").id, model.site("tip_1").id),
            "open_qpos": np.full(2, MAX_OPENING / 2),
        }
    from clothlab.robots.hand import ACTUATORS, FINGERS, OPEN_TARGETS, PROXIMAL_RANGE

    joints = [j for j in range(model.njnt) if model.joint(j).name.startswith("hand5_")]
    column = {model.joint(j).name: k for k, j in enumerate(joints)}
    grip = np.zeros((len(ACTUATORS), len(joints)))
    grip[0, column["hand5_thumb_opposition"]] = 1.0
    for row, group in enumerate(("thumb", "index", "middle", "ring_little"), start=1):
        tendon = model.tendon(f"hand5_{group}_tendon").id
        first = model.tendon_adr[tendon]
        for w in range(first, first + model.tendon_num[tendon]):
            name = model.joint(model.wrap_objid[w]).name
            grip[row, column[name]] = model.wrap_prm[w]
    return {
        "finger_qpos": np.array([model.jnt_qposadr[j] for j in joints]),
        "finger_ctrl": np.array([actuator[f"hand5_{name}_servo"] for name in ACTUATORS]),
        "finger_home": OPEN_TARGETS.copy(),
        "grip_matrix": grip,
        "tip_sites": tuple(model.site(f"hand5_{f}_tip").id for f in FINGERS),
        # Open: proximal joints spread (the open targets), distal straight, thumb centred.
        "open_qpos": np.array(
            [
                PROXIMAL_RANGE[0] if model.joint(j).name.endswith("proximal_joint") else 0.0
                for j in joints
            ]
        ),
    }


def _index(model, conveyor: bool, with_object: bool, gripper: str) -> SceneIndex:
    import mujoco

    arm = [model.joint(f"{PREFIX}panda_joint{i}") for i in range(1, 8)]
    actuator = {model.actuator(i).name: i for i in range(model.nu)}
    grip = _gripper_index(model, gripper, actuator)
    free = model.joint("object_free") if with_object else None
    home = model.qpos0.copy()
    from clothlab.robots.models import PANDA_EXAMPLE

    for joint, value in zip(arm, PANDA_EXAMPLE, strict=True):
        home[joint.qposadr[0]] = value
    home[grip["finger_qpos"]] = grip.pop("open_qpos")
    belt = model.joint("belt_slide") if conveyor else None
    del mujoco
    return SceneIndex(
        gripper=gripper,
        arm_qpos=np.array([j.qposadr[0] for j in arm]),
        arm_ctrl=np.array([actuator[f"{PREFIX}panda_joint{i}_servo"] for i in range(1, 8)]),
        lower=np.array([j.range[0] for j in arm]),
        upper=np.array([j.range[1] for j in arm]),
        tcp_site=model.site(f"{PREFIX}arm_tcp").id,
        **grip,
        object_body=model.body("object").id if with_object else -1,
        object_qpos=int(free.qposadr[0]) if free is not None else -1,
        object_dof=int(free.dofadr[0]) if free is not None else -1,
        belt_qpos=int(belt.qposadr[0]) if belt is not None else -1,
        belt_dof=int(belt.dofadr[0]) if belt is not None else -1,
        belt_ctrl=actuator["belt_drive"] if conveyor else -1,
        home=home,
    )


def surface_height(conveyor: bool) -> float:
    """Height of the surface objects rest on [m]."""
    return BELT_TOP if conveyor else 0.0
