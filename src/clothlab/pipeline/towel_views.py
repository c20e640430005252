"""What the work cell's cameras tell the towel pipeline (seed ``003_6657a2c65b0f0622.txt``):
the hanging towel's silhouette edge in the side camera's point cloud (the pretrace) and the
corner keypoints in the top camera's image."""

from __future__ import annotations

import numpy as np

from clothlab.perception.keypoints import KeypointDetector
from clothlab.pipeline.towel_scene import TowelCell


def plane_normal(points: np.ndarray) -> np.ndarray:
    """Unit normal of the best-fit plane of ``points`` [m], shape (N, 3) (least variance)."""
    centred = points - points.mean(axis=0)
    return np.linalg.svd(centred, full_matrices=False)[2][-1]


def silhouette_edge(points: np.ndarray, hold: np.ndarray, depth: float, side: np.ndarray):
    """The hanging towel's edge below a held point, from a side camera's point cloud.

    Args:
        points: Cloth points the camera sees [m], shape (N, 3).
        hold: The held point [m], shape (3,).
        depth: How far below it to find the edge [m].
        side: Horizontal direction of the side to take the edge on, shape (3,).

    Returns:
        ``(point, rotation)``: the edge point [m] and the pads' frame there, columns ``u``
        (down along the edge), ``v`` (out of the cloth, across the edge), ``n`` (the cloth's
        normal); ``None`` if the camera sees too little cloth there.
    """
    near = points[np.linalg.norm(points - hold, axis=1) < depth + 0.08]
    if len(near) < 10:
        return None
    normal = plane_normal(near)
    across = np.cross([0.0, 0.0, 1.0], normal)
    if np.linalg.norm(across) < 1e-6:
        return None
    across /= np.linalg.norm(across)
    if np.dot(across, side) < 0:
        across = -across
    ends = []
    for drop in (depth, depth + 0.03):
        band = near[np.abs(near[:, 2] - (hold[2] - drop)) < 0.01]
        if len(band) == 0:
            return None
        ends.append(band[np.argmax((band - hold) @ across)])
    u = ends[1] - ends[0]
    if np.linalg.norm(u) < 1e-6:
        return None
    u /= np.linalg.norm(u)
    n = normal - np.dot(normal, u) * u
    n /= np.linalg.norm(n)
    v = np.cross(n, u)
    if np.dot(v, across) < 0:  # v points out of the cloth, across the edge
        n, v = -n, -v
    return ends[0], np.column_stack([u, v, n])


def detect_corners(
    cell: TowelCell, detector: KeypointDetector, threshold: float = 0.3
) -> np.ndarray:
    """Table points ``(x, y)`` [m] of the (at most four) corners the detector finds in the
    top image with a heatmap score of at least ``threshold``, strongest first, shape (K, 2)."""
    output = cell.look("top")
    camera = cell.renderer("top").camera
    peaks = detector.detect(output.rgb[0], threshold, max_keypoints=4)
    if len(peaks) == 0:
        return np.zeros((0, 2))
    columns = np.clip(np.rint(peaks[:, 0]).astype(int), 0, camera.width - 1)
    rows = np.clip(np.rint(peaks[:, 1]).astype(int), 0, camera.height - 1)
    depth = output.depth[0][rows, columns].astype(float)
    return camera.deproject(peaks[:, :2], depth)[:, :2]


__all__ = ["detect_corners", "plane_normal", "silhouette_edge"]
