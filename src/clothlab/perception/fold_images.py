"""Synthetic corner-fold layer images in the style of seed ``001_b15a5bf560fb09e7.txt``.

A 70x56 px rectangle with its top-left corner at (15, 22) on a 100x100 image is rotated by a
random angle in [0, 2 pi) and scaled by a random factor in [0.75, 1] about the image centre;
one corner is folded over along a random line through its two edges (at 20-60 % of each edge
from the corner). Pixels: 0 background, 1 one layer, 2 the folded flap. The label is the
seed's: pick = the flap's tip (where the corner lies now), place = where that corner lies
when the cloth is unfolded (the cut-away corner, on the background).

Sample ``i`` of a seed depends only on the seed and ``i`` (the seed's split is train 0-9999,
test 10000-10009: ``synthetic_folds(10, first_index=10000)`` is that test split).
"""

from __future__ import annotations

import numpy as np

from clothlab.perception.fold_dataset import IMAGE_SIZE, FoldDataset

#: The seed's cloth: width, height and top-left corner [px].
CLOTH_SIZE = (70.0, 56.0)
CLOTH_ORIGIN = (15.0, 22.0)
SCALE_RANGE = (0.75, 1.0)
#: Where the fold line crosses the corner's edges, as a fraction of each edge from the corner.
FOLD_RANGE = (0.2, 0.6)
_SUBPIXEL_BITS = 4


def _reflect(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``point`` mirrored across the line through ``a`` and ``b``."""
    direction = (b - a) / np.linalg.norm(b - a)
    offset = point - a
    return a + 2.0 * (offset @ direction) * direction - offset


def _fill(image: np.ndarray, polygon: np.ndarray, level: int) -> None:
    import cv2

    scale = 1 << _SUBPIXEL_BITS
    points = np.round(polygon * scale).astype(np.int32).reshape(-1, 1, 2)
    cv2.fillPoly(image, [points], int(level), lineType=cv2.LINE_8, shift=_SUBPIXEL_BITS)


def synthetic_fold(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict]:
    """One sample.

    Returns:
        Layer levels, shape (100, 100), uint8; the label ``pick_x, pick_y, place_x, place_y``
        [px], shape (4,), int64; and the geometry (``corners`` (4, 2), ``fold`` (2, 2),
        ``tip`` (2,), ``corner`` (2,) in pixel coordinates, ``angle``, ``scale``).
    """
    width, height = CLOTH_SIZE
    x0, y0 = CLOTH_ORIGIN
    rectangle = np.array([[x0, y0], [x0 + width, y0], [x0 + width, y0 + height], [x0, y0 + height]])
    centre = np.array([IMAGE_SIZE / 2.0, IMAGE_SIZE / 2.0])
    angle = rng.uniform(0.0, 2.0 * np.pi)
    scale = rng.uniform(*SCALE_RANGE)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    corners = centre + scale * (rectangle - centre) @ rotation.T
    k = int(rng.integers(4))
    corner, before, after = corners[k], corners[k - 1], corners[(k + 1) % 4]
    p = corner + rng.uniform(*FOLD_RANGE) * (before - corner)
    q = corner + rng.uniform(*FOLD_RANGE) * (after - corner)
    tip = _reflect(corner, p, q)
    remaining = np.concatenate([corners[:k], [p, q], corners[k + 1 :]])  # corner cut away
    image = np.zeros((IMAGE_SIZE, IMAGE_SIZE), dtype=np.uint8)
    _fill(image, remaining, 1)
    _fill(image, np.array([p, tip, q]), 2)
    label = np.clip(np.round(np.concatenate([tip, corner])), 0, IMAGE_SIZE - 1).astype(np.int64)
    geometry = {
        "corners": corners,
        "fold": np.array([p, q]),
        "tip": tip,
        "corner": corner,
        "angle": angle,
        "scale": scale,
    }
    return image, label, geometry


def synthetic_folds(count: int, seed: int = 0, first_index: int = 0) -> FoldDataset:
    """``count`` samples named ``image<first_index + i>.png``; sample ``i`` is drawn from a
    generator seeded with ``(seed, first_index + i)``."""
    if int(count) != count or count < 1:
        raise ValueError(f"count must be a positive integer, got {count!r}")
    if int(first_index) != first_index or first_index < 0:
        raise ValueError(f"first_index must be a non-negative integer, got {first_index!r}")
    names, images, labels = [], [], []
    for index in range(int(first_index), int(first_index) + int(count)):
        image, label, _ = synthetic_fold(np.random.default_rng([int(seed), index]))
        names.append(f"image{index}.png")
        images.append(image)
        labels.append(label)
    return FoldDataset(tuple(names), np.stack(images), np.stack(labels))
