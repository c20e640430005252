"""The fabric feature of seed ``002_6fc9697f4ebe333d.txt`` (III.C, III.E), from RGB-D images.

For a cloth with K marked corners (``clothlab.render.markers``) the feature has ``3 (K + 1)``
values: for each corner region and then for the edge region, its pixel centre ``(u, v)``
normalized to [-1, 1] (the action convention of ``clothlab/Flatten-v0``) and its height above
the table from the depth image, in units of ``HEIGHT_SCALE``. For the pentagon (K = 5) this
is the seed's 18-D input.

Visibility is explicit: a region that is not seen (folded under, out of view) is encoded as
``(0, 0, -1)``: heights are never negative, so ``height < -0.5`` means "not visible"
(``feature_visibility``).

Detection is by colour, as in the seed: a corner region is the largest connected set of
pixels of its marker hue, the edge region all pixels of the near-black outline band.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from clothlab.render.markers import CORNER_HUES

#: Height unit of the features [m].
HEIGHT_SCALE = 0.05
_MISSING = (0.0, 0.0, -1.0)


@dataclass(frozen=True)
class FeatureConfig:
    """Colour thresholds of the marker detector.

    Attributes:
        hue_tolerance: Largest hue difference to a corner marker [deg].
        min_saturation: Smallest saturation of a corner-marker pixel, in [0, 1].
        min_value: Smallest brightness of a corner-marker pixel, in [0, 1].
        edge_max_value: Largest brightness of an edge-marker pixel, in [0, 1].
        min_pixels: Fewest pixels for a region to count as seen.
        max_background_fraction: A dark region touching the image border and larger than
            this fraction of the image is background, not the outline band.
    """

    hue_tolerance: float = 14.0
    min_saturation: float = 0.6
    min_value: float = 0.2
    edge_max_value: float = 0.12
    min_pixels: int = 4
    max_background_fraction: float = 0.05


def feature_dim(num_corners: int) -> int:
    """Length of the feature of a cloth with ``num_corners`` marked corners."""
    return 3 * (num_corners + 1)


def feature_visibility(features: np.ndarray) -> np.ndarray:
    """Which regions are seen, shape (..., K + 1), from features of shape (..., 3 (K + 1))."""
    features = np.asarray(features)
    return features.reshape(features.shape[:-1] + (-1, 3))[..., 2] > -0.5


def detect_regions(rgb: np.ndarray, num_corners: int, config: FeatureConfig | None = None):
    """Marker masks of one image.

    Args:
        rgb: Colour image, shape (H, W, 3), uint8.
        num_corners: Marked corners to look for.
        config: Thresholds.

    Returns:
        Masks of the corner regions, shape (num_corners, H, W), and of the edge region,
        shape (H, W), bool.
    """
    config = config or FeatureConfig()
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be a uint8 image of shape (H, W, 3), got {rgb.shape}")
    if not 0 < num_corners <= len(CORNER_HUES):
        raise ValueError(f"num_corners must lie in 1..{len(CORNER_HUES)}, got {num_corners}")
    hsv = cv2.cvtColor(rgb.astype(np.float32) / 255.0, cv2.COLOR_RGB2HSV)
    hue, saturation, value = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    coloured = (saturation >= config.min_saturation) & (value >= config.min_value)
    corners = np.empty((num_corners,) + rgb.shape[:2], dtype=bool)
    for k in range(num_corners):
        difference = np.abs((hue - CORNER_HUES[k] + 180.0) % 360.0 - 180.0)
        candidates = (coloured & (difference <= config.hue_tolerance)).astype(np.uint8)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(candidates, connectivity=8)
        if count <= 1:
            corners[k] = False
            continue
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        corners[k] = labels == largest
    edge = _edge_band(value <= config.edge_max_value, config.max_background_fraction)
    return corners, edge


def _edge_band(dark: np.ndarray, max_background_fraction: float) -> np.ndarray:
    """The dark pixels that can be the outline band: a dark region that touches the image
    border and covers more than ``max_background_fraction`` of it is a dark table or shadow
    (in a real photo), not a marker, and is dropped; if nothing is left the edge is unseen."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(
        dark.astype(np.uint8), connectivity=8
    )
    height, width = dark.shape
    keep = np.zeros(count, bool)
    for k in range(1, count):
        x, y, w, h, area = stats[k]
        touches = x == 0 or y == 0 or x + w == width or y + h == height
        keep[k] = not (touches and area > max_background_fraction * dark.size)
    return keep[labels]


