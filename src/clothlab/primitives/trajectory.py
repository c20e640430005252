"""Gripper trajectories: waypoint paths sampled once per simulation frame."""

from __future__ import annotations

import numpy as np


def minimum_jerk(start: np.ndarray, end: np.ndarray, num_frames: int) -> np.ndarray:
    """A minimum-jerk move from ``start`` to ``end`` (zero velocity and acceleration at both
    ends, so the cloth is not jerked).

    Args:
        start: Start positions [m], shape (..., 3).
        end: End positions [m], same shape.
        num_frames: Number of frames the move takes.

    Returns:
        One target per frame, ending at ``end`` [m], shape (num_frames, ..., 3).
    """
    if num_frames < 1:
        raise ValueError(f"num_frames must be >= 1, got {num_frames}")
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    s = np.arange(1, num_frames + 1) / num_frames
    # 10 s^3 - 15 s^4 + 6 s^5 in products only: numpy's power differs in the last bit between
    # its AVX2 and AVX-512 paths, and start sets must not depend on the CPU.
    blend = s * s * s * (10.0 + s * (6.0 * s - 15.0))
    blend = blend.reshape((-1,) + (1,) * start.ndim)
    return start[None] + blend * (end - start)[None]


def lift_and_place(
    pick: np.ndarray,
    place: np.ndarray,
    lift_height: float,
    num_frames: int,
    place_height: float | np.ndarray | None = None,
) -> np.ndarray:
    """An arc from ``pick`` up to ``lift_height`` above the higher end and down to ``place``.

    The horizontal motion follows a minimum-jerk profile, the height a half-sine bump on top of
    a linear blend between the end heights, the shape people use to unfold cloth without
    dragging it.

    Args:
        pick: Start positions [m], shape (..., 3).
        place: End positions [m], shape (..., 3).
        lift_height: Height of the arc [m], scalar or one per path (shape (...)).
        num_frames: Duration in frames.
        place_height: Overrides the z of ``place`` [m] (scalar or shape (...)).

    Returns:
        Targets [m], shape (num_frames, ..., 3).
    """
    pick, place = np.asarray(pick, dtype=float), np.array(place, dtype=float)
    if place_height is not None:
        place[..., 2] = place_height
    path = minimum_jerk(pick, place, num_frames)
    s = (np.arange(1, num_frames + 1) / num_frames).reshape((-1,) + (1,) * (pick.ndim - 1))
    path[..., 2] += np.asarray(lift_height, dtype=float)[None, ...] * np.sin(np.pi * s)
    return path
