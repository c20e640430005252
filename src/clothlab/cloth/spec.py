"""Declarative cloth specifications: outline, resolution and material.

Specs are frozen dataclasses; :func:`clothlab.cloth.build_mesh` turns one into arrays. Every field
is validated in ``__post_init__`` so that a bad value fails here, with the argument named, and
never later inside a compiled kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from clothlab.checks import require_fields, require_non_negative, require_positive


@dataclass(frozen=True)
class Material:
    """Physical parameters of a cloth; the defaults behave like a cotton towel.

    Compliances are XPBD compliances of distance constraints (inverse stiffness) [m/N]; zero is
    perfectly stiff. The towel defaults keep edge strain under 2 % when the cloth hangs from two
    corners, while bending is soft enough for the cloth to drape.

    Attributes:
        areal_density: Mass per rest area [kg/m^2]. Ignored when ``total_mass`` is set.
        total_mass: Total mass [kg], or ``None`` to derive it from ``areal_density``.
        stretch_compliance: Compliance of the mesh edges along the weave [m/N].
        shear_compliance: Compliance of the diagonal (shear) edges of grid meshes [m/N].
        bend_compliance: Compliance of the distance constraints across adjacent triangles [m/N].
        damping: Velocity damping rate [1/s]; velocities decay as ``exp(-damping * t)``.
        friction: Coulomb friction coefficient against the table and colliders [-].
        self_friction: Coulomb friction coefficient between touching cloth layers [-].
        thickness: Cloth thickness [m]; particles rest ``thickness / 2`` above a support.
        drag: Aerodynamic drag coefficient of each triangle, normal to its surface [-]; 0 disables
            air drag. Flinging depends on it.
        tangential_drag: Aerodynamic drag coefficient along the triangle's surface [-].
    """

    areal_density: float = 0.4
    total_mass: float | None = None
    stretch_compliance: float = 1e-9
    shear_compliance: float = 1e-6
    bend_compliance: float = 5.0
    damping: float = 0.2
    friction: float = 0.5
    self_friction: float = 0.4
    thickness: float = 0.003
    drag: float = 1.0
    tangential_drag: float = 0.05

    def __post_init__(self) -> None:
        require_positive("areal_density", self.areal_density)
        if self.total_mass is not None:
            require_positive("total_mass", self.total_mass)
        require_fields(
            self,
            non_negative=(
                "stretch_compliance",
                "shear_compliance",
                "bend_compliance",
                "damping",
                "friction",
                "self_friction",
                "drag",
                "tangential_drag",
            ),
        )
        require_positive("thickness", self.thickness)


@dataclass(frozen=True)
class MaterialRanges:
    """Uniform ranges for domain randomization of a :class:`Material`.

    Each attribute is a ``(low, high)`` pair, or ``None`` to keep the base material's value.
    Compliances are sampled log-uniformly because they span orders of magnitude.
    """

    areal_density: tuple[float, float] | None = (0.25, 0.6)
    bend_compliance: tuple[float, float] | None = (1.0, 20.0)
    damping: tuple[float, float] | None = (0.05, 0.5)
    friction: tuple[float, float] | None = (0.3, 0.8)
    self_friction: tuple[float, float] | None = (0.2, 0.6)
    drag: tuple[float, float] | None = (0.5, 1.5)

    def __post_init__(self) -> None:
        for f in fields(self):
            bounds = getattr(self, f.name)
            if bounds is None:
                continue
            low, high = bounds
            require_non_negative(f"{f.name}[0]", low)
            require_non_negative(f"{f.name}[1]", high)
            if low > high:
                raise ValueError(f"{f.name} range must have low <= high, got {bounds}")

    def sample(self, base: Material, rng: np.random.Generator) -> Material:
        """Draws one material around ``base``.

        Args:
            base: Material whose unrandomized fields are kept.
            rng: Source of randomness; the same generator state gives the same material.

        Returns:
            A new :class:`Material`.
        """
        changes: dict[str, float] = {}
        for f in fields(self):
            bounds = getattr(self, f.name)
            if bounds is None:
                continue
            low, high = bounds
            if f.name.endswith("compliance") and low > 0.0:
                changes[f.name] = float(math.exp(rng.uniform(math.log(low), math.log(high))))
            else:
                changes[f.name] = float(rng.uniform(low, high))
        return replace(base, **changes)


@dataclass(frozen=True)
class Rectangle:
    """A rectangular cloth meshed as a regular grid.

    Attributes:
        width: Extent along x [m].
        height: Extent along y [m].
        resolution: Number of vertices along x and y.
    """

    width: float
    height: float
    resolution: tuple[int, int] = (25, 25)

    def __post_init__(self) -> None:
        require_positive("width", self.width)
        require_positive("height", self.height)
        if len(self.resolution) != 2 or any(int(n) != n or n < 2 for n in self.resolution):
            raise ValueError(
                f"resolution must be two integers >= 2 (vertices along x, y), got {self.resolution}"
            )

    def outline(self) -> np.ndarray:
        """Corner points, counter-clockwise, centred on the origin [m], shape (4, 2)."""
        hx, hy = 0.5 * self.width, 0.5 * self.height
        return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])


@dataclass(frozen=True)
class Polygon:
    """A cloth with a simple polygon outline, meshed into near-uniform triangles.

    Attributes:
        vertices: Outline points [m], in order (either orientation), without repeating the first.
        edge_length: Target length of mesh edges [m].
        corners: Indices into ``vertices`` that count as cloth corners (for metrics and
            keypoints); ``None`` means every outline vertex.
    """

    vertices: tuple[tuple[float, float], ...]
    edge_length: float = 0.02
    corners: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        points = np.asarray(self.vertices, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 3:
            raise ValueError(
                f"vertices must be at least three (x, y) points, got shape {points.shape}"
            )
        if not np.all(np.isfinite(points)):
            raise ValueError("vertices must be finite")
        require_positive("edge_length", self.edge_length)
        if _polygon_self_intersects(points):
            raise ValueError("vertices describe a self-intersecting polygon; give a simple outline")
        if abs(_signed_area(points)) < 1e-12:
            raise ValueError("vertices enclose no area")
        if self.corners is not None and any(not 0 <= c < len(points) for c in self.corners):
            raise ValueError(
                f"corners must index vertices (0..{len(points) - 1}), got {self.corners}"
            )

    def outline(self) -> np.ndarray:
        """Outline points, counter-clockwise, centred on the area centroid [m], shape (V, 2)."""
        points = np.asarray(self.vertices, dtype=float)
        if _signed_area(points) < 0:
            points = points[::-1]
        return points - _centroid(points)


Shape = Rectangle | Polygon


@dataclass(frozen=True)
class ClothSpec:
    """A cloth: its shape and its material.

    Attributes:
        shape: A :class:`Rectangle` or :class:`Polygon`.
        material: Physical parameters.
        name: Registry name, for reports.
    """

    shape: Shape
    material: Material = field(default_factory=Material)
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.shape, Rectangle | Polygon):
            raise ValueError(f"shape must be a Rectangle or a Polygon, got {type(self.shape)}")
        if not isinstance(self.material, Material):
            raise ValueError(f"material must be a Material, got {type(self.material)}")

    def scaled(self, factor: float) -> ClothSpec:
        """The same cloth scaled by ``factor`` in both directions (same resolution)."""
        require_positive("factor", factor)
        if isinstance(self.shape, Rectangle):
            shape: Shape = replace(
                self.shape, width=self.shape.width * factor, height=self.shape.height * factor
            )
        else:
            shape = replace(
                self.shape,
                vertices=tuple((x * factor, y * factor) for x, y in self.shape.vertices),
                edge_length=self.shape.edge_length * factor,
            )
        return replace(self, shape=shape)


def _signed_area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _centroid(points: np.ndarray) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = 0.5 * cross.sum()
    cx = np.sum((x + np.roll(x, -1)) * cross) / (6.0 * area)
    cy = np.sum((y + np.roll(y, -1)) * cross) / (6.0 * area)
    return np.array([cx, cy])


def _segments_intersect(p1, p2, q1, q2) -> bool:
    def orient(a, b, c) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return (d1 * d2 < 0) and (d3 * d4 < 0)


def _polygon_self_intersects(points: np.ndarray) -> bool:
    n = len(points)
    for i in range(n):
        a, b = points[i], points[(i + 1) % n]
        if np.allclose(a, b):
            return True
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # adjacent through the closing edge
            if _segments_intersect(a, b, points[j], points[(j + 1) % n]):
                return True
    return False
