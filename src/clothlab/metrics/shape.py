"""Shape metrics of cloth masks: rectangularity and corners (OpenCV contours)."""

from __future__ import annotations

import cv2
import numpy as np

from clothlab.render.camera import Camera


def _largest_contour(mask) -> np.ndarray | None:
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise ValueError(f"mask must be one image (H, W), got shape {mask.shape}")
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    return max(contours, key=cv2.contourArea)


def rectangularity(mask) -> float:
    """Area of the cloth contour over the area of its minimum-area bounding rectangle [-].

    The folding reward of seed ``001_b15a5bf560fb09e7.txt``: 1 for a neatly folded rectangle,
    lower for irregular shapes; 0 for an empty mask. Uses the largest outer contour.
    """
    contour = _largest_contour(mask)
    if contour is None:
        return 0.0
    (_, _), (w, h), _ = cv2.minAreaRect(contour)
    # A pixel mask's contour runs through pixel centres; add half a pixel all round so a
    # filled rectangle scores 1 instead of slightly less.
    area = cv2.contourArea(contour) + 0.5 * cv2.arcLength(contour, True) + 1.0
    rect_area = (w + 1.0) * (h + 1.0)
    return float(min(1.0, area / rect_area)) if rect_area > 0 else 0.0


def mask_corners(mask, num_corners: int = 4) -> np.ndarray:
    """Corner candidates of a cloth mask for real images: vertices of a polygon fitted to the
    largest contour, simplified until at most ``num_corners`` remain.

    Returns:
        Pixel coordinates ``(u, v)`` [px], shape (K, 2) with K <= num_corners.
    """
    contour = _largest_contour(mask)
    if contour is None:
        return np.zeros((0, 2))
    perimeter = cv2.arcLength(contour, True)
    epsilon = 0.01 * perimeter
    polygon = cv2.approxPolyDP(contour, epsilon, True)
    while len(polygon) > num_corners and epsilon < perimeter:
        epsilon *= 1.5
        polygon = cv2.approxPolyDP(contour, epsilon, True)
    return polygon.reshape(-1, 2).astype(float)


def outline_corners(mask, tolerance: float, max_angle: float = 120.0) -> np.ndarray:
    """Sharp convex corners of a cloth mask's outline: vertices of the polygon fitted to its
    largest contour (Douglas-Peucker, no vertex farther than ``tolerance`` [px] from the
    contour) that turn outward with an interior angle of at most ``max_angle`` [deg].

    Unlike :func:`mask_corners` it keeps every such vertex, however many: on a crumpled
    towel the outline has more corners than the towel, and which are the towel's is left to
    the caller. A reflex (inward) vertex is never a towel corner seen from outside.

    Returns:
        Pixel coordinates ``(u, v)`` [px], shape (K, 2), in contour order.
    """
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0 px, got {tolerance}")
    if not 0 < max_angle <= 180:
        raise ValueError(f"max_angle must be in (0, 180] deg, got {max_angle}")
    contour = _largest_contour(mask)
    if contour is None:
        return np.zeros((0, 2))
    polygon = cv2.approxPolyDP(contour, tolerance, True).reshape(-1, 2).astype(float)
    if len(polygon) < 3:
        return np.zeros((0, 2))
    before = np.roll(polygon, 1, axis=0) - polygon
    after = np.roll(polygon, -1, axis=0) - polygon
    cosine = np.sum(before * after, axis=1) / (
        np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1) + 1e-12
    )
    angle = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
    # A convex vertex turns against the sign of the polygon's oriented area (image axes: v down).
    turn = before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0]
    winding = np.sign(cv2.contourArea(polygon.astype(np.float32), oriented=True))
    convex = turn * winding < 0
    return polygon[convex & (angle <= max_angle)]


def corner_visibility(
    points: np.ndarray, camera: Camera, depth: np.ndarray, tolerance: float = 0.006
):
    """Where cloth corners appear in an image and whether the camera sees them.

    Args:
        points: Corner positions [m], shape (..., K, 3).
        camera: The camera that took ``depth``.
        depth: Depth image [m], shape (..., H, W).
        tolerance: A corner is visible if it is at most this far behind the depth surface [m].

    Returns:
        ``(pixels, visible)``: pixel coordinates [px], shape (..., K, 2), and visibility,
        shape (..., K); corners outside the image are not visible.
    """
    pixels, corner_depth = camera.project(points)
    depth = np.asarray(depth, dtype=float)
    u = np.rint(pixels[..., 0]).astype(np.int64)
    v = np.rint(pixels[..., 1]).astype(np.int64)
    inside = (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
    uc, vc = np.clip(u, 0, camera.width - 1), np.clip(v, 0, camera.height - 1)
    batch = depth.shape[:-2]
    index = np.indices(batch + (points.shape[-2],))[:-1] if batch else ()
    seen = depth[(*index, vc, uc)] if batch else depth[vc, uc]
    visible = inside & (corner_depth <= seen + tolerance)
    return pixels, visible
