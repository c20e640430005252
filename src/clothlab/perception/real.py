"""Cloth on a table in real RGB-D images: table-plane fit, height and layer maps, segmentation.

Everything here works on a user's photo and depth map as well as on clothlab's renderings:

- :func:`fit_table_plane`: RANSAC + least squares on the depth points around the image
  border (the table), robust to the cloth, to sensor noise of a few mm and to missing depth;
- :func:`height_above_table` and :func:`layers_from_height`: the cloth's height over that
  plane [m] and the number of layers it implies for a given material thickness;
- :func:`segment_cloth`: a cloth mask from depth (height above the table), or from colour
  (distance to the table's colour, learned from the image border, in CIE Lab, thresholded
  by Otsu's method, then refined by OpenCV's GrabCut) when there is no depth.

Why not a brightness threshold: a real table is often as bright as the cloth, and the old
``metrics.load_mask`` threshold marks it as cloth.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from clothlab.render.camera import Camera


@dataclass(frozen=True)
class TablePlane:
    """A plane ``normal . p + offset = 0`` in the camera frame [m]; ``normal`` is a unit vector
    pointing toward the camera, so ``normal . p + offset`` is the height above the plane.

    Attributes:
        normal: Unit normal, shape (3,).
        offset: Offset [m].
        inliers: Fraction of the sampled table points within the RANSAC tolerance.
        residual: RMS distance of the inliers to the plane [m].
    """

    normal: np.ndarray
    offset: float
    inliers: float
    residual: float


def _check_depth(depth) -> np.ndarray:
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2:
        raise ValueError(f"depth must be one image (H, W) in metres, got shape {depth.shape}")
    return np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)  # 0 / NaN: no reading


def camera_points(depth: np.ndarray, camera: Camera) -> np.ndarray:
    """Camera-frame points of every pixel [m], shape (H, W, 3); NaN where depth is missing.

    Uses the pinhole intrinsics (fx, fy, cx, cy) of ``camera``; OpenCV axes (z forward).
    """
    depth = _check_depth(depth)
    if depth.shape != (camera.height, camera.width):
        raise ValueError(f"depth {depth.shape} does not match the camera's image size")
    v, u = np.mgrid[0 : depth.shape[0], 0 : depth.shape[1]].astype(np.float64)
    return np.stack(
        [(u - camera.cx) / camera.fx * depth, (v - camera.cy) / camera.fy * depth, depth], axis=-1
    )


def border_mask(shape: tuple[int, int], fraction: float = 0.08) -> np.ndarray:
    """The ring of pixels within ``fraction`` of the image size from its border, shape (H, W)."""
    height, width = shape
    band = max(1, int(round(fraction * min(height, width))))
    ring = np.zeros(shape, bool)
    ring[:band], ring[-band:], ring[:, :band], ring[:, -band:] = True, True, True, True
    return ring


def fit_table_plane(
    depth: np.ndarray,
    camera: Camera,
    *,
    sample: np.ndarray | None = None,
    tolerance: float = 0.004,
    iterations: int = 300,
    seed: int = 0,
) -> TablePlane:
    """Fits the table plane to depth points.

    Args:
        depth: Depth [m], shape (H, W); 0 or NaN = no reading.
        camera: Pinhole intrinsics of the depth image.
        sample: Pixels that show the table, shape (H, W) bool; default: the image border
            (:func:`border_mask`), where a centred cloth is not.
        tolerance: RANSAC inlier distance [m] (a few times the sensor noise).
        iterations: RANSAC hypotheses.
        seed: Seed of the RANSAC sampling (the fit is deterministic).

    Raises:
        ValueError: If fewer than 50 valid table points are available.
    """
    points = camera_points(depth, camera)
    sample = border_mask(depth.shape) if sample is None else np.asarray(sample, bool)
    candidates = points[sample & np.isfinite(points[..., 2])]
    if len(candidates) < 50:
        raise ValueError(
            f"only {len(candidates)} valid depth readings on the table; cannot fit its plane "
            "(is the depth map empty, or the cloth covering the whole border?)"
        )
    rng = np.random.default_rng(seed)
    best, best_count = None, -1
    for _ in range(iterations):
        a, b, c = candidates[rng.choice(len(candidates), 3, replace=False)]
        normal = np.cross(b - a, c - a)
        norm = np.linalg.norm(normal)
        if norm < 1e-12:
            continue
        normal /= norm
        count = int(np.sum(np.abs((candidates - a) @ normal) < tolerance))
        if count > best_count:
            best, best_count = (normal, a), count
    if best is None:
        raise ValueError("the table points are degenerate (collinear); cannot fit a plane")
    normal, anchor = best
    inliers = candidates[np.abs((candidates - anchor) @ normal) < tolerance]
    centre = inliers.mean(axis=0)
    _, _, vt = np.linalg.svd(inliers - centre, full_matrices=False)
    normal = vt[-1]
    if normal[2] > 0:  # point toward the camera (camera looks along +z)
        normal = -normal
    offset = -float(normal @ centre)
    residual = float(np.sqrt(np.mean(((inliers - centre) @ normal) ** 2)))
    return TablePlane(normal, offset, len(inliers) / len(candidates), residual)


def height_above_table(depth: np.ndarray, camera: Camera, plane: TablePlane) -> np.ndarray:
    """Height of every pixel's surface above the table plane [m], shape (H, W); NaN where
    depth is missing."""
    return camera_points(depth, camera) @ plane.normal + plane.offset


def plane_depth(camera: Camera, plane: TablePlane) -> np.ndarray:
    """Depth at which every pixel's ray meets the table plane [m], shape (H, W)."""
    v, u = np.mgrid[0 : camera.height, 0 : camera.width].astype(np.float64)
    rays = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], -1)
    along = rays @ plane.normal
    with np.errstate(divide="ignore"):
        return np.where(along < 0, -plane.offset / along, np.nan)