def count_markers(
    rgb: np.ndarray, num_corners: int = 6, max_fraction: float = 0.02, config=None
) -> int:
    """How many corner markers an image shows: corner-hue regions no larger than
    ``max_fraction`` of the image (a cloth that is itself of a marker's colour is not a
    marker); 0 means "no markers"."""
    config = config or FeatureConfig()
    corners, _ = detect_regions(rgb, num_corners, config)
    sizes = corners.reshape(len(corners), -1).sum(axis=1)
    return int(np.sum((sizes >= config.min_pixels) & (sizes <= max_fraction * corners[0].size)))


def markers_found(features: np.ndarray) -> np.ndarray:
    """Whether any marked region (corner or edge) was seen, per image: ``False`` means "no
    markers" (unmarked fabric or a photo without marks), shape (...)."""
    return feature_visibility(features).any(axis=-1)


def fabric_features(
    rgb: np.ndarray,
    depth: np.ndarray,
    table_depth: np.ndarray,
    num_corners: int,
    config: FeatureConfig | None = None,
) -> np.ndarray:
    """Fabric features of a batch of images.

    Args:
        rgb: Colour images, shape (E, H, W, 3), uint8.
        depth: Depth images [m], shape (E, H, W).
        table_depth: Depth of the bare table per pixel [m], shape (H, W) or (E, H, W)
            (``Camera.plane_depth``).
        num_corners: Marked corners of the cloth.
        config: Detector thresholds.

    Returns:
        Features, shape (E, 3 (num_corners + 1)), float32.
    """
    config = config or FeatureConfig()
    rgb, depth = np.asarray(rgb), np.asarray(depth, dtype=float)
    if rgb.ndim != 4 or depth.shape != rgb.shape[:3]:
        raise ValueError(
            f"rgb must have shape (E, H, W, 3) and depth (E, H, W), got {rgb.shape} and "
            f"{depth.shape}"
        )
    table_depth = np.broadcast_to(np.asarray(table_depth, dtype=float), depth.shape)
    height, width = depth.shape[1:]
    out = np.empty((len(rgb), num_corners + 1, 3), dtype=np.float32)
    for e in range(len(rgb)):
        corners, edge = detect_regions(rgb[e], num_corners, config)
        elevation = table_depth[e] - depth[e]
        for k, region in enumerate([*corners, edge]):
            rows, cols = np.nonzero(region)
            if len(rows) < config.min_pixels:
                out[e, k] = _MISSING
                continue
            out[e, k] = (
                cols.mean() / (width - 1) * 2.0 - 1.0,
                rows.mean() / (height - 1) * 2.0 - 1.0,
                max(float(np.median(elevation[rows, cols])), 0.0) / HEIGHT_SCALE,
            )
    return out.reshape(len(rgb), -1)


def relative_to_edge(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Re-expresses features relative to the edge region's centre (the last region).

    The visible regions' pixel coordinates become offsets from the edge centre, which itself
    stays absolute (it says where on the table the cloth lies); heights and unseen regions are
    unchanged. The behaviour-cloning network learns in these coordinates, so that it need not
    learn that unfolding is the same everywhere on the table.

    Args:
        features: Fabric features, shape (N, 3 R).

    Returns:
        The relative features, shape (N, 3 R), and the edge centre, shape (N, 2) (zero where
        the edge is unseen), to add back to relative pixel outputs.
    """
    features = np.asarray(features, dtype=np.float32)
    regions = features.reshape(len(features), -1, 3)
    edge = regions[:, -1]
    centre = edge[:, :2] * (edge[:, 2:] > -0.5)
    visible = regions[..., 2:] > -0.5
    out = np.concatenate([regions[..., :2] - centre[:, None] * visible, regions[..., 2:]], axis=-1)
    out[:, -1, :2] = edge[:, :2]
    return out.reshape(features.shape), centre
