"""Perception of a hanging cloth from one RGB-D observation of ``clothlab/UnfoldAir-v0``: the
cloth mask from depth, 3-D points of pixels, and grasp poses from the depth around a pixel.

Everything here uses only the observation (image, intrinsics, extrinsics, grippers), so it
works the same on a real camera's frames.
"""

from __future__ import annotations

import numpy as np

#: Workspace of the hanging cloth [m]: pixels whose 3-D point lies outside are background.
WORKSPACE = ((-0.6, 1.0), (-0.9, 0.9), (0.04, 1.6))


def pixel_points(observation: dict) -> np.ndarray:
    """World point of every pixel [m], shape (H, W, 3) (NaN where there is no depth)."""
    depth = np.asarray(observation["depth"], dtype=float)
    k = np.asarray(observation["intrinsics"], dtype=float)
    pose = np.asarray(observation["extrinsics"], dtype=float)
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w].astype(float)
    camera = np.stack(
        [(u - k[0, 2]) / k[0, 0] * depth, (v - k[1, 2]) / k[1, 1] * depth, depth], axis=-1
    )
    world = camera @ pose[:3, :3].T + pose[:3, 3]
    world[depth <= 0] = np.nan
    return world


def holding_gripper(observation: dict) -> np.ndarray:
    """Position of the gripper that holds the cloth [m], shape (3,) (the left one, gripper 1,
    if the observation says none holds)."""
    held = np.asarray(observation["held"]) > 0.5
    grippers = np.asarray(observation["grippers"], dtype=float)
    return grippers[int(np.argmax(held))] if held.any() else grippers[1]


def cloth_mask(observation: dict, points: np.ndarray | None = None) -> np.ndarray:
    """Cloth pixels: a depth reading whose point lies in :data:`WORKSPACE`, bool (H, W)
    (``points``: :func:`pixel_points` of the observation, if already computed)."""
    points = pixel_points(observation) if points is None else points
    inside = np.all(np.isfinite(points), axis=-1)
    for axis, (low, high) in enumerate(WORKSPACE):
        with np.errstate(invalid="ignore"):
            inside &= (points[..., axis] >= low) & (points[..., axis] <= high)
    return inside


def project(observation: dict, points: np.ndarray) -> np.ndarray:
    """World points [m] (..., 3) to pixel coordinates (u, v) [px], shape (..., 2)."""
    k = np.asarray(observation["intrinsics"], dtype=float)
    pose = np.asarray(observation["extrinsics"], dtype=float)
    camera = (np.asarray(points, dtype=float) - pose[:3, 3]) @ pose[:3, :3]
    z = np.maximum(camera[..., 2], 1e-9)
    return np.stack(
        [k[0, 0] * camera[..., 0] / z + k[0, 2], k[1, 1] * camera[..., 1] / z + k[1, 2]], axis=-1
    )


def nearest_cloth_pixel(mask: np.ndarray, pixel: np.ndarray) -> tuple[int, int]:
    """The cloth pixel nearest to ``pixel`` (u, v) [px]; the pixel itself if the mask is empty."""
    vs, us = np.nonzero(mask)
    if len(us) == 0:
        return int(round(pixel[0])), int(round(pixel[1]))
    i = int(np.argmin((us - pixel[0]) ** 2 + (vs - pixel[1]) ** 2))
    return int(us[i]), int(vs[i])


def edge_pose(
    point: np.ndarray,
    normal: np.ndarray,
    inward: np.ndarray,
    reference: np.ndarray,
    inset: float = 0.015,
) -> tuple[np.ndarray, np.ndarray]:
    """An edge grasp: jaws closing along ``normal``, approaching along ``inward`` projected
    into the tangent plane; of the two jaw orientations the one nearer ``reference`` (a
    rotation: the front camera's axes, which a zero grasp action means), and where ``inward``
    lies along the normal, the approach is ``reference``'s z axis projected into the plane.

    Returns:
        TCP position [m], shape (3,), and world-from-TCP rotation, shape (3, 3).
    """
    n = np.asarray(normal, dtype=float)
    n = n / max(np.linalg.norm(n), 1e-12)
    approach = np.asarray(inward, dtype=float) - np.dot(inward, n) * n
    if np.linalg.norm(approach) < 1e-6:
        nominal = np.asarray(reference)[:, 2]
        approach = nominal - np.dot(nominal, n) * n
    approach /= max(np.linalg.norm(approach), 1e-12)
    best_score, best = -np.inf, np.eye(3)
    for sign in (1.0, -1.0):
        closing = sign * n
        rotation = np.column_stack([closing, np.cross(approach, closing), approach])
        score = float(np.trace(np.asarray(reference).T @ rotation))
        if score > best_score:
            best_score, best = score, rotation
    return np.asarray(point, dtype=float) + inset * approach, best


def depth_grasp_pose(
    observation: dict,
    mask: np.ndarray,
    pixel: tuple[int, int],
    radius: float = 0.06,
    points: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """An edge grasp at a cloth pixel, its normal and inward direction estimated from depth.

    The normal is the least-variance axis of the cloth points within ``radius`` [m] of the
    pixel's point; the approach points from the pixel toward their centroid.

    ``points``: :func:`pixel_points` of the observation, if already computed.

    Returns:
        TCP position [m], shape (3,), and rotation, shape (3, 3).
    """
    points = pixel_points(observation) if points is None else points
    reference = np.asarray(observation["extrinsics"], dtype=float)[:3, :3]  # camera axes
    u, v = pixel
    cloth = points[mask]
    point = points[v, u]
    if not np.all(np.isfinite(point)):
        point = cloth[np.argmin(np.sum((cloth - np.nanmean(cloth, axis=0)) ** 2, axis=1))]
    near = cloth[np.linalg.norm(cloth - point, axis=1) < radius]
    if len(near) < 4:
        return edge_pose(point, -reference[:, 2], reference[:, 2], reference)
    centred = near - near.mean(axis=0)
    _, _, axes = np.linalg.svd(centred, full_matrices=False)
    return edge_pose(point, axes[2], near.mean(axis=0) - point, reference)