def table_pixel_area(camera: Camera, plane: TablePlane) -> np.ndarray:
    """Area of the table under every pixel [m^2], shape (H, W): ``z^2 / (fx fy |n . r|)`` with
    ``r = ((u - cx) / fx, (v - cy) / fy, 1)`` and ``z`` the plane's depth; exact for a tilted
    camera, where ``z^2 / (fx fy)`` undercounts."""
    v, u = np.mgrid[0 : camera.height, 0 : camera.width].astype(np.float64)
    rays = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], -1)
    z = plane_depth(camera, plane)
    return z**2 / (camera.fx * camera.fy * np.abs(rays @ plane.normal))


def layers_from_height(
    height: np.ndarray, mask: np.ndarray, thickness: float, smoothing: int = 5
) -> np.ndarray:
    """Layer count per pixel from the height above the table, shape (H, W), uint8.

    Outside ``mask`` 0; inside, ``round(h / thickness)`` of the median-filtered height, at
    least 1 (a pixel of cloth is one layer even where noise puts it at the table). The
    median filter (``smoothing`` px) removes sensor noise of a few mm before rounding.

    Args:
        height: Height above the table [m], shape (H, W); NaN where unknown.
        mask: Cloth pixels, shape (H, W).
        thickness: Thickness of one layer [m].
        smoothing: Side of the median filter [px] (odd; 1 = none).
    """
    if not thickness > 0:
        raise ValueError(f"thickness must be positive, got {thickness}")
    mask = np.asarray(mask, bool)
    filled = np.where(np.isfinite(height), height, 0.0).astype(np.float32)
    if smoothing > 1:
        filled = cv2.medianBlur(filled, int(smoothing) | 1)
    layers = np.clip(np.rint(filled / thickness), 1, 255).astype(np.uint8)
    return np.where(mask, layers, 0).astype(np.uint8)


