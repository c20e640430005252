"""Named cloths used by the environments and benchmarks, found by name."""

from __future__ import annotations

import math
from collections.abc import Callable

from clothlab.cloth.spec import ClothSpec, Material, Polygon, Rectangle


def square(side: float = 0.5, resolution: int = 25, material: Material | None = None) -> ClothSpec:
    """A square towel of ``side`` metres with ``resolution`` x ``resolution`` vertices."""
    return ClothSpec(
        Rectangle(side, side, (resolution, resolution)), material or Material(), f"square-{side:g}"
    )


def regular_polygon(
    num_sides: int,
    width: float,
    edge_length: float = 0.015,
    material: Material | None = None,
    name: str | None = None,
) -> ClothSpec:
    """A regular polygon whose largest extent (along x) is ``width`` metres.

    The pentagon of seed ``002_6fc9697f4ebe333d.txt`` is ``regular_polygon(5, 0.35)``.
    """
    if num_sides < 3:
        raise ValueError(f"num_sides must be >= 3, got {num_sides}")
    angles = [math.pi / 2 + 2 * math.pi * k / num_sides for k in range(num_sides)]
    unit = [(math.cos(a), math.sin(a)) for a in angles]
    extent = max(x for x, _ in unit) - min(x for x, _ in unit)
    radius = width / extent
    vertices = tuple((radius * x, radius * y) for x, y in unit)
    return ClothSpec(
        Polygon(vertices, edge_length),
        material or Material(),
        name or f"polygon{num_sides}-{width:g}",
    )


# T-shirt outline [m], counter-clockwise from the left hem corner: hem, right side, sleeve,
# shoulder, collar, and mirrored back down the left.
_TSHIRT_RIGHT = (
    (0.25, -0.35),
    (0.25, 0.12),
    (0.40, 0.02),
    (0.47, 0.15),
    (0.30, 0.32),
    (0.10, 0.35),
)


def tshirt(
    scale: float = 1.0, edge_length: float = 0.025, material: Material | None = None
) -> ClothSpec:
    """A flat T-shirt outline, 0.94 m across the sleeves and 0.70 m tall at ``scale`` 1."""
    right = [(x * scale, y * scale) for x, y in _TSHIRT_RIGHT]
    left = [(-x, y) for x, y in reversed(right)]
    collar = [(0.0, 0.30 * scale)]
    vertices = tuple([left[-1]] + right + collar + left[:-1])
    # corners: the two hem corners and the two outer sleeve points of each sleeve
    corners = (0, 1, 3, 4, 10, 11)
    return ClothSpec(
        Polygon(vertices, edge_length * scale, corners), material or Material(), "tshirt"
    )


CLOTHS: dict[str, Callable[[], ClothSpec]] = {
    "square-0.5": lambda: square(0.5, 25),
    "square-0.35": lambda: square(0.35, 18),
    "towel-0.5x0.7": lambda: ClothSpec(Rectangle(0.5, 0.7, (21, 29)), Material(), "towel-0.5x0.7"),
    "pentagon-0.35": lambda: regular_polygon(5, 0.35, 0.015, name="pentagon-0.35"),
    "tshirt": tshirt,
}


def make_cloth(name: str) -> ClothSpec:
    """Returns the registered cloth ``name`` (see ``CLOTHS``)."""
    try:
        return CLOTHS[name]()
    except KeyError:
        raise ValueError(f"unknown cloth {name!r}; choose one of {sorted(CLOTHS)}") from None
