"""The picking environments' controller and measurements on one MuJoCo ``MjData``: the
seed's delta end-effector pose through damped-least-squares IK, observations, bounding boxes.

Seed ``004_4cf5b7ae640a24f4.txt`` (2.3.3): "the delta EE poses are concatenated with the
current EE pose, resulting in the desired EE pose for the next time step", which Isaac Gym's
damped-least-squares IK turns into joint targets. The same here: one DLS step
``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` per policy step towards the desired pose, joint targets for the
arm's position servos.
"""

from __future__ import annotations

import numpy as np

from clothlab.tasks.pick_scene import FINGERTIPS, GRIP_COMMANDS, MAX_OPENING

#: Damping of the least-squares IK step [m or rad] (Isaac Gym's default 0.05).
DLS_DAMPING = 0.05
#: Largest joint change per policy step [rad].
MAX_JOINT_STEP = 0.2
#: The hand's reachable box (x, y: around the workspace centre; z: above the surface) [m].
WORKSPACE_LOW = np.array([-0.35, -0.3, 0.0])
WORKSPACE_HIGH = np.array([0.35, 0.3, 0.45])


def hand_state_size(gripper: str) -> int:
    """Length of the hand's part of a state observation: TCP position (3) and quaternion
    (4), fingertips (3 each), grip state, object minus TCP (3)."""
    return 3 + 4 + 3 * FINGERTIPS[gripper] + GRIP_COMMANDS[gripper] + 3


def hand_slices(gripper: str) -> tuple[slice, slice]:
    """Where the TCP position [m] and quaternion (w, x, y, z) lie in a state observation of
    ``gripper`` (counted from the end: the object part before them depends on ``obs``)."""
    start = -hand_state_size(gripper)
    return slice(start, start + 3), slice(start + 3, start + 7)


#: The hand's orientation pointing down with zero yaw (TCP z axis along -z).
DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def rotation_z(angle: np.ndarray) -> np.ndarray:
    """Rotations about the world z axis by ``angle`` [rad], shape (N,) -> (N, 3, 3)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*angle.shape, 3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """Axis times angle of rotation matrices [rad], shape (N, 3, 3) -> (N, 3)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rotation).as_rotvec()


def exp_rotation(vector: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors [rad], shape (N, 3) -> (N, 3, 3)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(vector).as_matrix()


def hand_yaw(rotation: np.ndarray) -> np.ndarray:
    """Yaw of hand frames about the vertical relative to :data:`DOWN` [rad],
    shape (..., 3, 3) -> (...)."""
    relative = rotation @ DOWN.T
    return np.arctan2(relative[..., 1, 0], relative[..., 0, 0])


def desired_pose(
    position: np.ndarray,
    rotation: np.ndarray,
    action: np.ndarray,
    max_translation: float,
    max_rotation: float,
    orientation_dofs: int,
    surface: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The desired hand poses after actions: the current poses moved by the action deltas.

    Args:
        position: Current TCP positions [m], shape (N, 3).
        rotation: Current TCP rotations, shape (N, 3, 3).
        action: Normalized actions in [-1, 1], shape (N, 3 + orientation_dofs + 1).
        max_translation: Displacement of an action of 1 [m].
        max_rotation: Rotation of an action of 1 [rad].
        orientation_dofs: 1 (yaw, hand kept pointing down) or 3 (world-frame rotation vector).
        surface: Height of the surface [m]; the desired TCP stays above it.

    Returns:
        (positions [m], shape (N, 3); rotations, shape (N, 3, 3)).
    """
    target = np.clip(
        position + action[:, :3] * max_translation,
        WORKSPACE_LOW + [0, 0, surface],
        WORKSPACE_HIGH + [0, 0, surface],
    )
    if orientation_dofs == 1:
        turn = rotation_z(hand_yaw(rotation) + action[:, 3] * max_rotation) @ DOWN
    else:
        turn = exp_rotation(action[:, 3:6] * max_rotation) @ rotation
    return target, turn


def ik_step(
    jacobian: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    target: np.ndarray,
    target_rotation: np.ndarray,
) -> np.ndarray:
    """Damped-least-squares steps towards poses, batched.

    Args:
        jacobian: TCP Jacobians of the arm joints (translation rows, then rotation),
            shape (N, 6, 7).
        position, rotation: Current TCP poses ([m], shape (N, 3); shape (N, 3, 3)).
        target, target_rotation: Desired poses.

    Returns:
        Joint changes [rad], shape (N, 7), each within :data:`MAX_JOINT_STEP`.
    """
    turn = rotation_vector(target_rotation @ np.swapaxes(rotation, 1, 2))
    error = np.concatenate([target - position, turn], axis=1)
    jjt = jacobian @ np.swapaxes(jacobian, 1, 2) + DLS_DAMPING**2 * np.eye(6)
    step = np.einsum("nji,nj->ni", jacobian, np.linalg.solve(jjt, error[..., None])[..., 0])
    return np.clip(step, -MAX_JOINT_STEP, MAX_JOINT_STEP)


def opening_target(command: np.ndarray) -> np.ndarray:
    """Finger openings commanded by normalized jaw actions in [-1, 1] [m] (-1 closed)."""
    return (np.asarray(command, dtype=float) + 1.0) / 2.0 * MAX_OPENING


def hand_targets(commands: np.ndarray) -> np.ndarray:
    """Servo targets of the five-finger hand from normalized commands in [-1, 1] [rad],
    shape (N, 5) -> (N, 5): -1 closed, +1 open (:mod:`clothlab.robots.hand`)."""
    from clothlab.robots.hand import CLOSED_TARGETS, OPEN_TARGETS

    fraction = (np.asarray(commands, dtype=float) + 1.0) / 2.0
    return CLOSED_TARGETS + fraction * (OPEN_TARGETS - CLOSED_TARGETS)


def bounding_box_corners(
    position: np.ndarray, rotation: np.ndarray, half_extents: np.ndarray
) -> np.ndarray:
    """Corners of oriented boxes in the world [m], batched: positions (N, 3), rotations
    (N, 3, 3), half extents (N, 3) -> (N, 8, 3) (x slowest, z fastest)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    local = signs[None] * half_extents[:, None, :]
    return position[:, None, :] + np.einsum("nij,nkj->nki", rotation, local)


def quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) with w >= 0 of rotation matrices, (N, 3, 3) -> (N, 4)."""
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(rotation).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    return np.where(q[:, :1] < 0, -q, q)


__all__ = [
    "MAX_OPENING",
    "bounding_box_corners",
    "desired_pose",
    "hand_slices",
    "hand_targets",
    "ik_step",
    "opening_target",
    "quaternion",
]
