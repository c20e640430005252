"""Perception from rendered RGB-D images: colour-marker detection and fabric features."""

from clothlab.perception.features import (
    HEIGHT_SCALE,
    FeatureConfig,
    detect_regions,
    fabric_features,
    feature_dim,
    feature_visibility,
    relative_to_edge,
)

__all__ = [
    "HEIGHT_SCALE",
    "FeatureConfig",
    "detect_regions",
    "fabric_features",
    "feature_dim",
    "feature_visibility",
    "relative_to_edge",
]
