"""Keypoint detection scores: PCK and average precision (seed 003's keypoint detector).

Detections are rows ``(u, v, score)`` [px]; ground truth is ``(u, v)`` [px] of the visible
keypoints of one image. A detection is correct when it is matched to a ground-truth point
within ``radius`` px: detections are taken strongest first, each matched to the nearest
ground-truth point not yet matched (one detection per point, as in COCO / VOC matching).
"""

from __future__ import annotations

import numpy as np


def _as_detections(detections) -> np.ndarray:
    detections = np.asarray(detections, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(detections)):
        raise ValueError("detections contain NaN or infinite values")
    return detections


def match(detections, truth, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Greedy matching of one image's detections (K, 3) to its ground truth (M, 2).

    Returns:
        ``(correct, found)``: whether each detection, strongest first, is matched, shape (K,);
        whether each ground-truth point is, shape (M,). Detections are re-ordered by score.
    """
    if not radius > 0:
        raise ValueError(f"radius must be positive [px], got {radius}")
    detections = _as_detections(detections)
    truth = np.asarray(truth, dtype=float).reshape(-1, 2)
    order = np.argsort(-detections[:, 2], kind="stable")
    correct = np.zeros(len(detections), dtype=bool)
    found = np.zeros(len(truth), dtype=bool)
    for n, k in enumerate(order):
        if not len(truth):
            break
        distance = np.hypot(*(truth - detections[k, :2]).T)
        distance[found] = np.inf
        nearest = int(np.argmin(distance))
        if distance[nearest] <= radius:
            found[nearest] = True
            correct[n] = True
    return correct, found


def pck(detections: list, truths: list, radius: float) -> float:
    """Percentage of correct keypoints: the share of ground-truth points (over all images)
    matched by a detection within ``radius`` px; NaN without ground truth."""
    found = [match(d, t, radius)[1] for d, t in zip(detections, truths, strict=True)]
    total = sum(len(f) for f in found)
    return float(sum(f.sum() for f in found) / total) if total else float("nan")


def average_precision(detections: list, truths: list, radius: float) -> float:
    """Average precision of detections ranked by score over all images (VOC all-points
    interpolation: the area under the precision-recall curve with precision made
    monotonic); NaN without ground truth."""
    scores, correct = [], []
    total = 0
    for d, t in zip(detections, truths, strict=True):
        d = _as_detections(d)
        hits, _ = match(d, t, radius)
        scores.append(np.sort(d[:, 2])[::-1])
        correct.append(hits)
        total += len(np.asarray(t).reshape(-1, 2))
    if total == 0:
        return float("nan")
    scores, correct = np.concatenate(scores), np.concatenate(correct)
    order = np.argsort(-scores, kind="stable")
    hits = np.cumsum(correct[order])
    precision = hits / np.arange(1, len(hits) + 1)
    recall = hits / total
    precision = np.concatenate([[0.0], precision, [0.0]])
    recall = np.concatenate([[0.0], recall, [recall[-1] if len(recall) else 0.0]])
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    steps = np.nonzero(np.diff(recall))[0]
    return float(np.sum((recall[steps + 1] - recall[steps]) * precision[steps + 1]))
