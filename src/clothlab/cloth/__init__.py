"""Cloth specifications, materials and meshing."""

from clothlab.cloth.mesh import ClothMesh, build_mesh
from clothlab.cloth.shapes import CLOTHS, make_cloth, regular_polygon, square, tshirt
from clothlab.cloth.spec import ClothSpec, Material, MaterialRanges, Polygon, Rectangle

__all__ = [
    "CLOTHS",
    "ClothMesh",
    "ClothSpec",
    "Material",
    "MaterialRanges",
    "Polygon",
    "Rectangle",
    "build_mesh",
    "make_cloth",
    "regular_polygon",
    "square",
    "tshirt",
]
