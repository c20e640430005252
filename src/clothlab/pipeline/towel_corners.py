"""The towel's corners as a rectangle, for seed 003's alignment and folds (seed
``003_6657a2c65b0f0622.txt``, "Folding"): corner order, the towel's turn, the quadrilateral of
detected corners the towel's outline follows, a rectangle completed from three corners, and
the fold that halves a rectangle. Pure geometry on points [m] and pixels [px]; no simulator.
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np

from clothlab.pipeline.towel_views import CornerDetections, outline_evidence


def counter_clockwise(points: np.ndarray) -> np.ndarray:
    """The order of points ``(x, y)`` counter-clockwise around their centre (from the -x
    axis), indices, shape (K,)."""
    offsets = points - points.mean(axis=0)
    return np.argsort(np.arctan2(offsets[:, 1], offsets[:, 0]))


def order_corners(points: np.ndarray) -> np.ndarray:
    """Four corner points ``(x, y)`` counter-clockwise around their centre, the first edge
    (corners 0-1) a short one, shape (4, 2)."""
    points = np.asarray(points, dtype=float)
    if points.shape != (4, 2):
        raise ValueError(f"need four corners (4, 2), got {points.shape}")
    ordered = points[counter_clockwise(points)]
    first = np.linalg.norm(ordered[1] - ordered[0])
    second = np.linalg.norm(ordered[2] - ordered[1])
    return ordered if first <= second else np.roll(ordered, -1, axis=0)


def towel_turn(corners: np.ndarray, square_ratio: float = 0.8) -> float:
    """How far a towel's long edges (corners 1-2 of :func:`order_corners`) are turned from
    the table's y axis [rad], in [0, pi/2]; a towel whose short edges are at least
    ``square_ratio`` of its long ones is taken for a square, whose either pair of edges
    counts, in [0, pi/4]."""
    a, b, c, d = np.asarray(corners, dtype=float)
    long_axis = c - b
    turn = abs(math.atan2(long_axis[0], long_axis[1]))
    turn = min(turn, math.pi - turn)
    short = np.linalg.norm(b - a) + np.linalg.norm(d - c)
    long = np.linalg.norm(c - b) + np.linalg.norm(a - d)
    if short >= square_ratio * long:
        turn = min(turn, 0.5 * math.pi - turn)
    return turn


def quadrilateral_fill(cloth: np.ndarray, pixels: np.ndarray) -> float:
    """Intersection over union of the quadrilateral of four pixels ``(u, v)`` [px], shape
    (4, 2), in their order, with the cloth pixels ``cloth``, shape (H, W) bool [-]."""
    inside = np.zeros(cloth.shape, dtype=np.uint8)
    cv2.fillPoly(inside, [np.round(pixels).astype(np.int32).reshape(-1, 1, 2)], 1)
    inside = inside.astype(bool)
    union = int(np.count_nonzero(inside | cloth))
    return int(np.count_nonzero(inside & cloth)) / union if union else 0.0


def _outline_key(found: CornerDetections, chosen: np.ndarray, side) -> float:
    """Mean outline evidence of the sides of ``found``'s quadrilateral ``chosen`` (indices,
    counter-clockwise) times its fill of the towel [-]."""
    sides = [side(int(chosen[k]), int(chosen[(k + 1) % 4])) for k in range(4)]
    return float(np.mean(sides)) * quadrilateral_fill(found.cloth, found.pixels[chosen])


def outlined_quadrilateral(found: CornerDetections) -> np.ndarray | None:
    """The four detections whose quadrilateral the towel's outline follows best: the most
    :func:`~clothlab.pipeline.towel_views.outline_evidence` along its four sides times its
    :func:`quadrilateral_fill` of the towel (then the strongest), as indices into ``found``,
    shape (4,); ``None`` with fewer than four. A crease or a fold inside the towel detected
    as a corner puts a side across the cloth; four detections along one edge of the towel
    make a sliver whose sides all follow the outline but which covers little of the towel."""
    chosen = _best_quadrilateral(found)
    return None if chosen is None else chosen[0]


def _best_quadrilateral(found: CornerDetections) -> tuple[np.ndarray, float] | None:
    if len(found) < 4:
        return None
    evidence: dict[tuple[int, int], float] = {}  # of a side, shared by the quadrilaterals

    def side(first: int, second: int) -> float:
        if (first, second) not in evidence:
            evidence[first, second] = outline_evidence(found, first, second)
        return evidence[first, second]

    best, best_key = None, None
    for subset in itertools.combinations(range(len(found)), 4):
        chosen = np.array(subset)
        chosen = chosen[counter_clockwise(found.points[chosen])]
        key = (round(_outline_key(found, chosen, side), 6), float(found.scores[chosen].sum()))
        if best_key is None or key > best_key:
            best, best_key = chosen, key
    return best, best_key[0]


def framed_rectangle(
    found: CornerDetections, inferred_weight: float = 0.9
) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The towel's four corners: the :func:`outlined_quadrilateral` of the detections, or a
    rectangle completed from three of them (:func:`completed_rectangle`) where its outline
    score (outline evidence times fill), weighted by ``inferred_weight`` [-], is higher. A
    corner folded under, or detected off the towel (the edge of a flap), leaves four
    detections whose quadrilateral lies across the towel.

    Returns:
        ``(corners, inferred)``: the four corners [m] ``(x, y)``, shape (4, 2), and the one
        of them only inferred (``None`` if all four were detected); ``None`` if neither
        four detections nor three of a rectangle are there.
    """
    best = _best_quadrilateral(found)
    corners, inferred = (None, None) if best is None else (found.points[best[0]], None)
    best_score = -1.0 if best is None else best[1]
    for triple in itertools.combinations(range(len(found)), 3):
        completed = completed_rectangle(found.points[list(triple)])
        pixels = completed_rectangle(found.pixels[list(triple)])  # the same corner, in pixels
        if completed is None or pixels is None:
            continue
        extended = found.with_corner(completed[3], pixels[3])
        chosen = np.array([*triple, len(found)])
        chosen = chosen[counter_clockwise(extended.points[chosen])]

        def side(first: int, second: int, extended=extended) -> float:
            return outline_evidence(extended, first, second)

        score = inferred_weight * _outline_key(extended, chosen, side)
        if score > best_score:
            corners, inferred, best_score = completed, completed[3], score
    return None if corners is None else (corners, inferred)


