"""Dual-arm circular fold arcs (seed ``003_6657a2c65b0f0622.txt``, "Folding").

A fold carries the two grasped points over the fold line as one rigid body: both are rotated
about the fold line by the same angle, so the distance between the grippers, and with it the
tension in the grasped edge, stays constant. As in the seed the arc ends ``end_lift`` (4 cm)
higher than the grasp positions mirrored over the line (the grippers stay clear of the cloth
they lay down), then the grippers open partially and move back slowly a few centimetres
towards the fold line (:func:`fold_retreat`).

The rotation angle follows a minimum-jerk profile. The extra height is added over the last
fifth of the rotation only (where the path comes down on the far side), so every point of
the path is a rotation of the grasps about the line plus a common vertical offset, and the
grippers never pass farther from the crease than the cloth reaches.
"""

from __future__ import annotations

import math

import numpy as np

from clothlab.primitives.trajectory import minimum_jerk

#: Share of the arc's rotation after which the end lift is added [-].
LIFT_START = 0.8


def _axis(line_point, line_direction) -> tuple[np.ndarray, np.ndarray]:
    point = np.asarray(line_point, dtype=float)
    direction = np.asarray(line_direction, dtype=float)
    if point.shape != (3,) or direction.shape != (3,):
        raise ValueError(
            f"the fold line needs a point (3,) and a direction (3,), got {point.shape} "
            f"and {direction.shape}"
        )
    if not (np.all(np.isfinite(point)) and np.all(np.isfinite(direction))):
        raise ValueError("the fold line contains NaN or infinite values")
    norm = np.linalg.norm(direction)
    if norm < 1e-9:
        raise ValueError("the fold line's direction must not be zero")
    direction = direction / norm
    if abs(direction[2]) > 1e-6:
        raise ValueError(f"the fold line must be horizontal, got direction {direction.tolist()}")
    return point, direction


def _rotate(points: np.ndarray, point, axis, angles: np.ndarray) -> np.ndarray:
    """Rodrigues' rotation of ``points`` (..., 3) about the line by ``angles`` (F,):
    shape (F, ..., 3)."""
    offset = points - point
    cos = np.cos(angles).reshape((-1,) + (1,) * offset.ndim)
    sin = np.sin(angles).reshape((-1,) + (1,) * offset.ndim)
    along = (offset @ axis)[..., None] * axis
    return point + along + cos * (offset - along) + sin * np.cross(axis, offset)


def fold_arc(
    grasps,
    line_point,
    line_direction,
    num_frames: int,
    *,
    angle: float = math.pi,
    end_lift: float = 0.04,
) -> np.ndarray:
    """The grippers' path over a fold line.

    Args:
        grasps: Grasp positions of the grippers [m], shape (..., G, 3), all on one side of
            the line.
        line_point: A point of the fold line [m], shape (3,).
        line_direction: The fold line's direction, horizontal, shape (3,).
        num_frames: Frames of the arc.
        angle: Rotation about the line [rad]; pi lays the grasped part flat on the other side.
        end_lift: Height of the arc's end above the grasps rotated by ``angle`` [m].

    Returns:
        One target per frame [m], shape (num_frames, ..., G, 3); the grippers rise first, and
        their mutual distances stay those of ``grasps``.
    """
    if int(num_frames) != num_frames or num_frames < 1:
        raise ValueError(f"num_frames must be an integer >= 1, got {num_frames}")
    if not (math.isfinite(angle) and 0 < angle <= math.pi):
        raise ValueError(f"angle must lie in (0, pi] [rad], got {angle}")
    if not (math.isfinite(end_lift) and end_lift >= 0):
        raise ValueError(f"end_lift must be >= 0 [m], got {end_lift}")
    grasps = np.asarray(grasps, dtype=float)
    if grasps.ndim < 2 or grasps.shape[-1] != 3:
        raise ValueError(f"grasps must have shape (..., G, 3), got {grasps.shape}")
    if not np.all(np.isfinite(grasps)):
        raise ValueError("grasps contain NaN or infinite values")
    point, axis = _axis(line_point, line_direction)
    # Turn the way that lifts the grasps first: the tangent d x (p - point) points up.
    side = np.cross(axis, grasps - point)[..., 2]
    if np.any(side > 1e-9) and np.any(side < -1e-9):
        raise ValueError("all grasps must lie on one side of the fold line")
    if np.all(np.abs(side) <= 1e-9):
        raise ValueError("the grasps lie on the fold line: there is nothing to fold")
    if np.mean(side) < 0:
        axis = -axis
    progress = minimum_jerk(np.zeros(1), np.ones(1), int(num_frames))[:, 0]
    path = _rotate(grasps, point, axis, angle * progress)
    # The lift is added over the last part of the arc only. Lifted earlier, the gripper
    # would pass farther from the crease than the cloth between them reaches (by about
    # lift * sin(angle) at mid-arc), and the taut cloth would drag the lower layer along.
    late = np.clip((progress - LIFT_START) / (1.0 - LIFT_START), 0.0, 1.0)
    lift = end_lift * late * late * (3.0 - 2.0 * late)
    path[..., 2] += lift.reshape((-1,) + (1,) * (grasps.ndim - 1))
    return path


def arc_duration(
    grasps, line_point, line_direction, *, angle: float = math.pi, speed: float = 0.2
) -> float:
    """Seconds an arc takes at a mean gripper speed of ``speed`` [m/s] along it (the farthest
    grasp's path, ``angle * radius``). A fast arc whips the cloth over the crease and drags
    the lower layer: ``benchmarks/towel_fold_arcs.py`` folds at 0.2 m/s."""
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be positive [m/s], got {speed}")
    point, axis = _axis(line_point, line_direction)
    offset = np.asarray(grasps, dtype=float) - point
    across = offset - (offset @ axis)[..., None] * axis
    return float(angle * np.linalg.norm(across, axis=-1).max() / speed)


def fold_retreat(
    ends, line_point, line_direction, distance: float, num_frames: int, *, lower: float = 0.0
) -> np.ndarray:
    """The slow move back after an arc: ``distance`` [m] horizontally from the arc's ends
    ``(..., G, 3)`` towards the fold line, and ``lower`` [m] down, shape
    (num_frames, ..., G, 3).

    On the robot the grippers open partially before it, so the corners slide out of the
    fingertips instead of falling over; a simulated gripper holds or lets go, so there the
    grippers hold during the retreat, lowering the corners onto the stack, and open after it.
    """
    for name, value in (("distance", distance), ("lower", lower)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be >= 0 [m], got {value}")
    ends = np.asarray(ends, dtype=float)
    point, axis = _axis(line_point, line_direction)
    offset = ends - point
    across = offset - (offset @ axis)[..., None] * axis
    across[..., 2] = 0.0
    norm = np.linalg.norm(across, axis=-1, keepdims=True)
    toward = -across / np.maximum(norm, 1e-12)
    goal = ends + distance * toward
    goal[..., 2] -= lower
    return minimum_jerk(ends, goal, int(num_frames))
