"""Cloth specifications, materials and meshing."""

from clothlab.cloth.mesh import ClothMesh, build_mesh
from clothlab.cloth.shapes import CLOTHS, make_cloth, regular_polygon, square, tshirt
from clothlab.cloth.spec import (
    MATERIALS,
    ClothSpec,
    Material,
    MaterialRanges,
    Polygon,
    Rectangle,
    material,
)

__all__ = [
    "CLOTHS",
    "MATERIALS",
    "ClothMesh",
    "ClothSpec",
    "Material",
    "MaterialRanges",
    "Polygon",
    "Rectangle",
    "build_mesh",
    "make_cloth",
    "material",
    "regular_polygon",
    "square",
    "tshirt",
]
