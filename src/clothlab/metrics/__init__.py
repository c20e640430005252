"""Cloth metrics that work on simulated and real images alike."""

from clothlab.metrics.area import (
    coverage,
    coverage_from_reference,
    exact_coverage,
    iou,
    projected_area,
    top_down_area,
)
from clothlab.metrics.io import load_depth, load_mask, save_depth, save_mask
from clothlab.metrics.shape import (
    corner_visibility,
    mask_corners,
    outline_corners,
    rectangularity,
)
from clothlab.metrics.surface import layer_statistics, wrinkliness

__all__ = [
    "corner_visibility",
    "coverage",
    "coverage_from_reference",
    "exact_coverage",
    "iou",
    "layer_statistics",
    "load_depth",
    "load_mask",
    "mask_corners",
    "outline_corners",
    "projected_area",
    "rectangularity",
    "save_depth",
    "save_mask",
    "top_down_area",
    "wrinkliness",
]
