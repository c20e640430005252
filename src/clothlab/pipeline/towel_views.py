"""What the work cell's cameras tell the towel pipeline (seed ``003_6657a2c65b0f0622.txt``):
the hanging towel's silhouette edge in the side camera's point cloud (the pretrace) and the
corner keypoints in the top camera's image."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clothlab.perception.keypoints import KeypointDetector
from clothlab.pipeline.towel_scene import TowelCell
from clothlab.render.camera import pixel_indices


def plane_normal(points: np.ndarray) -> np.ndarray:
    """Unit normal of the best-fit plane of ``points`` [m], shape (N, 3) (least variance)."""
    centred = points - points.mean(axis=0)
    return np.linalg.svd(centred, full_matrices=False)[2][-1]


def silhouette_edge(
    points: np.ndarray,
    hold: np.ndarray,
    depth: float,
    side: np.ndarray,
    patch: float = 0.03,
    min_patch_points: int = 6,
):
    """The hanging towel's edge below a held point, from a side camera's point cloud.

    Args:
        points: Cloth points the camera sees [m], shape (N, 3).
        hold: The held point [m], shape (3,).
        depth: How far below it to find the edge [m].
        side: Horizontal direction of the side to take the edge on, shape (3,).
        patch: The pads' frame comes from the points within this distance of the edge
            point [m]: a crumpled towel hangs far from flat, and the plane of all the cloth
            below the grasp was up to 90 degrees off the cloth at the edge (the pads then
            closed across the fabric and felt a thin strip of it).
        min_patch_points: With fewer points there, the plane of all of them is used.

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
    local = near[np.linalg.norm(near - ends[0], axis=1) < patch]
    seen_locally = len(local) >= min_patch_points
    if seen_locally:
        local_normal = plane_normal(local)
        if np.linalg.norm(local_normal - np.dot(local_normal, u) * u) > 0.1:
            normal = local_normal
    n = normal - np.dot(normal, u) * u
    n /= np.linalg.norm(n)
    v = np.cross(n, u)
    # v points out of the cloth, across the edge: away from the cloth next to the edge point
    # (or, with too little of it seen, along the side the edge was taken on).
    inward = local.mean(axis=0) - ends[0] if seen_locally else -across
    if np.dot(v, inward) > 0:
        n, v = -n, -v
    return ends[0], np.column_stack([u, v, n])


@dataclass(frozen=True)
class CornerDetections:
    """The corners the keypoint detector finds in one top image, strongest first.

    Attributes:
        points: Table points ``(x, y)`` [m], shape (K, 2).
        pixels: Their pixels ``(u, v)`` in the image [px], shape (K, 2).
        scores: Their heatmap scores [-], shape (K,).
        cloth: The image's cloth pixels (the towel's segmentation), shape (H, W) bool.
        pixels_per_metre: Image scale at the cloth's median depth [px/m].
    """

    points: np.ndarray
    pixels: np.ndarray
    scores: np.ndarray
    cloth: np.ndarray
    pixels_per_metre: float

    def __len__(self) -> int:
        return len(self.points)

    def with_corner(self, point: np.ndarray, pixel: np.ndarray) -> CornerDetections:
        """These detections and one more, known otherwise, at ``point`` [m] ``(x, y)`` and
        ``pixel`` [px] ``(u, v)`` (score 0)."""
        return CornerDetections(
            np.vstack([self.points, np.reshape(point, (1, 2))]),
            np.vstack([self.pixels, np.reshape(pixel, (1, 2))]),
            np.append(self.scores, 0.0),
            self.cloth,
            self.pixels_per_metre,
        )


def edge_ends(
    found: CornerDetections,
    start: np.ndarray,
    min_length: float,
    avoid: np.ndarray | None = None,
    avoid_reach: float = 0.04,
) -> tuple[int, int, float] | None:
    """The two detections of the edge that starts near ``start`` [m] ``(x, y)``: the one
    nearest it, and of those at least ``min_length`` [m] from that one, the one with the most
    outline evidence (:func:`outline_evidence`) and heatmap score together (both in [0, 1]:
    a corner folded over onto the towel shows no outline, and a crease can score high).

    Args:
        found: The detections.
        start: Where the edge starts [m] ``(x, y)``.
        min_length: Least distance between the two [m].
        avoid: No second corner lies within ``avoid_reach`` [m] of this point [m] ``(x, y)``
            (where a grasp let go that held the edge between its corners).
        avoid_reach: See ``avoid``.

    Returns:
        ``(first, second, evidence)`` (indices into ``found``), or ``None`` without a second.
    """
    if len(found) < 2:
        return None
    points = found.points
    first = int(np.argmin(np.linalg.norm(points - start, axis=1)))
    apart = np.linalg.norm(points - points[first], axis=1)
    clear = np.ones(len(found), dtype=bool)
    if avoid is not None:
        clear = np.linalg.norm(points - np.asarray(avoid)[:2], axis=1) > avoid_reach
    others = [k for k in range(len(found)) if k != first and apart[k] >= min_length and clear[k]]
    if not others:
        return None
    evidence = {k: outline_evidence(found, first, k) for k in others}
    second = max(others, key=lambda k: evidence[k] + float(found.scores[k]))
    return first, second, evidence[second]


