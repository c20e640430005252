"""Perception from RGB-D images, rendered or real: colour-marker detection, fabric features,
table-plane fit, height and layer maps, cloth segmentation."""

from clothlab.perception.features import (
    HEIGHT_SCALE,
    FeatureConfig,
    count_markers,
    detect_regions,
    fabric_features,
    feature_dim,
    feature_visibility,
    markers_found,
    relative_to_edge,
)
from clothlab.perception.real import (
    TablePlane,
    fit_table_plane,
    height_above_table,
    layers_from_height,
    segment_cloth,
    table_pixel_area,
)

__all__ = [
    "HEIGHT_SCALE",
    "FeatureConfig",
    "count_markers",
    "detect_regions",
    "fabric_features",
    "feature_dim",
    "feature_visibility",
    "fit_table_plane",
    "height_above_table",
    "layers_from_height",
    "markers_found",
    "segment_cloth",
    "table_pixel_area",
    "TablePlane",
    "relative_to_edge",
]