def completed_rectangle(points: np.ndarray, max_skew: float = math.radians(20.0)):
    """A rectangle's four corners from three of them [m] ``(x, y)``, shape (3, 2): the one
    opposite the longest of their distances is the right angle, and the fourth lies across
    from it. Shape (4, 2), or ``None`` where that angle is more than ``max_skew`` [rad] off
    90 degrees (three detections that are not three corners of a rectangle)."""
    points = np.asarray(points, dtype=float)
    opposite = [np.linalg.norm(points[(k + 1) % 3] - points[(k + 2) % 3]) for k in range(3)]
    k = int(np.argmax(opposite))
    vertex, first, second = points[k], points[(k + 1) % 3], points[(k + 2) % 3]
    legs = first - vertex, second - vertex
    cosine = float(np.dot(*legs) / (np.linalg.norm(legs[0]) * np.linalg.norm(legs[1]) + 1e-12))
    if abs(cosine) > math.sin(max_skew):
        return None
    return np.vstack([points, first + second - vertex])


def halving_fold(corners: np.ndarray, axis: np.ndarray):
    """The fold that halves a rectangle along ``axis``: the two corners farthest along it are
    grasped and carried onto the two nearest, over the line between them.

    Returns:
        ``(grasps, (line_a, line_b))``: the grasped corners (2, 2) and two points of the
        fold line [m].
    """
    corners = np.asarray(corners, dtype=float)
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    across = np.array([-axis[1], axis[0]])
    order = np.argsort(corners @ axis)
    targets, grasps = corners[order[:2]], corners[order[2:]]
    grasps = grasps[np.argsort(grasps @ across)]
    targets = targets[np.argsort(targets @ across)]
    middles = 0.5 * (grasps + targets)
    return grasps, (middles[0], middles[1])
