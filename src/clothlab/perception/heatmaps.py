"""Keypoints as Gaussian blobs on heatmaps, and back (seed ``003_6657a2c65b0f0622.txt``,
"Keypoint detection", after Lips et al.: every keypoint becomes a Gaussian blob on a target
heatmap, a network regresses the heatmap with pixel-wise binary cross-entropy, and the
keypoints are the heatmap's peaks).

Pixel coordinates are ``(u, v)``: column then row, the centre of pixel ``(i, j)`` at
``(j, i)``, as in :mod:`clothlab.render.camera`.
"""

from __future__ import annotations

import cv2
import numpy as np


def gaussian_heatmap(points, shape: tuple[int, int], sigma: float) -> np.ndarray:
    """The target heatmap of keypoints: at each pixel the largest of the keypoints' blobs
    ``exp(-d^2 / (2 sigma^2))``, so two nearby keypoints stay two peaks.

    Args:
        points: Keypoints ``(u, v)`` [px], shape (K, 2); K may be 0.
        shape: ``(H, W)`` of the heatmap.
        sigma: Blob standard deviation [px].

    Returns:
        Heatmap in [0, 1], shape (H, W), float32.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(points)):
        raise ValueError("keypoints contain NaN or infinite values")
    if not sigma > 0:
        raise ValueError(f"sigma must be positive [px], got {sigma}")
    height, width = (int(s) for s in shape)
    if height < 1 or width < 1:
        raise ValueError(f"shape must be (H, W) with H, W >= 1, got {shape}")
    heatmap = np.zeros((height, width), dtype=np.float32)
    rows = np.arange(height, dtype=float)[:, None]
    columns = np.arange(width, dtype=float)[None, :]
    for u, v in points:
        blob = np.exp(-((columns - u) ** 2 + (rows - v) ** 2) / (2.0 * sigma**2))
        np.maximum(heatmap, blob.astype(np.float32), out=heatmap)
    return heatmap


def heatmap_peaks(
    heatmap, threshold: float = 0.3, min_distance: int = 3, max_peaks: int | None = None
) -> np.ndarray:
    """Keypoints read from a heatmap: local maxima above ``threshold``, each the only one
    within ``min_distance`` px (a square window), refined to sub-pixel precision by a
    parabola through the peak and its neighbours along each axis.

    Args:
        heatmap: Scores in [0, 1], shape (H, W).
        threshold: Least score of a keypoint.
        min_distance: Half-size of the suppression window [px].
        max_peaks: Keep at most this many, strongest first.

    Returns:
        Rows ``(u, v, score)``, strongest first, shape (K, 3).
    """
    heatmap = np.asarray(heatmap, dtype=np.float32)
    if heatmap.ndim != 2:
        raise ValueError(f"heatmap must have shape (H, W), got {heatmap.shape}")
    if not np.all(np.isfinite(heatmap)):
        raise ValueError("heatmap contains NaN or infinite values")
    if int(min_distance) != min_distance or min_distance < 1:
        raise ValueError(f"min_distance must be an integer >= 1 [px], got {min_distance}")
    size = 2 * int(min_distance) + 1
    dilated = cv2.dilate(heatmap, np.ones((size, size), np.uint8))
    peaks = (heatmap >= dilated) & (heatmap > threshold)
    rows, columns = np.nonzero(peaks)
    scores = heatmap[rows, columns]
    order = np.argsort(-scores, kind="stable")
    rows, columns, scores = rows[order], columns[order], scores[order]
    # Plateaus (equal neighbours) give several maxima: keep the first of each window.
    kept: list[int] = []
    for k in range(len(rows)):
        if all(
            max(abs(rows[k] - rows[m]), abs(columns[k] - columns[m])) > min_distance for m in kept
        ):
            kept.append(k)
        if max_peaks is not None and len(kept) >= max_peaks:
            break
    out = np.zeros((len(kept), 3))
    for n, k in enumerate(kept):
        i, j = int(rows[k]), int(columns[k])
        out[n] = (j + _vertex(heatmap, i, j, 0, 1), i + _vertex(heatmap, i, j, 1, 0), scores[k])
    return out


def _vertex(heatmap: np.ndarray, i: int, j: int, di: int, dj: int) -> float:
    """Offset of the parabola's vertex through three samples along one axis [px], in
    [-0.5, 0.5]; 0 at the image border."""
    height, width = heatmap.shape
    if not (0 <= i - di and i + di < height and 0 <= j - dj and j + dj < width):
        return 0.0
    before = float(heatmap[i - di, j - dj])
    centre = float(heatmap[i, j])
    after = float(heatmap[i + di, j + dj])
    curvature = before - 2.0 * centre + after
    if curvature >= 0:
        return 0.0
    return float(np.clip(0.5 * (before - after) / curvature, -0.5, 0.5))