class TrueCorners:
    """A perfect corner detector, for ablations: the towel's corners the top camera sees, read
    from the simulator's state, each with score 1. A corner folded under or covered by
    cloth is not seen, as no camera would see it. What the pipeline does with it bounds what
    a better keypoint detector could give."""

    def peaks(self, cell: TowelCell, max_corners: int) -> np.ndarray:
        """Rows ``(u, v, score)`` in the top image's pixels, shape (K, 3), K <= max_corners."""
        corners = cell.sim.mesh.corner_indices
        seen = cell.visible_corners(corners)
        pixels = cell.renderer("top").camera.project(cell.positions[corners[seen]])[0]
        return np.column_stack([pixels, np.ones(len(pixels))])[:max_corners]


def corner_detections(
    cell: TowelCell,
    detector: KeypointDetector | TrueCorners,
    threshold: float = 0.3,
    max_corners: int = 4,
) -> CornerDetections:
    """The (at most ``max_corners``) corners with a heatmap score of at least ``threshold``
    the detector finds in the top camera's image."""
    output = cell.look("top")
    camera = cell.renderer("top").camera
    if isinstance(detector, TrueCorners):
        peaks = detector.peaks(cell, max_corners)
    else:
        peaks = detector.detect(output.rgb[0], threshold, max_corners, mask=output.mask[0])
    depth = output.depth[0][pixel_indices(peaks[:, :2], output.depth[0].shape)].astype(float)
    points = camera.deproject(peaks[:, :2], depth)[:, :2] if len(peaks) else np.zeros((0, 2))
    seen = output.depth[0][output.mask[0] & (output.depth[0] > 0)]
    if camera.projection != "pinhole":
        scale = float(camera.fx)
    else:
        scale = float(camera.fx) / (float(np.median(seen)) if len(seen) else 1.0)
    return CornerDetections(points, peaks[:, :2], peaks[:, 2], output.mask[0].copy(), scale)


def with_outline_corners(
    found: CornerDetections,
    cell: TowelCell,
    max_angle: float,
    tolerance: float,
    score: float,
    separation: float = 0.03,
) -> CornerDetections:
    """``found`` and the sharp convex corners of the cloth's outline in the top image
    (:func:`clothlab.metrics.outline_corners`) farther than ``separation`` [m] from every
    detection, each with heatmap score ``score`` [-].

    Args:
        found: The detector's corners in the top camera's current image.
        cell: The work cell (its top camera's depth places an outline corner on the table).
        max_angle: Largest interior angle of an outline corner [deg].
        tolerance: The outline's polygon stays within this of its contour [m].
        score: See above.
        separation: See above.
    """
    from clothlab.metrics import outline_corners

    pixels = outline_corners(found.cloth, tolerance * found.pixels_per_metre, max_angle)
    if len(pixels) == 0:
        return found
    output = cell.look("top")
    depth = output.depth[0][pixel_indices(pixels, output.depth[0].shape)].astype(float)
    seen = depth > 0
    pixels, depth = pixels[seen], depth[seen]
    points = cell.renderer("top").camera.deproject(pixels, depth)[:, :2]
    if len(found):
        apart = np.linalg.norm(points[:, None] - found.points[None], axis=2).min(axis=1)
        points, pixels = points[apart > separation], pixels[apart > separation]
    return CornerDetections(
        np.vstack([found.points, points]),
        np.vstack([found.pixels, pixels]),
        np.append(found.scores, np.full(len(points), score)),
        found.cloth,
        found.pixels_per_metre,
    )


def outline_evidence(
    detections: CornerDetections, first: int, second: int, offset: float = 0.02
) -> float:
    """How much the segment between two detections looks like an exposed edge of the towel:
    the fraction of points along its middle 70 % with cloth ``offset`` [m] to one side and
    table to the other (the side that holds for more of them) [-], in [0, 1]. A crease or a
    fold corner inside the crumpled towel has cloth on both sides."""
    start, end = detections.pixels[first], detections.pixels[second]
    along = end - start
    length = float(np.linalg.norm(along))
    if length < 1e-6:
        return 0.0
    across = np.array([-along[1], along[0]]) / length * offset * detections.pixels_per_metre
    samples = start + np.linspace(0.15, 0.85, 24)[:, None] * along
    cloth = detections.cloth
    left = cloth[pixel_indices(samples + across, cloth.shape)]
    right = cloth[pixel_indices(samples - across, cloth.shape)]
    return float(max(np.mean(left & ~right), np.mean(right & ~left)))


__all__ = [
    "CornerDetections",
    "TrueCorners",
    "corner_detections",
    "edge_ends",
    "outline_evidence",
    "plane_normal",
    "silhouette_edge",
    "with_outline_corners",
]
