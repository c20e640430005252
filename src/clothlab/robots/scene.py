"""Robot scenes built in code with ``mujoco.MjSpec``: robots, table, obstacles, cameras.

The world: clothlab's table top is ``z = 0``, the cloth workspace is centred at the origin.
Collision filtering (MuJoCo's contype/conaffinity): robot geoms collide with each other, the
table and the obstacle spheres; the table and obstacles do not collide with each other; a
robot's base does not collide with the world (it stands on the table or the floor). Link
pairs of one robot that touch in the example configuration are excluded, as MoveIt's
"default" collision matrix does (the meshes of neighbouring links overlap at the joints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clothlab.robots.models import ArmSpec, Mount, RobotSpec, robot_spec
from clothlab.robots.urdf import load_urdf

#: Obstacle spheres (the cloth as a cloud of particle spheres) parked here when unused [m].
PARKED = (0.0, 0.0, -10.0)
ROBOT_GROUP, WORLD_GROUP = 1, 2
#: Position servo gains of the joints: stiffness [N m/rad or N/m] and damping ratio [-].
#: Industrial arms track position commands closely; with gravity compensated by MuJoCo
#: (``gravcomp``) the tracking error is a fraction of a degree at the arms' top speeds.
SERVO_STIFFNESS = {"hinge": 3000.0, "slide": 500.0}
SERVO_DAMPING_RATIO = 1.0
#: Reflected rotor inertia added to every driven joint [kg m^2]: it keeps the stiff servos
#: stable at the 1/600 s step.
ARMATURE = 0.1


@dataclass(frozen=True)
class Arm:
    """One arm of a compiled scene: where its joints live in ``qpos`` and its frames.

    Attributes:
        name: ``"arm"``, ``"left"`` or ``"right"``.
        spec: The arm's spec.
        qpos: Indices of its joints in ``qpos``, shape (J,).
        dofs: Indices in ``qvel``, shape (J,).
        lower: Joint lower limits [rad or m], shape (J,).
        upper: Joint upper limits, shape (J,).
        tcp_site: Site id of the tool centre point (z axis: approach direction).
        finger_qpos: ``qpos`` indices of finger joints.
        wrist_body: Body id of the wrist frame.
    """

    name: str
    spec: ArmSpec
    qpos: np.ndarray
    dofs: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tcp_site: int
    finger_qpos: np.ndarray
    wrist_body: int


def _yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def _quat_from_z(axis: tuple[float, float, float]) -> list[float]:
    """Quaternion turning +z onto ``axis`` (unit)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    z = np.array([0.0, 0.0, 1.0])
    cross, dot = np.cross(z, a), float(z @ a)
    if dot < -1.0 + 1e-9:
        return [0.0, 1.0, 0.0, 0.0]
    q = np.array([1.0 + dot, *cross])
    return list(q / np.linalg.norm(q))


def _add_parallel_gripper(spec, arm: ArmSpec) -> None:
    """Palm and two fingers on the flange, the TCP between the fingertips. Each finger slides
    inwards from fully open (joint at 0) by up to half the opening (closed)."""
    import mujoco

    gripper = arm.gripper
    # The gripper's own frame: z along the flange's approach axis.
    flange = spec.body(arm.flange).add_body(
        name=f"{arm.name}_gripper", quat=_quat_from_z(arm.approach_axis)
    )
    palm = flange.add_body(name=f"{arm.name}_palm", pos=[0, 0, gripper.palm_size[2]])
    palm.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(gripper.palm_size), mass=0.6)
    finger_z = gripper.length - gripper.finger_size[2]
    half_open = gripper.max_opening / 2
    bodies = [f"{arm.name}_palm"]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        name = f"{arm.name}_finger_{side}"
        finger = flange.add_body(name=name, pos=[sign * half_open, 0, finger_z])
        finger.add_joint(
            name=f"{name}_joint",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[-sign, 0.0, 0.0],
            range=[0.0, half_open],
        )
        finger.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(gripper.finger_size),
            pos=[sign * gripper.finger_size[0], 0, 0],
            mass=0.1,
        )
        bodies.append(name)
    # The palm and fingers touch by construction (and the fingers each other when closed).
    for i, first in enumerate(bodies):
        for second in bodies[i + 1 :]:
            spec.add_exclude(bodyname1=first, bodyname2=second)
    flange.add_site(name=f"{arm.name}_tcp", pos=[0, 0, gripper.length])


