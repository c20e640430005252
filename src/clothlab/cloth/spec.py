"""Declarative cloth specifications: outline, resolution and material.

Specs are frozen dataclasses; :func:`clothlab.cloth.build_mesh` turns one into arrays. Every field
is validated in ``__post_init__`` so that a bad value fails here, with the argument named, and
never later inside a compiled kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from clothlab.checks import require_positive, require_range

# Physical ranges a material field must lie in: (low, high, unit). A value outside is refused
# with a ValueError naming the field; nothing is clamped.
MATERIAL_RANGES: dict[str, tuple[float, float, str]] = {
    "areal_density": (1e-3, 10.0, "kg/m^2"),
    "stretch_stiffness": (1.0, 1e9, "N/m"),
    "shear_stiffness": (1e-2, 1e9, "N/m"),
    "bending_stiffness": (0.0, 1e-1, "N*m"),
    "damping": (0.0, 100.0, "1/s"),
    "friction": (0.0, 5.0, "(coefficient)"),
    "self_friction": (0.0, 5.0, "(coefficient)"),
    "thickness": (1e-5, 0.05, "m"),
    "normal_coefficient": (0.0, 3.0, "(coefficient)"),
    "lift_slope": (0.0, 2.0 * math.pi, "1/rad"),
    "skin_friction": (0.0, 0.5, "(coefficient)"),
    "compression_ratio": (0.0, 1.0, "(ratio)"),
}


@dataclass(frozen=True)
class Material:
    """Physical parameters of a cloth in SI units; the defaults are the ``cotton-towel`` preset.

    Membrane stiffnesses are per unit width (force per unit strain of a 1 m wide strip), as a
    tensile tester reports them; bending stiffness is the flexural rigidity per unit width, the
    ``B`` of the cantilever test (ASTM D1388: bending length ``c = (B / (rho * g))^(1/3)``).

    Attributes:
        areal_density: Mass per rest area [kg/m^2]. Ignored when ``total_mass`` is set.
        total_mass: Total mass [kg], or ``None`` to derive it from ``areal_density``.
        stretch_stiffness: Membrane stiffness along the weave [N/m].
        shear_stiffness: In-plane shear stiffness [N/m] (grid diagonals; outline meshes have
            none).
        bending_stiffness: Flexural rigidity [N*m]; 0 bends freely. Discretized with the
            quadratic (isometric) bending energy of Bergou et al., "A Quadratic Bending Model
            for Inextensible Surfaces" (SGP 2006), which converges with mesh refinement.
        damping: Velocity damping rate [1/s]; velocities decay as ``exp(-damping * t)``.
        friction: Coulomb friction coefficient against the table and colliders [-].
        self_friction: Coulomb friction coefficient between touching cloth layers [-].
        thickness: Cloth thickness [m]: particles rest ``thickness / 2`` above a support and
            layers rest one thickness apart.
        normal_coefficient: Normal-force coefficient of a flat plate broadside to the flow
            [-] (Hoerner, "Fluid-Dynamic Drag", 1965: 1.17 for a square plate); 0 disables air.
        lift_slope: Slope of the normal-force coefficient at zero angle of attack [1/rad]
            (slender-wing theory: ``pi * AR / 2`` = 1.57 for a square, aspect ratio 1).
        skin_friction: Tangential (skin-friction) force coefficient, both sides [-] (laminar
            flat plate at Re ~ 1e5: ~0.01).
        compression_ratio: Membrane stiffness of an edge shorter than its rest length over
            that of a stretched one [-]: 1 is a spring (the default, and every figure of the
            README), 0 lets a compressed edge be, as woven fabric buckles rather than resists
            in-plane compression. Below 1 a crumpled pile no longer keeps the strain limiter
            busy, but rests less still (see the README's known limitations).
    """

    areal_density: float = 0.4
    total_mass: float | None = None
    stretch_stiffness: float = 1e4
    shear_stiffness: float = 1e3
    bending_stiffness: float = 1e-4
    damping: float = 0.2
    friction: float = 0.5
    self_friction: float = 0.4
    thickness: float = 0.003
    normal_coefficient: float = 1.17
    lift_slope: float = 1.57
    skin_friction: float = 0.01
    compression_ratio: float = 1.0

    def __post_init__(self) -> None:
        if self.total_mass is not None:
            require_positive("total_mass", self.total_mass)
        for name, (low, high, unit) in MATERIAL_RANGES.items():
            require_range(name, getattr(self, name), low, high, unit)

    @property
    def bending_length(self) -> float:
        """Peirce's bending length ``(B / (areal_density * g))^(1/3)`` [m] (ASTM D1388)."""
        return (self.bending_stiffness / (self.areal_density * 9.81)) ** (1.0 / 3.0)

    def without_air(self) -> Material:
        """The same material in vacuum (no aerodynamic forces)."""
        return replace(self, normal_coefficient=0.0, skin_friction=0.0)


# Named presets. Areal densities are typical commercial weights (g/m^2 / 1000); bending
# rigidities are typical of the fabric class in KES-FB2 / cantilever measurements (about
# 0.05 gf*cm^2/cm for shirting to 1-2 gf*cm^2/cm for heavy denim and terry; 1 gf*cm^2/cm =
# 9.81e-5 N*m), giving bending lengths of 1.6 cm (shirt, polyester) to 2.9 cm (towel);
# membrane stiffnesses are of the order tensile tests give at small strain. They describe a
# fabric class, not one measured fabric.
MATERIALS: dict[str, Material] = {
    "cotton-towel": Material(),
    "cotton-shirt": Material(
        areal_density=0.13,
        stretch_stiffness=2e4,
        shear_stiffness=5e2,
        bending_stiffness=6e-6,
        thickness=0.0004,
        friction=0.4,
        self_friction=0.3,
    ),
    "denim": Material(
        areal_density=0.40,
        stretch_stiffness=5e4,
        shear_stiffness=2e3,
        bending_stiffness=1.2e-4,
        thickness=0.0008,
        friction=0.5,
        self_friction=0.4,
    ),
    "polyester": Material(
        areal_density=0.10,
        stretch_stiffness=3e4,
        shear_stiffness=5e2,
        bending_stiffness=4e-6,
        thickness=0.0002,
        friction=0.3,
        self_friction=0.2,
    ),
}


def material(name: str) -> Material:
    """A named material preset (``MATERIALS``)."""
    if name not in MATERIALS:
        raise ValueError(f"unknown material {name!r}; choose one of {sorted(MATERIALS)}")
    return MATERIALS[name]


@dataclass(frozen=True)
class MaterialRanges:
    """Uniform ranges for domain randomization of a :class:`Material`.

    Each attribute is a ``(low, high)`` pair, or ``None`` to keep the base material's value.
    Stiffnesses are sampled log-uniformly because they span orders of magnitude.
    """

    areal_density: tuple[float, float] | None = (0.25, 0.6)
    bending_stiffness: tuple[float, float] | None = (3e-5, 3e-4)
    damping: tuple[float, float] | None = (0.05, 0.5)
    friction: tuple[float, float] | None = (0.3, 0.8)
    self_friction: tuple[float, float] | None = (0.2, 0.6)
    normal_coefficient: tuple[float, float] | None = (0.9, 1.3)
    lift_slope: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            bounds = getattr(self, f.name)
            if bounds is None:
                continue
            low, high = bounds
            allowed_low, allowed_high, unit = MATERIAL_RANGES[f.name]
            require_range(f"{f.name}[0]", low, allowed_low, allowed_high, unit)
            require_range(f"{f.name}[1]", high, allowed_low, allowed_high, unit)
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
            if f.name.endswith("stiffness") and low > 0.0:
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
