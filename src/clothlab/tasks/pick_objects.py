"""Objects to pick (seed ``004_4cf5b7ae640a24f4.txt``): a lemon, YCB-like shapes and deformed
bottles, generated offline with a fixed seed, with held-out shapes for evaluation.

The seed trains on YCB's lemon, on YCB objects and on ARC's procedurally deformed bottles; none
of these meshes install offline, so clothlab generates stand-ins: primitives with the sizes of
the YCB fruit and containers, and bottle meshes (a 0.5 l PET bottle's profile: body, shoulder,
neck, cap) crushed by a random flattening, bend and twist, with random dents. MuJoCo collides
meshes by their convex hulls, so a bottle is decomposed into convex pieces by cutting it into
slabs along its axis (each slab is one mesh geom, the hull of its vertices): enough for the
concave silhouette of a bent, dented bottle, without a convex-decomposition dependency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Shapes of :class:`PickObject`.
SHAPES = ("ellipsoid", "box", "cylinder", "capsule", "bottle")
#: Slabs a bottle is cut into for its convex decomposition.
BOTTLE_SLABS = 8


@dataclass(frozen=True)
class PickObject:
    """An object to pick.

    Attributes:
        name: Identifier (``"lemon"``, ``"bottle-03"``).
        shape: One of :data:`SHAPES`.
        size: Half extents of its bounding box in its own frame [m], shape (3,); a bottle's
            axis is its x axis (it lies on its side).
        mass: [kg].
        friction: Sliding friction coefficient [-].
        seed: Seed of a bottle's deformation (unused by primitives).
        deformation: How crushed a bottle is, 0 (intact) to 1 (flattened to a third).
    """

    name: str
    shape: str
    size: tuple[float, float, float]
    mass: float
    friction: float = 1.0
    seed: int = 0
    deformation: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {self.shape!r}")
        if len(self.size) != 3 or not all(0.005 <= s <= 0.2 for s in self.size):
            raise ValueError(f"size must be 3 half extents in [0.005, 0.2] m, got {self.size}")
        if not 0.01 <= self.mass <= 2.0:
            raise ValueError(f"mass must be in [0.01, 2] kg, got {self.mass}")
        if not 0.1 <= self.friction <= 2.0:
            raise ValueError(f"friction must be in [0.1, 2], got {self.friction}")
        if not 0.0 <= self.deformation <= 1.0:
            raise ValueError(f"deformation must be in [0, 1], got {self.deformation}")


#: YCB's lemon (014): about 54 x 54 x 68 mm, 50 g (it lies on its side).
LEMON = PickObject("lemon", "ellipsoid", (0.034, 0.027, 0.027), 0.05, 1.0)


def bottle_slabs(obj: PickObject, points_per_ring: int = 16) -> list[np.ndarray]:
    """Vertices of the convex slabs of a deformed bottle, in the object frame [m].

    Args:
        obj: A bottle (``shape == "bottle"``): ``size[0]`` is half its length, ``size[1]``
            and ``size[2]`` half its width and height before deformation.
        points_per_ring: Vertices around each cross-section.

    Returns:
        ``BOTTLE_SLABS`` arrays of shape (2 * rings, 3); neighbouring slabs share a ring.
    """
    if obj.shape != "bottle":
        raise ValueError(f"{obj.name} is a {obj.shape}, not a bottle")
    rng = np.random.default_rng(obj.seed)
    half_length, radius_y, radius_z = obj.size
    rings = 4 * BOTTLE_SLABS + 1
    u = np.linspace(-1.0, 1.0, rings)  # along the axis, -1 = bottom, +1 = cap
    # Profile of a PET bottle: full body, shoulder from 0.35, neck from 0.7, cap at the end.
    profile = np.where(u < 0.35, 1.0, np.interp(u, [0.35, 0.7, 1.0], [1.0, 0.38, 0.33]))
    theta = np.linspace(0.0, 2 * np.pi, points_per_ring, endpoint=False)
    d = obj.deformation
    flatten = 1.0 - 0.67 * d * rng.uniform(0.6, 1.0)  # crushed across its height
    bend = d * rng.uniform(-0.25, 0.25)  # sagitta of the axis over the length / half length
    twist = d * rng.uniform(-1.0, 1.0)  # [rad] from bottom to cap
    dents = [
        (rng.uniform(-0.9, 0.4), rng.uniform(0, 2 * np.pi), d * rng.uniform(0.1, 0.35))
        for _ in range(3)
    ]
    ring_points = []
    for k in range(rings):
        angle = theta + twist * (u[k] + 1) / 2
        scale = np.full(points_per_ring, profile[k])
        for centre, direction, depth in dents:
            closeness = np.exp(-(((u[k] - centre) / 0.2) ** 2))
            facing = np.maximum(np.cos(angle - direction), 0.0) ** 2
            scale = scale * (1.0 - depth * closeness * facing)
        y = radius_y * scale * np.cos(angle)
        z = radius_z * scale * np.sin(angle) * (flatten if u[k] < 0.7 else 1.0)
        x = np.full(points_per_ring, half_length * u[k])
        z = z + bend * half_length * (1.0 - u[k] ** 2)
        ring_points.append(np.stack([x, y, z], axis=1))
    per_slab = (rings - 1) // BOTTLE_SLABS
    slabs = []
    for s in range(BOTTLE_SLABS):
        chosen = ring_points[s * per_slab : (s + 1) * per_slab + 1]
        slabs.append(np.concatenate(chosen, axis=0))
    return slabs


def object_set(name: str) -> tuple[tuple[PickObject, ...], tuple[PickObject, ...]]:
    """The training and held-out objects of a named set (fixed seeds: the same everywhere).

    Sets:
        ``lemon``: the seed's single training object (held out: the visual policy's peach and
            plum stand-ins, round like the lemon).
        ``shapes``: YCB-like primitives: fruit, cans, boxes, a capsule; 12 training, 4 held out.
        ``bottles``: deformed bottles (deformation 0.5–1, the seed's "heavily deformed"
            variant); 16 training, 8 held out.

    Returns:
        (training objects, held-out objects).

    Raises:
        KeyError: For an unknown set, naming the known ones.
    """
    if name == "lemon":
        held_out = (
            PickObject("peach", "ellipsoid", (0.030, 0.030, 0.029), 0.07, 1.0),
            PickObject("plum", "ellipsoid", (0.026, 0.026, 0.025), 0.04, 1.0),
        )
        return (LEMON,), held_out
    if name == "shapes":
        return _shapes(np.random.default_rng(4), 12, "shape"), _shapes(
            np.random.default_rng(40), 4, "held-out-shape"
        )
    if name == "bottles":
        return _bottles(0, 16), _bottles(100, 8)
    raise KeyError(f"unknown object set {name!r}; known: ['lemon', 'shapes', 'bottles']")


def _shapes(rng: np.random.Generator, count: int, prefix: str) -> tuple[PickObject, ...]:
    objects = []
    kinds = ("ellipsoid", "box", "cylinder", "capsule")
    for i in range(count):
        kind = kinds[i % len(kinds)]
        # Graspable across one horizontal axis: 2–3.6 cm half width (the jaw opens 8 cm).
        width = rng.uniform(0.02, 0.036)
        length = rng.uniform(width, 0.06)
        height = rng.uniform(0.02, 0.04) if kind in ("box", "ellipsoid") else width
        size = (length, width, height)
        volume = 8 * length * width * height * (0.52 if kind != "box" else 1.0)
        mass = float(np.clip(volume * rng.uniform(300, 900), 0.02, 0.5))
        objects.append(
            PickObject(f"{prefix}-{i:02d}", kind, size, mass, float(rng.uniform(0.6, 1.2)))
        )
    return tuple(objects)


def _bottles(first_seed: int, count: int) -> tuple[PickObject, ...]:
    objects = []
    for i in range(count):
        seed = first_seed + i
        rng = np.random.default_rng(1000 + seed)
        objects.append(
            PickObject(
                f"bottle-{seed:03d}",
                "bottle",
                (float(rng.uniform(0.08, 0.11)), 0.033, 0.033),
                float(rng.uniform(0.02, 0.06)),
                float(rng.uniform(0.5, 1.0)),
                seed=seed,
                deformation=float(rng.uniform(0.5, 1.0)),
            )
        )
    return tuple(objects)
