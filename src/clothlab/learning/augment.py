"""Augmentation of (fabric feature, pick, place) samples: rotation, scaling, deformation.

Seed ``002_6fc9697f4ebe333d.txt`` (III.E) augments its 300 labelled images by rotation,
scaling and deformation. Here the same transforms act directly on the pixel coordinates of
the feature and of the labels (normalized pixels, image centre at 0), so they stay consistent:
a rotation about the image centre, a uniform scaling about it, and a smooth random warp (a
sum of two low-frequency sine displacements). Heights are unchanged. A region pushed out of
view becomes invisible; a sample whose labels leave the view is kept unaugmented.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AugmentConfig:
    """Ranges of the random transforms.

    Attributes:
        rotation: Largest rotation angle [rad] (pi: any orientation).
        scale: Range of the scale factor.
        deformation: Amplitude of the smooth warp (normalized pixels).
        probability: Chance that a sample is augmented at all.
    """

    rotation: float = np.pi
    scale: tuple[float, float] = (0.85, 1.15)
    deformation: float = 0.03
    probability: float = 0.8


def augment(
    features: np.ndarray,
    labels: np.ndarray,
    rng: np.random.Generator,
    config: AugmentConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Randomly transformed copies of a batch.

    Args:
        features: Fabric features, shape (N, 3 R) (``clothlab.perception``).
        labels: ``(u_pick, v_pick, u_place, v_place)``, shape (N, 4).
        rng: Random generator.
        config: Transform ranges.

    Returns:
        Augmented features and labels, same shapes.
    """
    config = config or AugmentConfig()
    n = len(features)
    if features.ndim != 2 or features.shape[1] % 3 or labels.shape != (n, 4):
        raise ValueError(
            f"features must have shape (N, 3 R) and labels (N, 4), got {features.shape} and "
            f"{labels.shape}"
        )
    regions = features.reshape(n, -1, 3).astype(np.float64)
    points = np.concatenate([regions[..., :2], labels.reshape(n, 2, 2)], axis=1)  # (N, R+2, 2)
    angle = rng.uniform(-config.rotation, config.rotation, n)
    scale = rng.uniform(*config.scale, n)
    cos, sin = np.cos(angle) * scale, np.sin(angle) * scale
    moved = np.stack(
        [
            cos[:, None] * points[..., 0] - sin[:, None] * points[..., 1],
            sin[:, None] * points[..., 0] + cos[:, None] * points[..., 1],
        ],
        axis=-1,
    )
    frequency = rng.uniform(1.0, 3.0, (n, 1, 2))
    phase = rng.uniform(0, 2 * np.pi, (n, 1, 2))
    amplitude = config.deformation * rng.uniform(-1, 1, (n, 1, 2))
    moved = moved + amplitude * np.sin(frequency * moved[..., ::-1] + phase)
    visible = regions[..., 2] > -0.5
    labels_ok = np.all(np.abs(moved[:, -2:]) <= 1.0, axis=(1, 2))
    use = (rng.random(n) < config.probability) & labels_ok
    out_regions = regions.copy()
    in_view = np.all(np.abs(moved[:, :-2]) <= 1.0, axis=-1)
    new_regions = np.where(
        (visible & in_view)[..., None],
        np.concatenate([moved[:, :-2], regions[..., 2:]], axis=-1),
        np.array([0.0, 0.0, -1.0]),
    )
    out_regions[use] = new_regions[use]
    out_labels = labels.astype(np.float64).copy()
    out_labels[use] = moved[use, -2:].reshape(-1, 4)
    return out_regions.reshape(n, -1).astype(np.float32), out_labels.astype(np.float32)
