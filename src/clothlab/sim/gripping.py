"""The grippers of :class:`clothlab.sim.ClothSim`: moving, closing, clamping, opening.

A mixin, so that the simulator's module stays about its state and stepping; it reads and
writes the arrays ``ClothSim._allocate`` creates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from clothlab.sim import layout as K
from clothlab.sim.grippers import grasp_particles
from clothlab.sim.pinch import PINCH_FORCE, PINCH_FRICTION, update_pinch_members
from clothlab.sim.validation import as_env_ids, as_gripper_mask, check_array


@dataclass(frozen=True, eq=False)
class EnvSnapshot:
    """The full state of one environment of a simulator, to continue it elsewhere.

    Attributes:
        positions: Particle positions [m], shape (P, 3).
        velocities: Particle velocities [m/s], shape (P, 3).
        grippers: Fingertip positions [m], shape (G, 3).
        attached_to: Gripper holding each particle or -1, shape (P,).
        attach_offset: Held particles' offsets from their fingertip [m], shape (P, 3).
        grasped: Particles held per gripper, shape (G,).
        tether_anchors: Long-range attachment anchor per gripper or -1, shape (G,).
        tether_lengths: Long-range attachment lengths per gripper [m], shape (G, P).
        scale: Cloth size factor [-].
        material: Cloth material.
    """

    positions: np.ndarray
    velocities: np.ndarray
    grippers: np.ndarray
    attached_to: np.ndarray
    attach_offset: np.ndarray
    grasped: np.ndarray
    tether_anchors: np.ndarray
    tether_lengths: np.ndarray
    scale: float
    material: object


class GrippingMixin:
    """Gripper methods of :class:`clothlab.sim.ClothSim`."""

    def snapshot(self, env: int) -> EnvSnapshot:
        """The state of environment ``env`` (copies), for :meth:`restore`."""
        if not 0 <= int(env) < self.num_envs:
            raise ValueError(f"env must lie in [0, {self.num_envs}), got {env}")
        if self._status[env] != K.OK:
            raise ValueError(f"environment {env} diverged; its state cannot be continued")
        if np.any(self._pinch_grip[env, :, PINCH_FORCE] > 0):
            raise ValueError(
                f"environment {env} has a closed sliding pinch; open it before a snapshot"
            )
        e = int(env)
        return EnvSnapshot(
            self._x[e].copy(),
            self._v[e].copy(),
            self._grip0[e].copy(),
            self._attached_to[e].copy(),
            self._attach_offset[e].copy(),
            self._grasped[e].copy(),
            self._tether_anchors[e].copy(),
            self._tether_lengths[e].copy(),
            float(self._scales[e]),
            self._materials[e],
        )

    def restore(self, snapshot: EnvSnapshot, env_ids: Sequence[int] | np.ndarray) -> None:
        """Continues ``snapshot`` in environments ``env_ids`` (same mesh and gripper count):
        size, material, particles, grippers and what they hold."""
        ids = np.asarray(env_ids, dtype=np.int64)
        if snapshot.positions.shape != (self.num_particles, 3) or snapshot.grippers.shape != (
            self.num_grippers,
            3,
        ):
            raise ValueError(
                "snapshot is of another mesh or gripper count: positions "
                f"{snapshot.positions.shape}, grippers {snapshot.grippers.shape}"
            )
        self.set_cloth(scales=snapshot.scale, materials=snapshot.material, env_ids=ids)
        n = len(ids)
        self.reset(
            np.repeat(snapshot.positions[None], n, axis=0),
            np.repeat(snapshot.velocities[None], n, axis=0),
            env_ids=ids,
        )
        self._grip0[ids] = snapshot.grippers
        self._grip1[ids] = snapshot.grippers
        self._attached_to[ids] = snapshot.attached_to
        self._attach_offset[ids] = snapshot.attach_offset
        self._grasped[ids] = snapshot.grasped
        self._tether_anchors[ids] = snapshot.tether_anchors
        self._tether_lengths[ids] = snapshot.tether_lengths

    @property
    def gripper_positions(self) -> np.ndarray:
        """Fingertip positions [m], shape (num_envs, num_grippers, 3) (a copy)."""
        return self._grip0.copy()

    @property
    def grasped_counts(self) -> np.ndarray:
        """Particles held by each gripper, shape (num_envs, num_grippers); 0 = empty grasp."""
        return self._grasped.copy()

    @property
    def attachments(self) -> np.ndarray:
        """Gripper holding each particle or -1, shape (num_envs, num_particles) (a copy)."""
        return self._attached_to.copy()

    def set_gripper_targets(self, targets: np.ndarray) -> None:
        """Fingertip positions [m] that the next :meth:`step` call reaches at its end, moving
        linearly, shape (num_envs, num_grippers, 3)."""
        self._grip1[:] = check_array("targets", targets, self._grip1.shape)

    def teleport_grippers(self, positions: np.ndarray) -> None:
        """Places open grippers instantly [m], shape (num_envs, num_grippers, 3).

        Raises:
            ValueError: If a gripper that holds cloth would be teleported.
        """
        positions = check_array("positions", positions, self._grip0.shape)
        holding = (self._grasped > 0) | (self._pinch_grip[..., PINCH_FORCE] > 0)
        moved = np.any(positions != self._grip0, axis=2) & holding
        if np.any(moved):
            raise ValueError("cannot teleport a gripper that holds cloth; move it with step()")
        self._grip0[:] = positions
        self._grip1[:] = positions

    def clamp(self, gripper: int, particles: np.ndarray) -> None:
        """Holds chosen particles rigidly in a gripper, as a clamp or a weighted bar does.

        Unlike :meth:`close_grippers` the held set is given, not found within reach: a strip
        under the weight bar of a cantilever tester, a hem sewn to a frame. The particles then
        move with the gripper; :meth:`open_grippers` releases them.

        Args:
            gripper: Index of the gripper.
            particles: Which particles it holds, boolean shape (num_envs, num_particles).
        """
        if not 0 <= int(gripper) < self.num_grippers:
            raise ValueError(f"gripper must lie in [0, {self.num_grippers}), got {gripper}")
        mask = np.asarray(particles)
        if mask.dtype != bool or mask.shape != (self.num_envs, self.num_particles):
            raise ValueError(
                f"particles must be a boolean mask of shape ({self.num_envs}, "
                f"{self.num_particles}), got {mask.dtype} {mask.shape}"
            )
        g = int(gripper)
        for e in range(self.num_envs):
            chosen = mask[e] & (self._attached_to[e] < 0)
            self._attached_to[e, chosen] = g
            self._attach_offset[e, chosen] = self._x[e, chosen] - self._grip0[e, g]
            self._grasped[e, g] += int(chosen.sum())

    def close_grippers(
        self,
        grippers: np.ndarray | Sequence[int] | int | None = None,
        *,
        top_layer_only: bool | None = None,
        layers: int | None = None,
    ) -> np.ndarray:
        """Closes grippers where they are, grasping the particles within reach.

        Args:
            grippers: Gripper index for all environments, a list of indices, or a boolean mask
                of shape (num_envs, num_grippers); default: all grippers.
            top_layer_only: Overrides the grippers' :class:`GripperSpec` for this grasp:
                ``False`` pinches everything in reach (a whole folded stack).
            layers: Overrides the number of layers a top-layer pinch takes from the top.

        Returns:
            Particles grasped by each gripper, shape (num_envs, num_grippers); a gripper that
            closed on nothing reports 0.
        """
        if layers is not None and (int(layers) != layers or layers < 1):
            raise ValueError(f"layers must be an integer >= 1, got {layers!r}")
        mask = as_gripper_mask(grippers, self.num_envs, self.num_grippers)
        for e, g in zip(*np.nonzero(mask), strict=True):
            if self._grasped[e, g] > 0 or self._status[e] != K.OK:
                continue
            spec = self.gripper_specs[g]
            by_layer = spec.top_layer_only if top_layer_only is None else bool(top_layer_only)
            count, seed = grasp_particles(
                self._x[e],
                self._rest_uv[e],
                self._attached_to[e],
                self._attach_offset[e],
                self._grip0[e, g],
                int(g),
                spec.radius,
                (spec.layers if layers is None else int(layers)) if by_layer else 0,
                spec.layer_reach * spec.radius * max(1.0, float(self._scales[e])),
            )
            self._grasped[e, g] = count
            if count > 0:
                self._tether_anchors[e, g] = seed
                self._tether_lengths[e, g] = self._geodesic(seed) * self._scales[e]
        return self._grasped.copy()

    def _geodesic(self, source: int) -> np.ndarray:
        if source not in self._geodesic_cache:
            self._geodesic_cache[source] = self.mesh.geodesic_distances(source)
        return self._geodesic_cache[source]

    def open_grippers(self, grippers: np.ndarray | Sequence[int] | int | None = None) -> None:
        """Releases what the selected grippers hold (same selection as :meth:`close_grippers`)."""
        mask = as_gripper_mask(grippers, self.num_envs, self.num_grippers)
        for e, g in zip(*np.nonzero(mask), strict=True):
            self._attached_to[e][self._attached_to[e] == g] = -1
            self._grasped[e, g] = 0
            self._tether_anchors[e, g] = -1
            self._pinched_to[e][self._pinched_to[e] == g] = -1
            self._pinch_grip[e, g] = 0.0

    def close_pinch(
        self,
        gripper: int,
        rotation: np.ndarray,
        half_extents: Sequence[float],
        friction: float,
        force: float,
        env_ids: Sequence[int] | np.ndarray | None = None,
    ) -> np.ndarray:
        """Closes a gripper as a friction-limited sliding pinch (:mod:`clothlab.sim.pinch`).

        The cloth inside the box between the pads is pressed flat between them and held by
        Coulomb friction up to ``friction * force`` in all; pulled harder, it slides
        through. Particles leave the pinch every frame as the gripper moves (with
        :meth:`set_gripper_targets`), and enter it only next to cloth it holds (fabric
        sliding in, not another layer); :meth:`open_grippers` opens it.

        Args:
            gripper: Index of the gripper; it must hold nothing.
            rotation: World-from-pads rotation, columns ``u, v, n`` (``n`` the pads' normal),
                shape (3, 3).
            half_extents: Half size of the region the pads squeeze along ``u, v, n`` [m]:
                the pads' size plus about half the mesh spacing along ``u`` and ``v`` (so
                that a coarse mesh always has a vertex between them), and along ``n`` the
                fingers' half thickness (cloth there would be inside a finger; the fingers
                are not colliders, so the squeeze pushes it between the pads instead).
            friction: Friction coefficient of pads on cloth [-].
            force: Grip force pressing the pads together [N].
            env_ids: Environments; default: all.

        Returns:
            Particles pinched now per environment, shape (len(env_ids),).
        """
        if not 0 <= int(gripper) < self.num_grippers:
            raise ValueError(f"gripper must lie in [0, {self.num_grippers}), got {gripper}")
        rotation = check_array("rotation", rotation, (3, 3))
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6):
            raise ValueError("rotation must be orthonormal (columns u, v, n of the pads)")
        extents = check_array("half_extents", half_extents, (3,))
        if np.any(extents <= 0):
            raise ValueError(f"half_extents must be positive [m], got {extents.tolist()}")
        for name, value in (("friction", friction), ("force", force)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        ids = as_env_ids(env_ids, self.num_envs)
        g = int(gripper)
        if np.any(self._grasped[ids, g] > 0):
            raise ValueError(f"gripper {g} already holds cloth; open it before pinching")
        counts = np.zeros(self.num_grippers, dtype=np.int64)
        pinched = np.zeros(len(ids), dtype=np.int64)
        for n, e in enumerate(ids):
            self._pinch_frame[e, g] = rotation
            self._pinch_box[e, g] = extents
            self._pinch_grip[e, g, PINCH_FRICTION] = float(friction)
            self._pinch_grip[e, g, PINCH_FORCE] = float(force)
            update_pinch_members(
                self._x[e],
                self._attached_to[e],
                self._pinched_to[e],
                self._grip0[e],
                self._pinch_frame[e],
                self._pinch_box[e],
                self._pinch_grip[e],
                counts,
                self._topology.pairs,
                g,
            )
            pinched[n] = counts[g]
        return pinched

    @property
    def pinched(self) -> np.ndarray:
        """Sliding pinch holding each particle at the start of the last frame or -1, shape
        (num_envs, num_particles) (a copy)."""
        return self._pinched_to.copy()

    @property
    def pinched_counts(self) -> np.ndarray:
        """Particles each sliding pinch held at the start of the last frame, shape
        (num_envs, num_grippers); 0 where a pinch holds nothing or none is closed."""
        counts = np.zeros((self.num_envs, self.num_grippers), dtype=np.int64)
        for g in range(self.num_grippers):
            counts[:, g] = (self._pinched_to == g).sum(axis=1)
        return counts
