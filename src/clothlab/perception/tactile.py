"""Reading an IR tactile fingertip: calibration, adaptive threshold, dark-cluster centroid,
the cloth's edge and the corner test (seed ``003_6657a2c65b0f0622.txt``, after UnfoldIR and
Proesmans et al., arXiv 2306.05902; ``shared/specs/tactile-fingertip.md``).

Every function takes one reading of the 32 cells (values 0..255, 255 = nothing between the
fingertips) and the cells' centres ``(u, v)`` [m] in the sensor plane
(:func:`clothlab.render.tactile.cell_centres`); they work on real sensor readings as well as
on simulated ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Cluster means closer than this [counts] mean there is no edge between the fingertips.
MIN_CONTRAST = 80.0
#: Two cells are neighbours when their centres are closer than this many grid pitches.
NEIGHBOUR_PITCHES = 1.25


def _reading(values) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or len(values) < 4:
        raise ValueError(f"a reading must have shape (cells,), got {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError("the reading contains NaN or infinite values")
    return values


def calibrate(raw, open_reading) -> np.ndarray:
    """Raw photodiode values scaled so the open gripper reads 255: ``raw / open * 255``,
    clipped to 0..255, shape (cells,) uint8."""
    raw, open_reading = _reading(raw), _reading(open_reading)
    if raw.shape != open_reading.shape:
        raise ValueError(f"raw {raw.shape} and open {open_reading.shape} readings differ")
    if np.any(open_reading <= 0):
        raise ValueError("the open-gripper reading must be positive in every cell")
    return np.clip(np.rint(raw / open_reading * 255.0), 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class Threshold:
    """The adaptive threshold of one reading.

    Attributes:
        level: ``lambda``, midway between the dark and the bright cluster's means [counts].
        dark_mean: Mean of the values below the largest gap [counts].
        bright_mean: Mean of those above it [counts].
        contrast: ``bright_mean - dark_mean`` [counts].
        has_edge: Whether the clusters differ by at least :data:`MIN_CONTRAST`.
    """

    level: float
    dark_mean: float
    bright_mean: float
    contrast: float
    has_edge: bool


def adaptive_threshold(values, min_contrast: float = MIN_CONTRAST) -> Threshold:
    """Sorts the values, splits them at the largest gap, and puts ``lambda`` midway between the
    two clusters' means; no edge when the means differ by less than ``min_contrast``."""
    values = np.sort(_reading(values))
    split = int(np.argmax(np.diff(values))) + 1
    dark, bright = float(values[:split].mean()), float(values[split:].mean())
    contrast = bright - dark
    return Threshold(0.5 * (dark + bright), dark, bright, contrast, contrast >= min_contrast)


def dark_centroid(values, centres, level: float) -> np.ndarray | None:
    """Centre of the cells darker than ``level``, weighted by ``255 - value`` [m], shape (2,);
    ``None`` when no cell is darker."""
    values, centres = _reading(values), _centres(centres, values)
    dark = values < level
    if not np.any(dark):
        return None
    weights = 255.0 - values[dark]
    if weights.sum() <= 0:
        return centres[dark].mean(axis=0)
    return (weights[:, None] * centres[dark]).sum(axis=0) / weights.sum()


def _centres(centres, values: np.ndarray) -> np.ndarray:
    centres = np.asarray(centres, dtype=float)
    if centres.shape != (len(values), 2):
        raise ValueError(f"centres must have shape ({len(values)}, 2), got {centres.shape}")
    return centres


def neighbour_pairs(centres) -> np.ndarray:
    """Index pairs ``(i, j)``, ``i < j``, of neighbouring cells of a grid, shape (N, 2)."""
    centres = np.asarray(centres, dtype=float)
    distance = np.linalg.norm(centres[:, None] - centres[None], axis=2)
    pitch = np.min(distance[distance > 0])
    i, j = np.nonzero(np.triu(distance <= NEIGHBOUR_PITCHES * pitch, k=1))
    return np.stack([i, j], axis=1)


def edge_points(values, centres, level: float) -> np.ndarray:
    """Where the reading crosses ``level`` between neighbouring cells, by linear
    interpolation of the two values along the line between their centres [m], shape (K, 2)."""
    values, centres = _reading(values), _centres(centres, values)
    pairs = neighbour_pairs(centres)
    a, b = values[pairs[:, 0]], values[pairs[:, 1]]
    crossing = (a < level) != (b < level)
    pairs, a, b = pairs[crossing], a[crossing], b[crossing]
    fraction = (level - a) / (b - a)
    return centres[pairs[:, 0]] + fraction[:, None] * (centres[pairs[:, 1]] - centres[pairs[:, 0]])


