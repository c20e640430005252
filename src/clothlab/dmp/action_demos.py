"""Scripted "human-like" unfolding trajectories, the action demonstrations of seed
``002_6fc9697f4ebe333d.txt`` (III.E, IV.B.1).

People unfold a flap of fabric by lifting its corner, carrying it along an arc over the fold
and laying it down, so that the flap turns over without being dragged or stretched. Here that
motion is a minimum-jerk progress along the pick-to-place line with a lift whose height grows
with the distance (a flap of length ``d / 2`` turned about its fold sweeps a half circle of
radius ``d / 2``; people flatten it to about 60 %) and peaks past the middle, plus the
variations of a person: peak height and timing, duration, a sideways wobble, and 1 mm
marker-tracking noise at the seed's 120 Hz capture rate.

Trajectories are in the *unfolding frame*: origin at the grasp, x toward the place point,
z up; ``clothlab.dmp.motion`` maps them onto any pick and place.
"""

from __future__ import annotations

import numpy as np

from clothlab.checks import require_positive

#: The seed's demonstration distances for the 35 cm pentagon [m].
DEMO_DISTANCES: tuple[float, ...] = (0.175, 0.2625, 0.35)
CAPTURE_RATE = 120.0  # [Hz], the seed's NDI tracker


def human_unfold_demo(
    distance: float, rng: np.random.Generator, sample_rate: float = CAPTURE_RATE
) -> np.ndarray:
    """One noisy demonstration of unfolding over ``distance`` [m].

    Args:
        distance: Pick-to-place distance [m].
        rng: Source of the person's variation.
        sample_rate: Capture rate [Hz].

    Returns:
        Samples ``(t [s], x, y, z [m])`` in the unfolding frame, shape (T, 4); it starts at
        the origin and ends at ``(distance, 0, 0)``.
    """
    require_positive("distance", distance)
    require_positive("sample_rate", sample_rate)
    duration = (0.9 + 1.2 * distance) * rng.uniform(0.9, 1.1)
    t = np.arange(0.0, duration + 0.5 / sample_rate, 1.0 / sample_rate)
    s = np.clip(t / duration, 0.0, 1.0)
    progress = s * s * s * (10.0 + s * (6.0 * s - 15.0))  # products: np.power is CPU-dependent
    # The highest point comes late: people carry the flap over the fold, then lay it down.
    peak_at = rng.uniform(0.6, 0.7)
    warped = np.where(s < peak_at, 0.5 * s / peak_at, 0.5 + 0.5 * (s - peak_at) / (1 - peak_at))
    height = (0.3 * distance + 0.02) * rng.uniform(0.9, 1.1)
    lift = height * np.sin(np.pi * warped)
    wobble = rng.normal(0.0, 0.04 * distance) * np.sin(np.pi * s) ** 2
    path = np.column_stack([distance * progress, wobble, lift])
    path[1:-1] += rng.normal(0.0, 0.001, path[1:-1].shape)  # tracking noise
    path[0], path[-1] = 0.0, (distance, 0.0, 0.0)
    return np.column_stack([t, path])


def record_action_demos(
    distances: tuple[float, ...] = DEMO_DISTANCES, per_distance: int = 5, seed: int = 0
) -> dict[float, list[np.ndarray]]:
    """``per_distance`` demonstrations at each distance (the seed: five at each of three).

    Returns:
        Demonstrations by distance [m], each of shape (T, 4) (see ``human_unfold_demo``).
    """
    if per_distance < 1:
        raise ValueError(f"per_distance must be >= 1, got {per_distance}")
    demos = {}
    for i, distance in enumerate(distances):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
        demos[float(distance)] = [human_unfold_demo(distance, rng) for _ in range(per_distance)]
    return demos
