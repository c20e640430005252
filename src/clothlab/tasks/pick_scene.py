"""The MuJoCo scene of the picking environments: the Panda of the robots layer, a table or a
belt, one object; compiled once per object and cached.

The belt (seed ``004_4cf5b7ae640a24f4.txt``: panels driven at one target speed) is a long
slab on a slide joint whose velocity servo holds the belt speed, so objects ride on it by
friction, as on a real belt; it is 2 m long, enough for any episode at the speeds allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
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


@dataclass(frozen=True)
class SceneIndex:
    """Where things live in a compiled pick model (the same for every object).

    Attributes:
        arm_qpos: ``qpos`` (= ``qvel``) indices of the 7 arm joints.
        finger_qpos: ``qpos`` indices of the two finger joints.
        arm_ctrl: Actuator indices of the arm servos.
        finger_ctrl: Actuator indices of the finger servos.
        lower, upper: Arm joint limits [rad], shape (7,).
        tcp_site: Site between the fingertips (z: approach direction).
        tip_sites: The two fingertip sites.
        object_body: Body id of the object (-1 without one).
        object_qpos: First ``qpos`` index of the object's free joint (7 numbers; -1).
        object_dof: First ``qvel`` index of the free joint (6 numbers; -1).
        belt_qpos: ``qpos`` index of the belt's slide joint (-1 without a belt).
        belt_dof: ``qvel`` index of the belt (-1 without a belt).
        belt_ctrl: Actuator of the belt (-1 without a belt).
        home: The robot's home configuration (example configuration, hand open), shape (nq,).
    """

    arm_qpos: np.ndarray
    finger_qpos: np.ndarray
    arm_ctrl: np.ndarray
    finger_ctrl: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tcp_site: int
    tip_sites: tuple[int, int]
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
def pick_model(obj: PickObject | None, conveyor: bool, timestep: float):
    """The compiled scene with ``obj`` (cached per object, belt and step); ``None``: no rigid
    object (the textile task's cloth lives in clothlab's solver).

    Returns:
        ``(mujoco.MjModel, SceneIndex)``.
    """
    import mujoco

    from clothlab.robots.models import robot_spec
    from clothlab.robots.scene import build_spec

    world = build_spec(robot_spec(ROBOT), max_obstacles=0)
    world.modelname = f"clothlab_pick_{obj.name if obj is not None else 'textile'}"
    world.option.timestep = timestep
    # Elliptic friction cones and a high impedance ratio keep a pinched object from creeping
    # out of the jaw (MuJoCo's documented recommendation for grasping).
    world.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    world.option.impratio = 5.0
    for first, second in _default_exclusions():
        world.add_exclude(bodyname1=first, bodyname2=second)
    # Only the hand and fingers collide: the links above stay far from the table in this
    # workspace, and mesh contacts of seven links cost more than the grasp itself.
    for geom in world.geoms:
        body = geom.parent.name if hasattr(geom, "parent") else ""
        if body.startswith(PREFIX) and not body.endswith(("hand", "finger", "hand_tcp")):
            geom.contype = geom.conaffinity = 0
    for side, k in (("left", 0), ("right", 1)):
        world.body(f"{PREFIX}panda_{side}finger").add_site(name=f"tip_{k}", pos=list(FINGERTIP))
    if conveyor:
        _add_belt(world)
    if obj is not None:
        _add_object(world, obj)
    model = world.compile()
    return model, _index(model, conveyor, obj is not None)


def _index(model, conveyor: bool, with_object: bool) -> SceneIndex:
    import mujoco

    arm = [model.joint(f"{PREFIX}panda_joint{i}") for i in range(1, 8)]
    fingers = [model.joint(f"{PREFIX}panda_finger_joint{i}") for i in (1, 2)]
    actuator = {model.actuator(i).name: i for i in range(model.nu)}
    free = model.joint("object_free") if with_object else None
    home = model.qpos0.copy()
    from clothlab.robots.models import PANDA_EXAMPLE

    for joint, value in zip(arm, PANDA_EXAMPLE, strict=True):
        home[joint.qposadr[0]] = value
    for joint in fingers:
        home[joint.qposadr[0]] = MAX_OPENING / 2
    belt = model.joint("belt_slide") if conveyor else None
    del mujoco
    return SceneIndex(
        arm_qpos=np.array([j.qposadr[0] for j in arm]),
        finger_qpos=np.array([j.qposadr[0] for j in fingers]),
        arm_ctrl=np.array([actuator[f"{PREFIX}panda_joint{i}_servo"] for i in range(1, 8)]),
        finger_ctrl=np.array([actuator[f"{PREFIX}panda_finger_joint{i}_servo"] for i in (1, 2)]),
        lower=np.array([j.range[0] for j in arm]),
        upper=np.array([j.range[1] for j in arm]),
        tcp_site=model.site(f"{PREFIX}arm_tcp").id,
        tip_sites=(model.site("tip_0").id, model.site("tip_1").id),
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
