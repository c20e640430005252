"""Absolute and relative coordinates of two end effectors (seed ``000_d62a6d0bedc103ee.txt``,
"Absolute and relative coordinates", after Nemec, Likar, Gams, Ude 2017).

The absolute frame is the midpoint of the two end effectors with the orientation halfway
between theirs; the relative frame is the second end effector seen from the first::

    y_a = (y1 + y2) / 2,   R_a = R1 R_k12(theta12 / 2)
    y_r = y2 - y1,         R_r = R1^T R2 = R_k12(theta12)

where ``(k12, theta12)`` is the axis and angle of ``R_r``. A bimanual motion is then an
absolute trajectory with a fixed relative posture (2 DoF in the X-Z plane for the fling instead
of 14 joint angles), and the stacked Jacobian ``J = [J_a; J_r]`` with ``J_a = [J1/2, J2/2]``,
``J_r = [-J1, J2]`` solves inverse kinematics for both arms at once.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def to_absolute_relative(
    y1: np.ndarray, y2: np.ndarray, r1: np.ndarray | None = None, r2: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Absolute and relative poses of end-effector pairs.

    Args:
        y1: Positions of the first end effector [m], shape (..., 3).
        y2: Positions of the second [m], shape (..., 3).
        r1: Orientations of the first (rotation matrices), shape (..., 3, 3); default identity.
        r2: Orientations of the second, shape (..., 3, 3); default identity.

    Returns:
        ``y_a`` (..., 3), ``y_r`` (..., 3), ``R_a`` (..., 3, 3), ``R_r`` (..., 3, 3).
    """
    y1, y2 = np.asarray(y1, dtype=float), np.asarray(y2, dtype=float)
    if y1.shape != y2.shape or y1.shape[-1] != 3:
        raise ValueError(f"y1 and y2 must have the same shape (..., 3), got {y1.shape}, {y2.shape}")
    r1, r2 = _rotations(r1, y1.shape[:-1]), _rotations(r2, y1.shape[:-1])
    relative = np.swapaxes(r1, -1, -2) @ r2
    half = Rotation.from_matrix(relative.reshape(-1, 3, 3)).as_rotvec() / 2.0
    absolute = r1 @ Rotation.from_rotvec(half).as_matrix().reshape(relative.shape)
    return 0.5 * (y1 + y2), y2 - y1, absolute, relative


def from_absolute_relative(
    y_a: np.ndarray,
    y_r: np.ndarray,
    r_a: np.ndarray | None = None,
    r_r: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The two end-effector poses of absolute and relative poses (inverse of
    :func:`to_absolute_relative`), e.g. an absolute trajectory of shape (T, 3) with one fixed
    relative posture of shape (3,), broadcast.

    Returns:
        ``y1``, ``y2`` (..., 3) and ``R1``, ``R2`` (..., 3, 3).
    """
    y_a, y_r = np.broadcast_arrays(np.asarray(y_a, dtype=float), np.asarray(y_r, dtype=float))
    if y_a.shape[-1] != 3:
        raise ValueError(f"positions must have shape (..., 3), got {y_a.shape}")
    batch = y_a.shape[:-1]
    r_a, r_r = _rotations(r_a, batch), _rotations(r_r, batch)
    half = Rotation.from_matrix(r_r.reshape(-1, 3, 3)).as_rotvec() / 2.0
    r1 = r_a @ Rotation.from_rotvec(-half).as_matrix().reshape(r_r.shape)
    return y_a - 0.5 * y_r, y_a + 0.5 * y_r, r1, r1 @ r_r


def absolute_relative_jacobian(j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """The stacked absolute/relative Jacobian of two arms.

    Args:
        j1: Jacobian of the first arm, shape (6, n1) (linear rows first).
        j2: Jacobian of the second arm, shape (6, n2).

    Returns:
        ``[[J1/2, J2/2], [-J1, J2]]``, shape (12, n1 + n2): absolute then relative velocities
        from the joint velocities of both arms.
    """
    j1, j2 = np.asarray(j1, dtype=float), np.asarray(j2, dtype=float)
    if j1.ndim != 2 or j2.ndim != 2 or j1.shape[0] != j2.shape[0]:
        raise ValueError(f"Jacobians must be 2-D with equal rows, got {j1.shape} and {j2.shape}")
    return np.block([[0.5 * j1, 0.5 * j2], [-j1, j2]])


def _rotations(r: np.ndarray | None, batch: tuple[int, ...]) -> np.ndarray:
    if r is None:
        return np.broadcast_to(np.eye(3), batch + (3, 3)).copy()
    r = np.broadcast_to(np.asarray(r, dtype=float), batch + (3, 3))
    if not np.allclose(r @ np.swapaxes(r, -1, -2), np.eye(3), atol=1e-6):
        raise ValueError("orientations must be rotation matrices")
    return r
