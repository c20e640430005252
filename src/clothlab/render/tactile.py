"""A simulated infrared (IR) transmission fingertip: what the sensor of seed 003 reads.

One fingertip carries 32 IR LEDs, the facing one 32 photodiodes, each across from an LED, in a
hexagonal grid of columns of 5, 4, 5, 4, 5, 4, 5 cells over about 38 x 30 mm (Proesmans et
al., "Augmenting Off-the-Shelf Grippers with Tactile Sensing", arXiv 2306.05902; seed
``003_6657a2c65b0f0622.txt``, Figure 3). A reading is 8-bit: 255 with nothing between the
fingers, lower where cloth occludes the light, and lower again for every further layer.

The model: each cell's aperture is sampled by a few rays from the LED to its photodiode
(along the fingertips' closing axis); a ray keeps the fraction ``layer_transmission`` of its
light per cloth triangle it crosses within ``reach`` of the sensor's mid-plane, so a cell
half covered by one layer reads ``255 * (1 - 0.5 * (1 - t))`` and one fully behind two layers
``255 * t**2``. Only the cloth's triangles are seen: the fingers are idealized as thin.

The sensor frame: origin at the centre of the pad between the fingertips, ``u`` along the
pad's width (the tracing direction), ``v`` along its height (the dark cluster's position
across the edge is measured along it), ``n`` the closing axis from the LED finger to the
photodiode finger. A pose is a rotation whose columns are ``u``, ``v``, ``n`` in the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Cells per column of the hexagonal grid, left to right along ``u``.
COLUMN_CELLS = (5, 4, 5, 4, 5, 4, 5)
NUM_CELLS = sum(COLUMN_CELLS)
#: A reading with nothing between the fingertips.
OPEN_READING = 255
#: Offset of every ray from its nominal point in the sensor plane [m] (see layers_crossed).
RAY_JITTER = np.array([1.2345e-7, 0.9876e-7])


@dataclass(frozen=True)
class TactileConfig:
    """Geometry and optics of one IR fingertip pair.

    Attributes:
        width: Distance between the outermost columns' centres along ``u`` [m].
        height: Distance between the outermost cells' centres of a 5-cell column along ``v``
            [m].
        aperture_radius: Radius of the region one photodiode sees [m].
        reach: Cloth within this distance of the mid-plane (along ``n``) is between the
            fingertips [m]: about half the opening of a closed gripper plus the cloth's
            thickness.
        layer_transmission: Fraction of the light one cloth layer lets through [-]; a towel
            transmits less than a thin shirt (:func:`layer_transmission_for`).
        noise: Standard deviation of the reading noise [counts of 255]; 0 is noise-free.
        rays_per_cell: Rays sampling each aperture: 1 (its centre) or 7 (centre and a hexagon
            at two thirds of the radius).
    """

    width: float = 0.032
    height: float = 0.024
    aperture_radius: float = 0.002
    reach: float = 0.006
    layer_transmission: float = 0.35
    noise: float = 0.0
    rays_per_cell: int = 7

    def __post_init__(self) -> None:
        for name in ("width", "height", "aperture_radius", "reach"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive length [m], got {value}")
        if not (math.isfinite(self.layer_transmission) and 0 <= self.layer_transmission < 1):
            raise ValueError(
                f"layer_transmission must lie in [0, 1) [-], got {self.layer_transmission}"
            )
        if not (math.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(f"noise must be >= 0 [counts], got {self.noise}")
        if self.rays_per_cell not in (1, 7):
            raise ValueError(f"rays_per_cell must be 1 or 7, got {self.rays_per_cell}")


def layer_transmission_for(areal_density: float) -> float:
    """A layer's IR transmission from its areal density [kg/m^2] (Beer-Lambert in the mass
    of fibre the light crosses, ``exp(-areal_density / 0.25)``: a 0.12 kg/m^2 shirt passes
    0.62 of the light, a 0.4 kg/m^2 towel 0.20). The scale is a model choice, not a
    measurement; it orders fabrics as their weight does."""
    if not (math.isfinite(areal_density) and areal_density > 0):
        raise ValueError(f"areal_density must be positive [kg/m^2], got {areal_density}")
    return float(math.exp(-areal_density / 0.25))


def cell_centres(config: TactileConfig | None = None) -> np.ndarray:
    """Centres of the 32 cells in the sensor plane ``(u, v)`` [m], shape (32, 2), column by
    column from ``-u`` to ``+u``, each column from ``-v`` to ``+v``."""
    config = config or TactileConfig()
    pitch_u = config.width / (len(COLUMN_CELLS) - 1)
    pitch_v = config.height / (max(COLUMN_CELLS) - 1)
    centres = []
    for column, count in enumerate(COLUMN_CELLS):
        u = -0.5 * config.width + column * pitch_u
        for row in range(count):
            centres.append((u, (row - 0.5 * (count - 1)) * pitch_v))
    return np.asarray(centres)


def _ray_offsets(config: TactileConfig) -> np.ndarray:
    if config.rays_per_cell == 1:
        return np.zeros((1, 2))
    angles = np.arange(6) * (math.pi / 3)
    ring = (2.0 / 3.0) * config.aperture_radius * np.stack([np.cos(angles), np.sin(angles)], 1)
    return np.concatenate([np.zeros((1, 2)), ring])


def _check_pose(origin, rotation) -> tuple[np.ndarray, np.ndarray]:
    origin = np.asarray(origin, dtype=float)
    rotation = np.asarray(rotation, dtype=float)
    if origin.shape != (3,) or rotation.shape != (3, 3):
        raise ValueError(
            f"sensor pose must be an origin (3,) and a rotation (3, 3), got {origin.shape} "
            f"and {rotation.shape}"
        )
    if not (np.all(np.isfinite(origin)) and np.all(np.isfinite(rotation))):
        raise ValueError("sensor pose contains NaN or infinite values")
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6):
        raise ValueError("sensor rotation must be orthonormal (columns u, v, n)")
    return origin, rotation


def layers_crossed(positions, triangles, origin, rotation, points_uv, reach: float) -> np.ndarray:
    """Cloth triangles each ray crosses between the fingertips (the geometry of
    :func:`tactile_reading`).

    Args:
        positions: Particle positions [m], shape (P, 3).
        triangles: Mesh triangles, shape (T, 3).
        origin: Sensor origin in the world [m], shape (3,).
        rotation: Columns ``u``, ``v``, ``n`` of the sensor frame in the world, shape (3, 3).
        points_uv: Where the rays pierce the sensor plane ``(u, v)`` [m], shape (R, 2).
        reach: Crossings farther than this from the mid-plane along ``n`` are not counted [m].

    Returns:
        Crossings per ray, shape (R,) int.
    """
    positions = np.asarray(positions, dtype=float)
    triangles = np.asarray(triangles)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise ValueError(f"positions must have shape (P, 3), got {positions.shape}")
    if not np.all(np.isfinite(positions)):
        raise ValueError("positions contain NaN or infinite values")
    if triangles.ndim != 2 or triangles.shape[1] != 3:
        raise ValueError(f"triangles must have shape (T, 3), got {triangles.shape}")
    origin, rotation = _check_pose(origin, rotation)
    local = (positions - origin) @ rotation  # (P, 3): u, v, n of each particle
    corners = local[triangles]  # (T, 3 corners, 3)
    # Why the offset: rays through a mesh vertex or edge would be counted in zero or two
    # triangles by rounding. A cloth grid and the cell grid line up exactly in flat scenes,
    # so the rays are moved by 0.1 micrometre, off any such alignment.
    points_uv = np.asarray(points_uv, dtype=float) + RAY_JITTER
    lo, hi = points_uv.min(axis=0), points_uv.max(axis=0)
    near = (
        (corners[:, :, 2].min(axis=1) <= reach)
        & (corners[:, :, 2].max(axis=1) >= -reach)
        & (corners[:, :, 0].max(axis=1) >= lo[0])
        & (corners[:, :, 0].min(axis=1) <= hi[0])
        & (corners[:, :, 1].max(axis=1) >= lo[1])
        & (corners[:, :, 1].min(axis=1) <= hi[1])
    )
    corners = corners[near]
    if len(corners) == 0:
        return np.zeros(len(points_uv), dtype=np.int64)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    e1, e2 = b[:, :2] - a[:, :2], c[:, :2] - a[:, :2]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]  # (T,), twice the projected area
    seen = np.abs(det) > 1e-12  # a triangle seen edge-on blocks no ray
    a, b, c, e1, e2, det = a[seen], b[seen], c[seen], e1[seen], e2[seen], det[seen]
    d = points_uv[:, None, :] - a[None, :, :2]  # (R, T, 2)
    beta = (d[..., 0] * e2[:, 1] - d[..., 1] * e2[:, 0]) / det
    gamma = (e1[:, 0] * d[..., 1] - e1[:, 1] * d[..., 0]) / det
    alpha = 1.0 - beta - gamma
    inside = (alpha >= 0) & (beta > 0) & (gamma >= 0)  # half-open: a shared edge counts once
    depth = alpha * a[:, 2] + beta * b[:, 2] + gamma * c[:, 2]
    return np.sum(inside & (np.abs(depth) <= reach), axis=1)


def tactile_reading(
    positions,
    triangles,
    origin,
    rotation,
    config: TactileConfig | None = None,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """The sensor's 32 calibrated 8-bit values for the cloth between its fingertips.

    Args:
        positions: Particle positions of one cloth [m], shape (P, 3).
        triangles: Its triangles, shape (T, 3).
        origin: Centre of the pad between the fingertips [m], shape (3,).
        rotation: Columns ``u``, ``v``, ``n`` of the sensor frame in the world, shape (3, 3).
        config: Sensor geometry and optics.
        rng: Generator for the reading noise (needed when ``config.noise > 0``).

    Returns:
        Values 0..255 per cell in the order of :func:`cell_centres`, shape (32,) uint8.
    """
    config = config or TactileConfig()
    if config.noise > 0 and rng is None:
        raise ValueError("a noisy sensor (config.noise > 0) needs an rng")
    offsets = _ray_offsets(config)
    rays = (cell_centres(config)[:, None, :] + offsets[None]).reshape(-1, 2)
    crossed = layers_crossed(positions, triangles, origin, rotation, rays, config.reach)
    light = (config.layer_transmission ** crossed.astype(float)).reshape(NUM_CELLS, -1)
    values = OPEN_READING * light.mean(axis=1)
    if config.noise > 0:
        values = values + rng.normal(0.0, config.noise, values.shape)
    return np.clip(np.rint(values), 0, OPEN_READING).astype(np.uint8)
