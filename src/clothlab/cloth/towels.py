"""The twelve towels of the towel pipeline (seed ``003_6657a2c65b0f0622.txt``, Figure 4).

The seed evaluates on the competition's 12 towels: rectangles from a small washcloth to a
110 cm pillowcase, in materials from thin cotton to terry towelling. Their exact sizes are not
given, so these span the same range (0.3 to 1.1 m on the long side) with the engine's material
presets (:data:`clothlab.cloth.MATERIALS`). Meshes have about 3.5 cm between vertices (at least
11 per side), enough for corners, edges and folds at the cost of a 20 x 20 square.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from clothlab.cloth.spec import ClothSpec, Rectangle, material

#: Target distance between neighbouring vertices [m].
VERTEX_SPACING = 0.035
#: Vertex spacing of the towels the pipeline traces with the tactile fingertips [m]: finer
#: than their pads, so that the cloth between them is resolved.
TACTILE_SPACING = 0.015
MIN_VERTICES = 11


@dataclass(frozen=True)
class Towel:
    """One towel of the set.

    Attributes:
        name: Its name, ``<kind>-<width>x<length>`` in cm.
        width: Short side [m].
        length: Long side [m].
        material: Name of its material preset.
    """

    name: str
    width: float
    length: float
    material: str

    def spec(self, spacing: float = VERTEX_SPACING) -> ClothSpec:
        """The towel as a cloth spec, the long side along y.

        Args:
            spacing: Target distance between neighbouring vertices [m]; tactile tracing needs
                a mesh finer than the 32 x 24 mm fingertip pads (the towel pipeline uses
                :data:`TACTILE_SPACING`).
        """
        if not (math.isfinite(spacing) and 0.005 <= spacing <= 0.1):
            raise ValueError(f"spacing must lie in [0.005, 0.1] m, got {spacing}")
        columns = max(MIN_VERTICES, math.ceil(self.width / spacing) + 1)
        rows = max(MIN_VERTICES, math.ceil(self.length / spacing) + 1)
        return ClothSpec(
            Rectangle(self.width, self.length, (columns, rows)), material(self.material), self.name
        )


TOWELS: tuple[Towel, ...] = (
    Towel("washcloth-30x30", 0.30, 0.30, "cotton-towel"),
    Towel("napkin-40x40", 0.40, 0.40, "cotton-shirt"),
    Towel("guest-towel-30x50", 0.30, 0.50, "cotton-towel"),
    Towel("microfibre-40x60", 0.40, 0.60, "polyester"),
    Towel("denim-cloth-45x45", 0.45, 0.45, "denim"),
    Towel("tea-towel-45x70", 0.45, 0.70, "cotton-shirt"),
    Towel("towel-50x50", 0.50, 0.50, "polyester"),
    Towel("kitchen-towel-50x70", 0.50, 0.70, "cotton-towel"),
    Towel("pillowcase-50x75", 0.50, 0.75, "cotton-shirt"),
    Towel("hand-towel-50x90", 0.50, 0.90, "cotton-towel"),
    Towel("table-runner-35x100", 0.35, 1.00, "denim"),
    Towel("pillowcase-60x110", 0.60, 1.10, "polyester"),
)


def towel(name: str) -> Towel:
    """The towel of the set called ``name``."""
    for item in TOWELS:
        if item.name == name:
            return item
    raise ValueError(f"unknown towel {name!r}; choose one of {[t.name for t in TOWELS]}")
