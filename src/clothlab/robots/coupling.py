"""Arms and cloth stepped together: TCPs drive pinch grippers, links become cloth colliders.

Every frame, each environment's joint commands move towards their targets (each joint at
most ``max_speed * frame_dt`` per frame) and MuJoCo steps the arms (one ``MjData`` per
environment, ``frame_dt / timestep`` steps): a position servo per joint, gravity compensated,
with contacts against the table and between the arms (``arms="kinematic"`` instead sets the
joints to the commands, ideal servos). The cloth does not push the arms back (industrial
arms track position commands; its pull is what the wrist force reads). Each arm's TCP
becomes the target of one clothlab pinch gripper, and the collision geoms of the links near
the cloth (fingers, palm, wrist) become oriented boxes the cloth collides with (each geom's
bounding box in its own frame). Then one :meth:`ClothSim.step` advances all environments'
cloths in one solver call.

The wrist force of an arm (:meth:`ArmClothScene.wrist_forces`) is what the cloth does to it:
the pull on the particles its gripper holds (plus their weight) and the contact forces on its
colliders, which is what a guarded descent (seed ``001_b15a5bf560fb09e7.txt``) and a
"stretch until tension > 2 N" (ICRA 2024 unfolding protocol) read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from clothlab.cloth.spec import ClothSpec
from clothlab.robots.models import RobotSpec
from clothlab.robots.scene import RobotScene
from clothlab.sim import Box, ClothSim, GripperSpec, SimConfig

#: Contact stiffness of the robot against the table and the cloth on it [N/m]: the arms are
#: kinematic (nothing stops them), so the push of a support on a finger is read as a spring on
#: the penetration depth, like a compliant finger pad (5 N per millimetre). A built gripper's
#: fingertips press on the top of the cloth (its thickness included) where there is cloth.
CONTACT_STIFFNESS = 5000.0
_BOX_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
#: Joint targets this close beyond a limit are clipped to it [rad or m].
LIMIT_SLACK = 1e-3
#: Cloth within this many thicknesses above the table counts as lying on it (a folded stack).
STACK_LAYERS = 10


@dataclass(frozen=True)
class LinkCollider:
    """A robot collision geom followed by a cloth box collider.

    Attributes:
        arm: Arm the geom belongs to.
        geom: MuJoCo geom id.
        center: Bounding-box centre in the geom frame [m], shape (3,).
        half_extents: Bounding-box half extents [m], shape (3,).
    """

    arm: str
    geom: int
    center: np.ndarray
    half_extents: np.ndarray


def link_colliders(scene: RobotScene, minimum_half_extent: float = 0.004) -> list[LinkCollider]:
    """The cloth colliders of every arm: geoms of its ``cloth_links`` and built gripper."""
    model, found = scene.model, []
    for name, arm in scene.arms.items():
        prefix = model.site(arm.tcp_site).name.removesuffix(f"{arm.spec.name}_tcp")
        bodies = [prefix + b for b in arm.spec.cloth_links]
        if arm.spec.gripper is not None:
            g = arm.spec.name
            bodies += [f"{prefix}{g}_palm", f"{prefix}{g}_finger_left", f"{prefix}{g}_finger_right"]
        for body in bodies:
            body_id = model.body(body).id
            for geom in np.nonzero(model.geom_bodyid == body_id)[0]:
                center, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
                found.append(
                    LinkCollider(
                        name, int(geom), center.copy(), np.maximum(half, minimum_half_extent)
                    )
                )
    return found


class ArmClothScene:
    """A batch of robot-and-cloth environments.

    Args:
        robot: Registered robot name, spec, or a built :class:`RobotScene`.
        cloth: The cloth (on the table, ``z = 0``, centred at the origin).
        num_envs: Environments (each with its own arm state and cloth).
        sim_config: Cloth solver settings.
        gripper: Pinch gripper spec used for every TCP (reach, layers).
        arms: ``"dynamic"``: MuJoCo steps the arms' position servos (the table stops a
            finger); ``"kinematic"``: the joints follow the commands exactly (faster, nothing
            stops the arm; the table's push is then read as a pad spring on the depth).
    """

    def __init__(
        self,
        robot: str | RobotSpec | RobotScene,
        cloth: ClothSpec,
        num_envs: int = 1,
        sim_config: SimConfig | None = None,
        gripper: GripperSpec | None = None,
        arms: str = "dynamic",
    ) -> None:
        if arms not in ("dynamic", "kinematic"):
            raise ValueError(f"arms must be 'dynamic' or 'kinematic', got {arms!r}")
        self.dynamic = arms == "dynamic"
        # No obstacle spheres unless the caller builds the scene: they would only lengthen
        # MuJoCo's broad phase every step.
        self.robot = robot if isinstance(robot, RobotScene) else RobotScene(robot, 0)
        self.arm_names = tuple(self.robot.arms)
        self.colliders = link_colliders(self.robot)
        self._collider_geoms = np.array([c.geom for c in self.colliders], dtype=np.int64)
        self._collider_centres = np.array([c.center for c in self.colliders]).reshape(-1, 3)
        self.num_envs = int(num_envs)
        model = self.robot.model
        self.datas = [mujoco.MjData(model) for _ in range(self.num_envs)]
        #: Where :meth:`reset_arms` puts the joints, shape (nq,) (the example configuration;
        #: a task may change it, e.g. to tilt a head camera).
        self.rest_configuration = self.robot.example_configuration()
        self.q = np.tile(self.rest_configuration, (self.num_envs, 1))
        self.q_target = self.q.copy()
        self.command = self.q.copy()
        self._servo_qpos = model.jnt_qposadr[model.actuator_trnid[:, 0]]
        arm_speeds = np.full(model.nq, np.inf)
        for arm in self.robot.arms.values():
            arm_speeds[arm.qpos] = arm.spec.max_speed
        self.max_speed = arm_speeds
        self._geom_arm = _geom_arms(self.robot)
        self._table = model.geom("table").id
        self._fingers = [
            k
            for k, c in enumerate(self.colliders)
            if "_finger_" in model.body(model.geom_bodyid[c.geom]).name
            and model.body(model.geom_bodyid[c.geom])
            .name.split("/")[-1]
            .startswith(tuple(f"{a.spec.name}_finger_" for a in self.robot.arms.values()))
        ]
        self.fingertip_geoms = {self.colliders[k].geom for k in self._fingers}
        self._reset_arms()
        positions, rotations = self.collider_poses()
        boxes = [
            Box(tuple(c.half_extents), tuple(positions[0, k]), tuple(rotations[0, k].ravel()))
            for k, c in enumerate(self.colliders)
        ]
        self.sim = ClothSim(
            cloth,
            self.num_envs,
            config=sim_config,
            grippers=[gripper or GripperSpec()] * len(self.arm_names),
            colliders=boxes,
        )
        self.sim.teleport_grippers(self.tcp_positions())
        self.sim.set_collider_targets(positions, rotations)

    # ------------------------------------------------------------------ arm state
    def _reset_arms(self) -> None:
        """Every environment's arms at rest at ``self.q``, servos holding there."""
        model = self.robot.model
        for data, q in zip(self.datas, self.q, strict=True):
            data.qpos[:] = q
            data.qvel[:] = 0.0
            data.ctrl[:] = q[self._servo_qpos]
            mujoco.mj_forward(model, data)

    def reset_arms(self, env_ids: np.ndarray) -> None:
        """The arms of ``env_ids`` back at the example configuration, at rest; their
        grippers open (the cloth is left as it is: reset it, then bring the open grippers to
        the TCPs with ``sim.teleport_grippers(tcp_positions())``)."""
        ids = np.asarray(env_ids, dtype=np.int64)
        rest = self.rest_configuration
        self.q[ids] = rest
        self.q_target[ids] = rest
        self.command[ids] = rest
        model = self.robot.model
        for e in ids:
            data = self.datas[e]
            data.qpos[:] = rest
            data.qvel[:] = 0.0
            data.ctrl[:] = rest[self._servo_qpos]
            mujoco.mj_forward(model, data)
        mask = np.zeros((self.num_envs, len(self.arm_names)), dtype=bool)
        mask[ids] = True
        self.sim.open_grippers(mask)
        self._place_colliders(ids)

    def _place_colliders(self, ids: np.ndarray) -> None:
        """The link colliders of ``ids`` where the links are now (no sweep from before)."""
        positions, rotations = self.collider_poses()
        self.sim.teleport_colliders(positions[ids], rotations[ids], env_ids=ids)

    def set_configuration(self, q: np.ndarray, env_ids: np.ndarray) -> None:
        """Puts the joints of ``env_ids`` at ``q`` [rad or m], shape (len(env_ids), nq), at
        rest, commands and targets there too (a task's start pose; the cloth is not moved)."""
        ids = np.asarray(env_ids, dtype=np.int64)
        q = np.asarray(q, dtype=float)
        if q.shape != (len(ids), self.robot.model.nq) or not np.all(np.isfinite(q)):
            raise ValueError(
                f"q must be finite with shape ({len(ids)}, {self.robot.model.nq}), got {q.shape}"
            )
        model = self.robot.model
        for e, row in zip(ids, q, strict=True):
            self.q[e] = self.q_target[e] = self.command[e] = row
            data = self.datas[e]
            data.qpos[:] = row
            data.qvel[:] = 0.0
            data.ctrl[:] = row[self._servo_qpos]
            mujoco.mj_forward(model, data)
        self._place_colliders(ids)

    def _advance_arms(self, run: np.ndarray) -> None:
        """One frame of the arms of the environments ``run`` (shape (E,)) towards their
        commands."""
        model, dt = self.robot.model, self.sim.config.frame_dt
        limit = self.max_speed * dt
        step = np.clip(self.q_target - self.command, -limit, limit)
        self.command = self.command + np.where(run[:, None], step, 0.0)
        if not self.dynamic:
            for e in np.flatnonzero(run):
                self.q[e] = self.command[e]
                self.datas[e].qpos[:] = self.q[e]
                mujoco.mj_kinematics(model, self.datas[e])
            return
        steps = max(1, int(round(dt / model.opt.timestep)))
        for e in np.flatnonzero(run):
            data = self.datas[e]
            data.ctrl[:] = self.command[e, self._servo_qpos]
            for _ in range(steps):
                mujoco.mj_step(model, data)
            mujoco.mj_kinematics(model, data)  # link poses of the final state
            self.q[e] = data.qpos

    def tcp_positions(self) -> np.ndarray:
        """TCP positions of every arm [m], shape (num_envs, num_arms, 3)."""
        sites = [self.robot.arm(a).tcp_site for a in self.arm_names]
        return np.stack([d.site_xpos[sites] for d in self.datas])

    def collider_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres [m], shape (num_envs, K, 3), and rotations, shape (num_envs, K, 3, 3), of
        the link colliders now."""
        rotations = np.stack([d.geom_xmat[self._collider_geoms] for d in self.datas])
        rotations = rotations.reshape(self.num_envs, -1, 3, 3)
        centres = np.stack([d.geom_xpos[self._collider_geoms] for d in self.datas])
        positions = centres + np.einsum("ekij,kj->eki", rotations, self._collider_centres)
        return positions, rotations

    def set_joint_targets(self, targets: np.ndarray) -> None:
        """Joint position commands, shape (nq,) or (num_envs, nq) [rad or m]."""
        targets = np.asarray(targets, dtype=float)
        nq = self.robot.model.nq
        targets = (
            np.broadcast_to(targets, (self.num_envs, nq)) if targets.shape == (nq,) else targets
        )
        if targets.shape != (self.num_envs, nq):
            raise ValueError(f"targets must have shape ({nq},) or ({self.num_envs}, {nq})")
        if not np.all(np.isfinite(targets)):
            raise ValueError("joint targets contain NaN or infinite values")
        lower, upper = self.robot.model.jnt_range[:, 0], self.robot.model.jnt_range[:, 1]
        limited = self.robot.model.jnt_limited.astype(bool)
        addresses = self.robot.model.jnt_qposadr
        targets = targets.copy()
        for j in np.nonzero(limited)[0]:
            column = targets[:, addresses[j]]
            # A servo holds a joint within a hair of its limit: clip that, refuse the rest.
            if np.any(column < lower[j] - LIMIT_SLACK) or np.any(column > upper[j] + LIMIT_SLACK):
                name = self.robot.model.joint(j).name
                raise ValueError(
                    f"joint target of {name} outside its limits [{lower[j]:.3f}, {upper[j]:.3f}]"
                )
            targets[:, addresses[j]] = np.clip(column, lower[j], upper[j])
        self.q_target = targets

    # ------------------------------------------------------------------ stepping
    def step(self, frames: int = 1, env_mask: np.ndarray | None = None) -> None:
        """Advances arms and cloth by ``frames`` frames of the cloth's frame time; only the
        environments of ``env_mask`` (shape (E,); default all) move, the others wait as they
        are (so an environment's rollout does not depend on what the others do)."""
        run = np.ones(self.num_envs, dtype=bool) if env_mask is None else np.asarray(env_mask)
        if run.shape != (self.num_envs,):
            raise ValueError(f"env_mask must have shape ({self.num_envs},), got {run.shape}")
        for _ in range(int(frames)):
            self._advance_arms(run.astype(bool))
            self.sim.set_gripper_targets(self.tcp_positions())
            positions, rotations = self.collider_poses()
            self.sim.set_collider_targets(positions, rotations)
            self.sim.step(1, env_mask=run)

    def close(self, arm: str, layers: int | None = None) -> np.ndarray:
        """Closes an arm's gripper on the cloth at its TCP; particles grasped per env."""
        index = self._arm_index(arm)
        return self.sim.close_grippers(index, layers=layers)[:, index]

    def open(self, arm: str) -> None:
        """Opens an arm's gripper."""
        self.sim.open_grippers(self._arm_index(arm))

    def _arm_index(self, arm: str) -> int:
        if arm not in self.arm_names:
            raise KeyError(f"no arm {arm!r}; arms: {list(self.arm_names)}")
        return self.arm_names.index(arm)

    # ------------------------------------------------------------------ sensing
    def wrist_forces(self) -> np.ndarray:
        """Force on each arm's wrist [N], shape (num_envs, num_arms, 3): the cloth's pull on
        its gripper and on its link colliders over the last frame, and the push of the table
        and of the cloth's surface on its links (:data:`CONTACT_STIFFNESS` times the depth)."""
        forces = self.sim.gripper_forces.copy()
        contact = self.sim.collider_forces
        for k, collider in enumerate(self.colliders):
            forces[:, self._arm_index(collider.arm)] += contact[:, k]
        forces += self.table_forces() + self.fingertip_forces()
        return forces

    def fingertip_forces(self) -> np.ndarray:
        """The push of the cloth's top surface (or the table) on the fingertips of built
        grippers [N], shape (num_envs, num_arms, 3): the stiffness times how far each
        fingertip's lowest corner is below the surface under it."""
        forces = np.zeros((self.num_envs, len(self.arm_names), 3))
        if not self._fingers:
            return forces
        positions, rotations = self.collider_poses()
        lowest, centres = [], []
        for k in self._fingers:
            half = self.colliders[k].half_extents
            world = positions[:, k, None, :] + np.einsum(
                "eij,cj->eci", rotations[:, k], _BOX_CORNERS * half
            )
            lowest.append(world[..., 2].min(axis=1))
            centres.append(positions[:, k, :2])
        radius = float(min(self.colliders[k].half_extents.max() for k in self._fingers))
        surface = self._free_surface(np.stack(centres, axis=1), radius)
        depth = np.maximum(surface - np.stack(lowest, axis=1), 0.0)
        for column, k in enumerate(self._fingers):
            arm = self._arm_index(self.colliders[k].arm)
            forces[:, arm, 2] += CONTACT_STIFFNESS * depth[:, column]
        return forces

    def _free_surface(self, points_xy: np.ndarray, radius: float) -> np.ndarray:
        """Top of the cloth lying on the table (free particles at most :data:`STACK_LAYERS`
        thicknesses above it, thickness included) or of the table under query points [m],
        shape (num_envs, Q). Held or hanging cloth is no support to press on."""
        x = self.sim.positions
        lying = (
            x[..., 2] - self.sim.table_heights[:, None]
            <= STACK_LAYERS * self.sim.thickness[:, None]
        )
        free = (self.sim.attachments < 0) & lying
        d_sq = np.sum((x[:, None, :, :2] - points_xy[:, :, None, :]) ** 2, axis=3)
        near = (d_sq < radius**2) & free[:, None, :]
        top = np.where(near, x[:, None, :, 2], -np.inf).max(axis=2)
        half_thickness = 0.5 * self.sim.thickness[:, None]
        if self.dynamic:  # MuJoCo's contact with the table is read in table_forces
            return top + half_thickness
        return np.maximum(top + half_thickness, self.sim.table_heights[:, None])

    def table_forces(self) -> np.ndarray:
        """The table's push on each arm [N], shape (num_envs, num_arms, 3): with dynamic arms
        MuJoCo's contact forces of the last step; with kinematic arms, per robot geom
        touching the table, the stiffness times its deepest contact point's depth (MuJoCo
        reports several points per touching pair; summing them would count the depth twice)."""
        model = self.robot.model
        forces = np.zeros((self.num_envs, len(self.arm_names), 3))
        if self.dynamic:
            wrench = np.zeros(6)
            for e, data in enumerate(self.datas):
                for index, contact in enumerate(data.contact[: data.ncon]):
                    if self._table not in (contact.geom1, contact.geom2):
                        continue
                    robot_geom = int(
                        contact.geom2 if contact.geom1 == self._table else contact.geom1
                    )
                    if self._geom_arm[robot_geom] < 0:
                        continue
                    mujoco.mj_contactForce(model, data, index, wrench)
                    # The contact frame's rows are the normal (geom1 -> geom2) and tangents;
                    # the force acts on geom2 along it.
                    force = np.asarray(contact.frame).reshape(3, 3).T @ wrench[:3]
                    sign = 1.0 if contact.geom2 == robot_geom else -1.0
                    forces[e, self._geom_arm[robot_geom]] += sign * force
            return forces
        for e, data in enumerate(self.datas):
            mujoco.mj_collision(model, data)
            deepest: dict[int, tuple[float, np.ndarray]] = {}
            for contact in data.contact[: data.ncon]:
                if contact.dist >= 0 or self._table not in (contact.geom1, contact.geom2):
                    continue
                robot_geom = int(contact.geom2 if contact.geom1 == self._table else contact.geom1)
                if robot_geom in self.fingertip_geoms:
                    continue  # fingertips read the surface in fingertip_forces
                # MuJoCo's normal points from geom1 to geom2: the table pushes along it.
                sign = 1.0 if contact.geom2 == robot_geom else -1.0
                depth = -float(contact.dist)
                if self._geom_arm[robot_geom] >= 0 and depth > deepest.get(robot_geom, (0.0,))[0]:
                    deepest[robot_geom] = (depth, sign * np.asarray(contact.frame[:3]))
            for geom, (depth, normal) in deepest.items():
                forces[e, self._geom_arm[geom]] += CONTACT_STIFFNESS * depth * normal
        return forces


def _geom_arms(scene: RobotScene) -> np.ndarray:
    """Index of the arm each geom belongs to (its body lies below the arm's first joint), or
    -1, shape (ngeom,)."""
    model = scene.model
    owner = np.full(model.nbody, -1)
    for index, arm in enumerate(scene.arms.values()):
        root = model.jnt_bodyid[model.dof_jntid[arm.dofs[0]]]
        for body in range(model.nbody):
            ancestor = body
            while ancestor > 0 and ancestor != root:
                ancestor = model.body_parentid[ancestor]
            if ancestor == root:
                owner[body] = index
    return owner[model.geom_bodyid]


__all__: Sequence[str] = ("ArmClothScene", "LinkCollider", "link_colliders")