def _load_robot(robot: RobotSpec):
    import mujoco

    drop = [link for arm in robot.arms for link in arm.drop_links]
    spec = load_urdf(robot.description, robot.driven_joints, drop)
    for arm in robot.arms:
        if arm.gripper is not None:
            _add_parallel_gripper(spec, arm)
        else:
            spec.body(arm.flange).add_site(
                name=f"{arm.name}_tcp",
                pos=list(arm.tcp_offset),
                quat=_quat_from_z(arm.approach_axis),
            )
    for name, body, fovy in robot.cameras:
        # ROS optical frames look along +z with y down; MuJoCo cameras look along -z, y up.
        spec.body(body).add_camera(name=name, fovy=fovy, quat=[0.0, 1.0, 0.0, 0.0])
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = ROBOT_GROUP, ROBOT_GROUP | WORLD_GROUP
    del mujoco
    return spec


def _root_body(spec) -> str:
    """Name of the robot's base: the first body below the world."""
    return spec.worldbody.first_body().name


def _add_servos(world) -> None:
    """A position servo on every hinge and slide joint, gravity compensation on every body."""
    import mujoco

    world.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for body in world.bodies:
        body.gravcomp = 1.0
    for joint in world.joints:
        kind = {mujoco.mjtJoint.mjJNT_HINGE: "hinge", mujoco.mjtJoint.mjJNT_SLIDE: "slide"}.get(
            joint.type
        )
        if kind is None:
            continue
        joint.armature = ARMATURE
        servo = world.add_actuator(
            name=f"{joint.name}_servo", target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        stiffness = SERVO_STIFFNESS[kind]
        servo.set_to_position(
            kp=stiffness, kv=2.0 * SERVO_DAMPING_RATIO * float(np.sqrt(stiffness * ARMATURE))
        )


def build_spec(robot: RobotSpec, max_obstacles: int = 64):
    """The scene's :class:`mujoco.MjSpec` (uncompiled): robots with a position servo per
    joint, the table, obstacle spheres, cameras."""
    import mujoco

    world = mujoco.MjSpec()
    world.modelname = f"clothlab_{robot.name}"
    # Four MuJoCo steps per 1/60 s cloth frame: the stiffest servo (3000 N m/rad on a 0.1
    # kg m^2 armature, 173 rad/s) stays well inside the step's stability limit (0.7 < 2).
    world.option.timestep = 1.0 / 240.0
    world.compiler.degree = False
    body = world.worldbody
    body.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(robot.table_half_extents),
        pos=[0, 0, -robot.table_half_extents[2]],
        contype=0,
        conaffinity=ROBOT_GROUP,
        rgba=[0.55, 0.45, 0.35, 1.0],
    )
    body.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    body.add_camera(name="top", pos=[0, 0, 1.3], quat=[1, 0, 0, 0], fovy=60.0)
    body.add_camera(name="side", pos=[0, 1.6, 0.9], xyaxes=[-1, 0, 0, 0, -0.5, 0.87], fovy=50.0)
    obstacles = body.add_body(name="obstacles", mocap=True, pos=list(PARKED))
    for k in range(max_obstacles):
        obstacles.add_geom(
            name=f"obstacle_{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[0.01, 0, 0],
            contype=0,
            conaffinity=ROBOT_GROUP,
            rgba=[0.2, 0.5, 0.9, 0.4],
        )
    for mount in robot.mounts:
        robot_part = _load_robot(robot)
        base = _root_body(robot_part)
        frame = body.add_frame(pos=list(mount.position), quat=_yaw_quat(mount.yaw))
        prefix = _prefix(robot, mount)
        world.attach(robot_part, prefix=prefix, frame=frame)
        world.add_exclude(bodyname1="world", bodyname2=prefix + base)
        world.add_exclude(bodyname1="obstacles", bodyname2=prefix + base)
    _add_servos(world)
    return world