def _clean(mask: np.ndarray, min_fraction: float = 0.002) -> np.ndarray:
    """Opens and closes a mask, keeps its largest component, fills its holes."""
    size = max(3, int(round(0.01 * min(mask.shape))) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, kernel)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count <= 1 or stats[1:, cv2.CC_STAT_AREA].max() < min_fraction * mask.size:
        return np.zeros(mask.shape, bool)
    largest = labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    contours, _ = cv2.findContours(
        largest.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    filled = np.zeros(mask.shape, np.uint8)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled.astype(bool)


def colour_distance_to_table(rgb: np.ndarray) -> np.ndarray:
    """Per-pixel colour distance to the table, learned from the image border, in units of
    the table's own colour spread (robust: median and MAD in CIE Lab), shape (H, W)."""
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float64)
    ring = lab[border_mask(rgb.shape[:2])]
    centre = np.median(ring, axis=0)
    spread = 1.4826 * np.median(np.abs(ring - centre), axis=0) + 2.0  # + sensor/JPEG floor
    return np.sqrt((((lab - centre) / spread) ** 2).sum(axis=-1))


def segment_cloth(
    rgb: np.ndarray,
    *,
    depth: np.ndarray | None = None,
    camera: Camera | None = None,
    plane: TablePlane | None = None,
    min_height: float = 0.0012,
    grabcut: bool = True,
) -> np.ndarray:
    """A cloth mask of one image, shape (H, W) bool (the largest cloth region, holes filled).

    With depth and intrinsics, cloth is what rises more than ``min_height`` above the table
    plane (fitted if not given); without depth, it is what differs in colour from the table
    (:func:`colour_distance_to_table`, Otsu's threshold), refined by GrabCut seeded with that
    mask unless ``grabcut=False``.

    Args:
        rgb: Colour image, shape (H, W, 3), uint8.
        depth: Depth [m], shape (H, W), optional.
        camera: Pinhole intrinsics of ``depth``.
        plane: The table plane, if already fitted.
        min_height: Height above the table that counts as cloth [m], after a 5 px median
            filter (which brings 2 mm of sensor noise down to about 0.5 mm).
        grabcut: Refine the colour mask with GrabCut.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be a uint8 image (H, W, 3), got {rgb.shape} {rgb.dtype}")
    if depth is not None:
        if camera is None:
            raise ValueError("segmenting by depth needs the camera intrinsics")
        plane = plane or fit_table_plane(depth, camera)
        height = np.nan_to_num(height_above_table(depth, camera, plane), nan=0.0)
        # A 5 px median filter removes single-pixel noise and missing readings first.
        height = cv2.medianBlur(height.astype(np.float32), 5)
        return _clean(height > min_height)
    distance = np.clip(colour_distance_to_table(rgb), 0, 50)
    scaled = (distance / 50 * 255).astype(np.uint8)
    threshold, _ = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    # Otsu splits table from cloth; never call table what is within 3 spreads of its colour.
    mask = _clean(scaled > max(threshold, 3.0 / 50 * 255))
    if not grabcut or not mask.any():
        return mask
    return _grabcut(rgb, mask)


def _grabcut(rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
    size = max(3, int(round(0.02 * min(mask.shape))) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    sure = cv2.erode(mask.astype(np.uint8), kernel).astype(bool)
    maybe = cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)
    labels = np.full(mask.shape, cv2.GC_BGD, np.uint8)
    labels[maybe] = cv2.GC_PR_BGD
    labels[mask] = cv2.GC_PR_FGD
    labels[sure] = cv2.GC_FGD
    labels[border_mask(mask.shape, 0.02)] = cv2.GC_BGD
    background, foreground = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.setRNGSeed(0)
    cv2.grabCut(
        cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
        labels,
        None,
        background,
        foreground,
        4,
        cv2.GC_INIT_WITH_MASK,
    )
    return _clean((labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD))
