"""``ClothSim``: a batch of independent cloths on tables, with grippers and colliders."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from clothlab.cloth.mesh import ClothMesh, build_mesh
from clothlab.cloth.spec import ClothSpec, Material
from clothlab.sim import batch
from clothlab.sim import layout as K
from clothlab.sim.bundles import Colliders, State, Topology, empty_scratch
from clothlab.sim.colliders import Collider, pack_colliders
from clothlab.sim.config import SimConfig
from clothlab.sim.grippers import GripperSpec
from clothlab.sim.gripping import GrippingMixin
from clothlab.sim.packing import pack_materials, settings_vector
from clothlab.sim.topology import build_topology
from clothlab.sim.validation import as_env_ids, broadcast_array, check_array

DIVERGENCE_REASONS = {
    K.OK: "",
    K.NOT_FINITE: "non-finite positions or velocities",
    K.TOO_FAST: "a particle exceeded max_speed",
    K.OVERSTRETCHED: "an edge exceeded max_strain",
    K.PENETRATED: "a particle ended a frame below the table or inside a collider",
    K.LAYERS_CROSSED: "cloth layers passed through each other",
}


class ClothSim(GrippingMixin):
    """``num_envs`` independent copies of one cloth mesh, stepped together in one kernel call.

    State is flat struct-of-arrays, batched over environments: positions and velocities have
    shape (num_envs, num_particles, 3). Environments may differ in material and size (domain
    randomization) but share the mesh topology.

    Args:
        cloth: Cloth spec, or a mesh built from one.
        num_envs: Number of independent environments.
        config: Solver settings.
        grippers: Number of default grippers, or one :class:`GripperSpec` per gripper.
        colliders: Rigid colliders present in every environment.
        materials: One material for all environments, one per environment, or ``None`` for the
            cloth spec's material.
        scales: Size factor of the cloth per environment (or one for all) [-].
        table_height: Height of the table plane [m].
    """

    def __init__(
        self,
        cloth: ClothSpec | ClothMesh,
        num_envs: int = 1,
        *,
        config: SimConfig | None = None,
        grippers: int | Sequence[GripperSpec] = 2,
        colliders: Sequence[Collider] = (),
        materials: Material | Sequence[Material] | None = None,
        scales: float | Sequence[float] | None = None,
        table_height: float = 0.0,
    ) -> None:
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.mesh = cloth if isinstance(cloth, ClothMesh) else build_mesh(cloth)
        self.config = config or SimConfig()
        self.num_envs = int(num_envs)
        if isinstance(grippers, int):
            if grippers < 0:
                raise ValueError(f"grippers must be >= 0, got {grippers}")
            grippers = [GripperSpec()] * grippers
        self.gripper_specs = tuple(grippers)
        self.colliders = tuple(colliders)
        self._topology = build_topology(self.mesh)
        self._materials = self._per_env_materials(materials)
        self._scales = self._per_env_scales(scales)
        self._allocate()
        self.set_table(height=table_height)
        self.reset()

    # ----------------------------------------------------------------------------- setup
    def _per_env_materials(self, materials) -> list[Material]:
        if materials is None:
            return [self.mesh.spec.material] * self.num_envs
        if isinstance(materials, Material):
            return [materials] * self.num_envs
        materials = list(materials)
        if len(materials) != self.num_envs or not all(isinstance(m, Material) for m in materials):
            raise ValueError(f"materials must be a Material or {self.num_envs} Materials")
        return materials

    def _per_env_scales(self, scales) -> np.ndarray:
        values = np.ones(self.num_envs) if scales is None else np.asarray(scales, dtype=float)
        values = np.broadcast_to(values, (self.num_envs,)).copy() if values.ndim == 0 else values
        if (
            values.shape != (self.num_envs,)
            or not np.all(np.isfinite(values))
            or np.any(values <= 0)
        ):
            raise ValueError(f"scales must be one positive number or {self.num_envs} of them")
        return values

    def _allocate(self) -> None:
        e, p, mesh, topo = self.num_envs, self.mesh.num_particles, self.mesh, self._topology
        g, c = len(self.gripper_specs), len(topo.pairs)
        self._inv_mass, self._params = pack_materials(
            mesh, self._materials, self._scales, self.config
        )
        self._rest_uv = mesh.rest_positions[None] * self._scales[:, None, None]
        self._rest_length = topo.rest_lengths[None] * self._scales[:, None]
        self._x = np.zeros((e, p, 3))
        self._v = np.zeros((e, p, 3))
        self._attached_to = np.full((e, p), -1, dtype=np.int32)
        self._attach_offset = np.zeros((e, p, 3))
        self._tether_anchors = np.full((e, g), -1, dtype=np.int64)
        self._tether_lengths = np.zeros((e, g, p))
        self._geodesic_cache: dict[int, np.ndarray] = {}
        self._grip0 = np.zeros((e, g, 3))
        self._grip1 = np.zeros((e, g, 3))
        self._pinched_to = np.full((e, p), -1, dtype=np.int32)
        self._pinch_frame = np.repeat(np.eye(3)[None, None], e, axis=0).repeat(g, axis=1)
        self._pinch_box = np.zeros((e, g, 3))
        self._pinch_grip = np.zeros((e, g, 2))
        types, shapes, positions, rotations, frictions = pack_colliders(self.colliders)
        self._col_types, self._col_friction = types, frictions
        self._col_shapes = np.repeat(shapes[None], e, axis=0)
        self._col_pos0 = np.repeat(positions[None], e, axis=0)
        self._col_pos1 = self._col_pos0.copy()
        self._col_rot = np.repeat(rotations[None], e, axis=0)
        self._status = np.zeros(e, dtype=np.int32)
        self._diagnostics = np.zeros((e, K.NUM_DIAGNOSTICS))
        self._reaction = np.zeros((e, g + len(self.colliders), 3))
        self._settings = settings_vector(self.config)
        max_pairs = self.config.max_pairs_per_particle * p
        self._scratch = empty_scratch(e, p, c, max_pairs, topo.bend_band.shape[1])
        self._grasped = np.zeros((e, g), dtype=np.int64)
        self.frame = 0
        # Views of the arrays above, in the bundles the kernel takes; updates stay in place.
        self._state = State(
            self._x,
            self._v,
            self._inv_mass,
            self._rest_uv,
            self._rest_length,
            self._attached_to,
            self._attach_offset,
            self._tether_anchors,
            self._tether_lengths,
            self._grip0,
            self._grip1,
            self._params,
            self._status,
            self._diagnostics,
            self._reaction,
            self._pinched_to,
            self._pinch_frame,
            self._pinch_box,
            self._pinch_grip,
        )
        self._kernel_topology = Topology(
            topo.pairs,
            topo.kinds,
            int(topo.num_edges),
            mesh.triangles,
            topo.bend_quads,
            topo.bend_weights,
            topo.bend_order,
            np.argsort(topo.bend_order),
            topo.bend_band,
        )
        self._colliders = Colliders(
            self._col_types,
            self._col_shapes,
            self._col_pos0,
            self._col_pos1,
            self._col_rot,
            self._col_friction,
        )

    # ----------------------------------------------------------------------------- state
    @property
    def num_particles(self) -> int:
        return self.mesh.num_particles

    @property
    def num_grippers(self) -> int:
        return len(self.gripper_specs)

    @property
    def positions(self) -> np.ndarray:
        """Particle positions [m], shape (num_envs, num_particles, 3) (a copy)."""
        return self._x.copy()

    @property
    def velocities(self) -> np.ndarray:
        """Particle velocities [m/s], shape (num_envs, num_particles, 3) (a copy)."""
        return self._v.copy()

    @property
    def scales(self) -> np.ndarray:
        """Size factor per environment, shape (num_envs,)."""
        return self._scales.copy()

    @property
    def rest_positions(self) -> np.ndarray:
        """Flat rest positions per environment [m], shape (num_envs, num_particles, 2)."""
        return self._rest_uv.copy()

    @property
    def flat_areas(self) -> np.ndarray:
        """Area of the flat cloth per environment [m^2], shape (num_envs,)."""
        return self.mesh.area * self._scales**2

    @property
    def table_heights(self) -> np.ndarray:
        """Table height per environment [m], shape (num_envs,)."""
        return self._params[:, K.TABLE_HEIGHT].copy()

    @property
    def thickness(self) -> np.ndarray:
        """Cloth thickness per environment [m], shape (num_envs,)."""
        return 2.0 * self._params[:, K.CONTACT_OFFSET]

    @property
    def diverged(self) -> np.ndarray:
        """Whether each environment diverged and is frozen until reset, shape (num_envs,)."""
        return self._status != K.OK

    @property
    def divergence_reasons(self) -> list[str]:
        """Why each environment diverged ('' where it did not)."""
        return [DIVERGENCE_REASONS[int(s)] for s in self._status]

    @property
    def peak_strain(self) -> np.ndarray:
        """Largest edge strain at the end of the last frame, shape (num_envs,) [-]."""
        return self._diagnostics[:, K.MAX_STRAIN].copy()

    @property
    def gripper_forces(self) -> np.ndarray:
        """Force the cloth exerts on each gripper, averaged over the last frame [N], shape
        (num_envs, num_grippers, 3): the pull of the constraints and long-range attachments on
        the held particles, plus the weight of the held particles themselves (their inertia
        is not counted). A cloth hanging still from one gripper reads ``m g``; the tension a
        towel held by two grippers carries is the horizontal part."""
        g = len(self.gripper_specs)
        pull = self._reaction[:, :g] / self.config.frame_dt
        masses = np.where(self._inv_mass > 0, 1.0 / np.maximum(self._inv_mass, 1e-300), 0.0)
        weight = np.zeros_like(pull)
        gravity = np.asarray(self.config.gravity)
        for gripper in range(g):
            held = (self._attached_to == gripper) & (self._inv_mass > 0)
            weight[:, gripper] = (masses * held).sum(axis=1)[:, None] * gravity
        return pull + weight

    @property
    def collider_forces(self) -> np.ndarray:
        """Force the cloth exerts on each collider, averaged over the last frame [N], shape
        (num_envs, num_colliders, 3) (a finger pressing down on a cloth reads an upward
        force)."""
        return self._reaction[:, len(self.gripper_specs) :] / self.config.frame_dt

    @property
    def self_contacts(self) -> np.ndarray:
        """Self-contact pairs in contact in the last substep of the last frame, shape
        (num_envs,)."""
        return self._diagnostics[:, K.SELF_CONTACTS].astype(np.int64)

    @property
    def limiter_work(self) -> np.ndarray:
        """How hard the strain limiter worked in the last frame: sweeps over the edges and
        edges corrected, each per substep, shape (num_envs, 2). A cloth at rest on a table
        needs one sweep and no correction; every sweep costs a pass over all edges."""
        return self._diagnostics[:, [K.LIMITER_SWEEPS, K.LIMITER_CORRECTIONS]].copy()

    @property
    def layer_crossings(self) -> np.ndarray:
        """Vertices found behind a triangle of another layer (inside its outline) at the end of
        the last frame, shape (num_envs,); persisting crossings mark an environment diverged
        (``SimConfig.crossing_patience``)."""
        return self._diagnostics[:, K.INVERSIONS].astype(np.int64)

    @property
    def overstretched_frames(self) -> np.ndarray:
        """Frames since the last reset whose peak edge strain exceeded
        ``config.strain_warning``, shape (num_envs,)."""
        return self._scratch.counters[:, K.STRAINED_FRAMES].copy()

    @property
    def max_penetration(self) -> np.ndarray:
        """Deepest penetration of a particle into the table or a collider's body at the end
        of the last frame [m], shape (num_envs,) (measured when there are colliders)."""
        return self._diagnostics[:, K.MAX_PENETRATION].copy()

    def flat_positions(
        self,
        height: float | None = None,
        yaw: float | np.ndarray = 0.0,
        center: Sequence[float] | np.ndarray = (0.0, 0.0),
    ) -> np.ndarray:
        """The flat rest shape lying on the table, front side up.

        Args:
            height: Height of the particles [m]; default: resting on the table.
            yaw: Rotation about z per environment or for all [rad].
            center: Where the cloth centroid goes, shape (2,) or (num_envs, 2) [m].

        Returns:
            Positions [m], shape (num_envs, num_particles, 3).
        """
        yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (self.num_envs,))
        center = np.broadcast_to(np.asarray(center, dtype=float), (self.num_envs, 2))
        cos, sin = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        u, v = self._rest_uv[..., 0], self._rest_uv[..., 1]
        out = np.empty((self.num_envs, self.num_particles, 3))
        out[..., 0] = cos * u - sin * v + center[:, :1]
        out[..., 1] = sin * u + cos * v + center[:, 1:]
        if height is None:
            out[..., 2] = (self._params[:, K.TABLE_HEIGHT] + self._params[:, K.CONTACT_OFFSET])[
                :, None
            ]
        else:
            out[..., 2] = height
        return out

    def reset(
        self,
        positions: np.ndarray | None = None,
        velocities: np.ndarray | None = None,
        env_ids: Sequence[int] | np.ndarray | None = None,
    ) -> None:
        """Sets the state of some environments, opens their grippers and clears divergence.

        Args:
            positions: New positions [m], shape (len(env_ids), num_particles, 3); default: flat
                on the table.
            velocities: New velocities [m/s], same shape; default: zero.
            env_ids: Environments to reset; default: all.
        """
        ids = as_env_ids(env_ids, self.num_envs)
        shape = (len(ids), self.num_particles, 3)
        if positions is None:
            positions = self.flat_positions()[ids]
        positions = check_array("positions", positions, shape)
        velocities = (
            np.zeros(shape) if velocities is None else check_array("velocities", velocities, shape)
        )
        self._x[ids] = positions
        self._v[ids] = velocities
        self._attached_to[ids] = -1
        self._grasped[ids] = 0
        self._pinched_to[ids] = -1
        self._pinch_grip[ids] = 0.0
        self._tether_anchors[ids] = -1
        self._status[ids] = K.OK
        self._diagnostics[ids] = 0.0
        counters = self._scratch.counters
        counters[ids, K.NEEDS_REBUILD] = 1
        counters[ids, K.PAIRS_DROPPED] = 0
        counters[ids, K.CROSSED_FRAMES] = 0
        counters[ids, K.STRAINED_FRAMES] = 0
        # grippers wait above the cloth centroid
        centroid = positions.mean(axis=1)
        self._grip0[ids] = centroid[:, None, :] + np.array([0.0, 0.0, 0.3])
        self._grip1[ids] = self._grip0[ids]

    def set_scales(
        self, scales: float | Sequence[float] | np.ndarray, env_ids: Sequence[int] | None = None
    ) -> None:
        """Changes the cloth size of some environments (per-episode size randomization).

        Their rest shape, masses and self-collision distances follow the new size, and their
        state is reset to the flat cloth on the table; the other environments are untouched.

        Args:
            scales: Size factor for each of ``env_ids``, scalar or shape (len(env_ids),).
            env_ids: Environments to change; default: all.
        """
        self.set_cloth(scales=scales, env_ids=env_ids)

    def set_cloth(
        self,
        scales: float | Sequence[float] | np.ndarray | None = None,
        materials: Material | Sequence[Material] | None = None,
        env_ids: Sequence[int] | None = None,
    ) -> None:
        """Changes the size and/or material of some environments' cloths (domain
        randomization per episode); their state is reset to the flat cloth on the table.

        Args:
            scales: Size factor for each of ``env_ids``, scalar or shape (len(env_ids),);
                ``None`` keeps the current sizes.
            materials: One material for all of ``env_ids`` or one each; ``None`` keeps them.
            env_ids: Environments to change; default: all.
        """
        ids = as_env_ids(env_ids, self.num_envs)
        values = self._scales.copy()
        if scales is not None:
            new = np.broadcast_to(np.asarray(scales, dtype=float), (len(ids),))
            if not np.all(np.isfinite(new)) or np.any(new <= 0):
                raise ValueError(f"scales must be positive finite numbers, got {new}")
            values[ids] = new
        chosen = list(self._materials)
        if materials is not None:
            given = [materials] * len(ids) if isinstance(materials, Material) else list(materials)
            if len(given) != len(ids) or not all(isinstance(m, Material) for m in given):
                raise ValueError(f"materials must be a Material or {len(ids)} Materials")
            for env, material in zip(ids, given, strict=True):
                chosen[env] = material
        inv_mass, params = pack_materials(self.mesh, chosen, values, self.config)
        self._scales, self._materials = values, chosen
        self._inv_mass[ids] = inv_mass[ids]
        columns = np.array(K.MATERIAL_COLUMNS)
        self._params[np.ix_(ids, columns)] = params[np.ix_(ids, columns)]
        self._rest_uv[ids] = self.mesh.rest_positions[None] * values[ids, None, None]
        self._rest_length[ids] = self._topology.rest_lengths[None] * values[ids, None]
        self.reset(env_ids=ids)

    @property
    def materials(self) -> tuple[Material, ...]:
        """The material of each environment's cloth."""
        return tuple(self._materials)

    def set_table(
        self,
        height: float | np.ndarray | None = None,
        belt_velocity: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Sets the table height [m] and the surface velocity of a conveyor belt [m/s].

        Args:
            height: Scalar or shape (num_envs,).
            belt_velocity: In-plane surface velocity, shape (2,) or (num_envs, 2); zero is a
                table.
        """
        if height is not None:
            self._params[:, K.TABLE_HEIGHT] = broadcast_array("height", height, (self.num_envs,))
        if belt_velocity is not None:
            belt = broadcast_array("belt_velocity", belt_velocity, (self.num_envs, 2))
            self._params[:, K.BELT_VX] = belt[:, 0]
            self._params[:, K.BELT_VY] = belt[:, 1]

    def set_wind(self, velocity: Sequence[float] | np.ndarray) -> None:
        """Sets the velocity of the air [m/s], shape (3,) or (num_envs, 3); zero is still air."""
        wind = broadcast_array("velocity", velocity, (self.num_envs, 3))
        self._params[:, K.AIR_VX] = wind[:, 0]
        self._params[:, K.AIR_VY] = wind[:, 1]
        self._params[:, K.AIR_VZ] = wind[:, 2]

    # ----------------------------------------------------------------------------- colliders
    def set_collider_targets(
        self, positions: np.ndarray, rotations: np.ndarray | None = None
    ) -> None:
        """Collider centres [m], shape (num_envs, num_colliders, 3), reached at the end of the
        next :meth:`step`; rotations (num_envs, num_colliders, 3, 3) apply at once."""
        self._col_pos1[:] = check_array("positions", positions, self._col_pos1.shape)
        if rotations is not None:
            self._col_rot[:] = check_array("rotations", rotations, self._col_rot.shape)

    def teleport_colliders(
        self, positions: np.ndarray, rotations: np.ndarray | None = None, env_ids=None
    ) -> None:
        """Places the colliders of ``env_ids`` at once (no sweep through the cloth): centres
        [m], shape (len(env_ids), num_colliders, 3), rotations (len(env_ids), K, 3, 3)."""
        ids = as_env_ids(env_ids, self.num_envs)
        shape = (len(ids),) + self._col_pos0.shape[1:]
        positions = check_array("positions", positions, shape)
        self._col_pos0[ids] = positions
        self._col_pos1[ids] = positions
        if rotations is not None:
            self._col_rot[ids] = check_array("rotations", rotations, shape + (3,))

    # ----------------------------------------------------------------------------- stepping
    def step(self, frames: int = 1, env_mask: np.ndarray | None = None) -> None:
        """Advances environments by ``frames`` frames of ``config.frame_dt`` seconds.

        Grippers and colliders move linearly to their targets over the call. Environments
        that diverge are rolled back to their last good frame and frozen; see
        :attr:`diverged`.

        Args:
            frames: Number of frames.
            env_mask: Environments to advance, shape (num_envs,); the others (finished
                episodes waiting for a reset, say) cost nothing and do not change.
        """
        if int(frames) != frames or frames < 1:
            raise ValueError(f"frames must be a positive integer, got {frames!r}")
        run = (
            np.ones(self.num_envs, dtype=np.bool_)
            if env_mask is None
            else np.asarray(env_mask, dtype=np.bool_)
        )
        if run.shape != (self.num_envs,):
            raise ValueError(f"env_mask must have shape ({self.num_envs},), got {run.shape}")
        batch.advance(
            run,
            int(frames),
            self._state,
            self._kernel_topology,
            self._colliders,
            self._scratch,
            self._settings,
        )
        self._grip0[run] = self._grip1[run]
        self._col_pos0[run] = self._col_pos1[run]
        self._grip1[~run] = self._grip0[~run]
        self._col_pos1[~run] = self._col_pos0[~run]
        self.frame += int(frames)

    # ----------------------------------------------------------------------------- queries
    def edge_strain(self) -> np.ndarray:
        """Largest stretch/shear edge strain now, per environment, shape (num_envs,) [-]."""
        pairs = self._topology.pairs
        rest = self._rest_length
        lengths = np.linalg.norm(self._x[:, pairs[:, 0]] - self._x[:, pairs[:, 1]], axis=2)
        return ((lengths - rest) / rest).max(axis=1)

    def nearest_particle_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance from query points to the nearest cloth particle [m].

        Args:
            points: Query points [m], shape (num_envs, Q, 3).

        Returns:
            Distances [m], shape (num_envs, Q).
        """
        points = check_array("points", points, (self.num_envs, None, 3))
        d_sq = np.sum((self._x[:, None, :, :] - points[:, :, None, :]) ** 2, axis=3)
        return np.sqrt(d_sq.min(axis=2))

    def surface_height(self, points_xy: np.ndarray, radius: float) -> np.ndarray:
        """Height of the top of the cloth (or table) under query points [m].

        Args:
            points_xy: Query points [m], shape (num_envs, Q, 2).
            radius: Horizontal search radius [m].

        Returns:
            Heights [m], shape (num_envs, Q): the highest cloth surface within ``radius``, or
            the table where there is no cloth.
        """
        points_xy = check_array("points_xy", points_xy, (self.num_envs, None, 2))
        d_sq = np.sum((self._x[:, None, :, :2] - points_xy[:, :, None, :]) ** 2, axis=3)
        top = np.where(d_sq < radius**2, self._x[:, None, :, 2], -np.inf).max(axis=2)
        offset = self._params[:, K.CONTACT_OFFSET]
        table = self._params[:, K.TABLE_HEIGHT]
        return np.maximum(top + offset[:, None], table[:, None])