class RobotScene:
    """A compiled robot scene: model, data, arms and collision queries.

    Args:
        robot: Registered robot name or a :class:`RobotSpec`.
        max_obstacles: Capacity of the obstacle sphere cloud.
    """

    def __init__(self, robot: str | RobotSpec, max_obstacles: int = 64) -> None:
        import mujoco

        self.robot = robot_spec(robot) if isinstance(robot, str) else robot
        spec = build_spec(self.robot, max_obstacles)
        self.model = spec.compile()
        self._exclude_default_contacts(spec)
        self.data = mujoco.MjData(self.model)
        self.arms: dict[str, Arm] = {}
        for mount in self.robot.mounts:
            for arm in self.robot.arms:
                name = _arm_name(mount, arm)
                self.arms[name] = self._arm(_prefix(self.robot, mount), name, arm)
        self.obstacle_geoms = np.array(
            [self.model.geom(f"obstacle_{k}").id for k in range(max_obstacles)], dtype=np.int64
        )
        self._probe = mujoco.MjData(self.model)  # collision queries leave self.data alone
        self.data.qpos[:] = self.example_configuration()
        self.forward()

    # ------------------------------------------------------------------ set-up
    def _arm(self, prefix: str, name: str, arm: ArmSpec) -> Arm:
        model = self.model
        joints = [model.joint(prefix + j) for j in arm.joints]
        fingers = list(arm.finger_joints)
        if arm.gripper is not None:
            fingers = [f"{arm.name}_finger_left_joint", f"{arm.name}_finger_right_joint"]
        return Arm(
            name=name,
            spec=arm,
            qpos=np.array([int(j.qposadr[0]) for j in joints]),
            dofs=np.array([int(j.dofadr[0]) for j in joints]),
            lower=np.array([j.range[0] for j in joints]),
            upper=np.array([j.range[1] for j in joints]),
            tcp_site=model.site(f"{prefix}{arm.name}_tcp").id,
            finger_qpos=np.array([int(model.joint(prefix + f).qposadr[0]) for f in fingers]),
            wrist_body=model.body(prefix + (arm.wrist_frame or arm.flange)).id,
        )

    def _exclude_default_contacts(self, spec) -> None:
        """Recompiles with link pairs that touch in the example configuration excluded."""
        import mujoco

        data = mujoco.MjData(self.model)
        data.qpos[:] = self._example_vector(self.model)
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_collision(self.model, data)
        pairs = set()
        for contact in data.contact[: data.ncon]:
            b1 = self.model.geom_bodyid[contact.geom1]
            b2 = self.model.geom_bodyid[contact.geom2]
            if b1 != 0 and b2 != 0 and b1 != self.model.body("obstacles").id:
                first, second = self.model.body(b1).name, self.model.body(b2).name
                # Only links of one mounted robot: two arms touching is a real collision.
                if first.split("/")[0] == second.split("/")[0]:
                    pairs.add((first, second))
        for first, second in sorted(pairs):
            spec.add_exclude(bodyname1=first, bodyname2=second)
        self.default_exclusions = sorted(pairs)
        if pairs:
            self.model = spec.compile()

    def _example_vector(self, model) -> np.ndarray:
        q = model.qpos0.copy()
        for mount in self.robot.mounts:
            for joint, value in self.robot.example:
                q[model.joint(_prefix(self.robot, mount) + joint).qposadr[0]] = value
        return q

    # ------------------------------------------------------------------ state
    def example_configuration(self) -> np.ndarray:
        """The example configuration, shape (nq,)."""
        return self._example_vector(self.model)

    @property
    def configuration(self) -> np.ndarray:
        """Current joint positions, shape (nq,) (a copy)."""
        return self.data.qpos.copy()

    def set_configuration(self, q: np.ndarray) -> None:
        """Sets all joint positions (shape (nq,)) and updates the kinematics."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"configuration must have shape ({self.model.nq},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("configuration contains NaN or infinite values")
        self.data.qpos[:] = q
        self.forward()

    def forward(self) -> None:
        """Kinematics and collision detection for the current ``qpos``."""
        import mujoco

        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)

    def tcp_pose(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """Position [m], shape (3,), and rotation matrix, shape (3, 3), of an arm's TCP."""
        site = self.arm(arm).tcp_site
        return self.data.site_xpos[site].copy(), self.data.site_xmat[site].reshape(3, 3).copy()

    def arm(self, name: str) -> Arm:
        """The arm ``name``; a ``KeyError`` names the scene's arms."""
        if name not in self.arms:
            raise KeyError(f"no arm {name!r} in {self.robot.name}; arms: {sorted(self.arms)}")
        return self.arms[name]

    def group(self, arms: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``qpos`` indices, lower and upper limits of the joints of ``arms`` together."""
        chosen = [self.arm(a) for a in arms]
        return (
            np.concatenate([a.qpos for a in chosen]),
            np.concatenate([a.lower for a in chosen]),
            np.concatenate([a.upper for a in chosen]),
        )

    # ------------------------------------------------------------------ collisions
    def set_obstacles(self, points: np.ndarray, radius: float) -> None:
        """Places obstacle spheres (e.g. cloth particles) [m], shape (K, 3), K <= capacity."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(points) > len(self.obstacle_geoms):
            raise ValueError(
                f"{len(points)} obstacle points exceed the capacity {len(self.obstacle_geoms)}"
            )
        if not (np.all(np.isfinite(points)) and np.isfinite(radius) and radius > 0):
            raise ValueError("obstacle points must be finite and the radius positive")
        offset = np.asarray(PARKED)
        positions = np.zeros((len(self.obstacle_geoms), 3))
        positions[: len(points)] = points - offset
        self.model.geom_pos[self.obstacle_geoms] = positions
        self.model.geom_size[self.obstacle_geoms, 0] = radius
        self.model.geom_rbound[self.obstacle_geoms] = radius
        self.model.geom_conaffinity[self.obstacle_geoms] = 0
        self.model.geom_conaffinity[self.obstacle_geoms[: len(points)]] = ROBOT_GROUP
        self.forward()

    def contacts(self, margin: float = 0.0) -> list[tuple[str, str, float]]:
        """Colliding geom pairs now: (body 1, body 2, signed distance [m]) with distance below
        ``margin``."""
        found = []
        for contact in self.data.contact[: self.data.ncon]:
            if contact.dist < margin:
                b1 = self.model.body(self.model.geom_bodyid[contact.geom1]).name
                b2 = self.model.body(self.model.geom_bodyid[contact.geom2]).name
                found.append((b1, b2, float(contact.dist)))
        return found

    def in_collision(
        self, q: np.ndarray | None = None, touching_table: frozenset[int] = frozenset()
    ) -> bool:
        """Whether configuration ``q`` (default: the current one) has any contact, except
        contacts of the geoms ``touching_table`` (fingertips) with the table. A given ``q`` is
        checked on a separate ``MjData``: the scene's configuration does not change."""
        import mujoco

        data = self.data
        if q is not None:
            q = np.asarray(q, dtype=float)
            if q.shape != (self.model.nq,) or not np.all(np.isfinite(q)):
                raise ValueError(
                    f"configuration must be finite with shape ({self.model.nq},), got {q.shape}"
                )
            data = self._probe
            data.qpos[:] = q
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_collision(self.model, data)
        contacts = data.contact[: data.ncon]
        if not touching_table:
            return bool(np.any(contacts.dist < 0.0))
        table = self.model.geom("table").id
        for contact in contacts:
            if contact.dist >= 0.0:
                continue
            pair = (int(contact.geom1), int(contact.geom2))
            if table in pair and (pair[0] in touching_table or pair[1] in touching_table):
                continue
            return True
        return False


def _prefix(robot: RobotSpec, mount: Mount) -> str:
    """Name prefix of a mounted robot's elements (MuJoCo wants a non-empty one)."""
    return mount.prefix or f"{robot.name}/"


def _arm_name(mount: Mount, arm: ArmSpec) -> str:
    if mount.prefix and arm.name == "arm":
        return mount.prefix.rstrip("/")
    return arm.name
