"""Fusing several noisy demonstrations into one mean trajectory with GMM + GMR.

Seed ``002_6fc9697f4ebe333d.txt`` (III.E) models all demonstrations of one unfolding distance
with a Gaussian mixture over (time, position) and takes the Gaussian-mixture-regression mean
of the position given time as the training trajectory of the DMP. The mixture and the
regression come from the ``gmr`` package.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from clothlab import numerics


def gmr_mean_trajectory(
    demonstrations: Sequence[np.ndarray],
    num_samples: int = 200,
    num_components: int = 8,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """The GMR mean of several demonstrations of one movement.

    Each demonstration's time is normalized to [0, 1]; the mean is sampled at ``num_samples``
    equally spaced phases and returned over the mean duration. The start and goal of the
    result are pinned to the demonstrations' mean start and goal (GMR blurs the ends).

    Args:
        demonstrations: Each ``(times [s], positions)`` stacked as shape (T_j, 1 + D), i.e.
            column 0 is time.
        num_samples: Samples of the result.
        num_components: Gaussians of the mixture.
        seed: Seed of the mixture's EM initialization.

    Returns:
        Times [s], shape (num_samples,), and mean positions, shape (num_samples, D).
    """
    from gmr import GMM

    if len(demonstrations) < 1:
        raise ValueError("need at least one demonstration")
    phases, points, durations, starts, goals = [], [], [], [], []
    for demo in demonstrations:
        demo = np.asarray(demo, dtype=float)
        if demo.ndim != 2 or demo.shape[1] < 2 or len(demo) < 3:
            raise ValueError(f"each demonstration must have shape (T, 1 + D), got {demo.shape}")
        if not np.all(np.isfinite(demo)):
            raise ValueError("a demonstration contains NaN or infinite values")
        t = demo[:, 0] - demo[0, 0]
        if not np.all(np.diff(t) > 0):
            raise ValueError("demonstration times must increase")
        durations.append(t[-1])
        phases.append(t / t[-1])
        points.append(demo[:, 1:])
        starts.append(demo[0, 1:])
        goals.append(demo[-1, 1:])
    data = np.column_stack([np.concatenate(phases), np.concatenate(points)])
    gmm = GMM(n_components=num_components, random_state=np.random.RandomState(seed))
    gmm.from_samples(data, n_iter=200, init_params="kmeans++")
    query = np.linspace(0.0, 1.0, num_samples)
    mean = gmm.predict(np.array([0]), query[:, None])
    # GMR regresses toward the component means at the ends; pin them with a smooth blend.
    start, goal = np.mean(starts, axis=0), np.mean(goals, axis=0)
    blend = numerics.exp(-((query / 0.04) ** 2))[:, None]
    mean = blend * start + (1 - blend) * mean
    blend = numerics.exp(-(((1 - query) / 0.04) ** 2))[:, None]
    mean = blend * goal + (1 - blend) * mean
    return query * float(np.mean(durations)), mean