@dataclass(frozen=True)
class LineFit:
    """A total-least-squares line through points.

    Attributes:
        point: A point on the line (the points' mean) [m], shape (2,).
        direction: Unit direction, pointing to ``+u`` (or ``+v`` if vertical), shape (2,).
        rms: Root-mean-square distance of the points from the line [m].
    """

    point: np.ndarray
    direction: np.ndarray
    rms: float

    @property
    def angle(self) -> float:
        """Angle of the line from the ``u`` axis [rad], in (-pi/2, pi/2]."""
        return math.atan2(self.direction[1], self.direction[0])


def fit_line(points) -> LineFit:
    """The total-least-squares line through two or more points ``(u, v)`` [m]."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise ValueError(f"a line needs at least two points (K, 2), got {points.shape}")
    mean = points.mean(axis=0)
    _, singular, vt = np.linalg.svd(points - mean, full_matrices=False)
    direction = vt[0]
    if direction[0] < 0 or (direction[0] == 0 and direction[1] < 0):
        direction = -direction
    residual = singular[1] if len(singular) > 1 else 0.0
    return LineFit(mean, direction, float(residual / math.sqrt(len(points))))


@dataclass(frozen=True)
class Corner:
    """The best two-half-line fit of an edge.

    Attributes:
        apex: Where the two lines meet [m], shape (2,), or the breakpoint if they are parallel.
        angle: Angle between the two half-lines' directions [rad]: 0 for a straight edge.
        rms: Root-mean-square distance of the points from their half-line [m].
        score: ``1 - rms / rms_of_one_line``: near 1 when two lines explain a kinked edge
            far better than one, near 0 for a straight edge.
    """

    apex: np.ndarray
    angle: float
    rms: float
    score: float


def fit_corner(points, min_points: int = 3) -> Corner | None:
    """Fits two lines to the edge points split at their best breakpoint along the edge's main
    direction; ``None`` with fewer than ``2 * min_points`` points."""
    points = np.asarray(points, dtype=float)
    if len(points) < 2 * min_points:
        return None
    line = fit_line(points)
    order = np.argsort((points - line.point) @ line.direction)
    ordered = points[order]
    best = None
    for split in range(min_points, len(points) - min_points + 1):
        first, second = fit_line(ordered[:split]), fit_line(ordered[split:])
        squared = first.rms**2 * split + second.rms**2 * (len(points) - split)
        if best is None or squared < best[0]:
            best = (squared, first, second, split)
    squared, first, second, split = best
    rms = math.sqrt(squared / len(points))
    cosine = abs(float(first.direction @ second.direction))
    angle = math.acos(min(1.0, cosine))
    matrix = np.stack([first.direction, -second.direction], axis=1)
    if abs(np.linalg.det(matrix)) > 1e-9:
        t = np.linalg.solve(matrix, second.point - first.point)
        apex = first.point + t[0] * first.direction
    else:
        apex = 0.5 * (ordered[split - 1] + ordered[split])
    score = 1.0 - rms / line.rms if line.rms > 0 else 0.0
    return Corner(apex, angle, rms, float(score))


@dataclass(frozen=True)
class TactileEstimate:
    """What one reading says about the cloth between the fingertips.

    Attributes:
        threshold: The adaptive threshold.
        dark_fraction: Share of the cells darker than the threshold [-] (0 if no edge).
        centroid: Dark-cluster centre ``(u, v)`` [m], or ``None``.
        edge: The edge line, or ``None`` (no edge, or fewer than two crossings).
        corner: The two-half-line fit, or ``None``.
    """

    threshold: Threshold
    dark_fraction: float
    centroid: np.ndarray | None
    edge: LineFit | None
    corner: Corner | None


def estimate(values, centres, min_contrast: float = MIN_CONTRAST) -> TactileEstimate:
    """Threshold, dark-cluster centroid, edge line and corner fit of one reading."""
    values = _reading(values)
    threshold = adaptive_threshold(values, min_contrast)
    if not threshold.has_edge:
        # Uniform reading: all covered (dark) or nothing held (bright).
        covered = 1.0 if threshold.bright_mean < 255.0 - min_contrast else 0.0
        centroid = np.mean(_centres(centres, values), axis=0) if covered else None
        return TactileEstimate(threshold, covered, centroid, None, None)
    points = edge_points(values, centres, threshold.level)
    edge = fit_line(points) if len(points) >= 2 else None
    return TactileEstimate(
        threshold,
        float(np.mean(values < threshold.level)),
        dark_centroid(values, centres, threshold.level),
        edge,
        fit_corner(points),
    )
