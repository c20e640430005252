"""The fling's action: 55 normalized numbers <-> DMP parameters of the absolute X-Z motion.

``[y0 (2), g (2), w (25 x 2), tau]``: the DMP start relative to the pose at the end of
probing, the goal, the forcing-term weights and the duration, each mapped affinely from
[-1, 1] by the constants below (seed ``000_d62a6d0bedc103ee.txt`` learns these parameters
with PPO).
"""

from __future__ import annotations

import numpy as np

from clothlab.dmp import DMPConfig

NUM_BASIS = 25
ACTION_DIM = 2 + 2 + 2 * NUM_BASIS + 1  # 55

# The affine map between normalized actions in [-1, 1] and DMP parameters (decode/encode).
START_RANGE = 0.1  # [m]: the DMP start lies within this of the pose at the end of probing
GOAL_X_CENTRE, GOAL_X_HALF_RANGE = 0.45, 0.45  # [m]: goal x in [0, 0.9]
GOAL_Z_CENTRE, GOAL_Z_HALF_RANGE = 0.35, 0.30  # [m]: goal z in [0.05, 0.65]
WEIGHT_RANGE = 300.0  # forcing-term weights in [-300, 300]
DURATION_CENTRE, DURATION_HALF_RANGE = 2.0, 1.0  # [s]: DMP duration in [1, 3]


def decode_action(action: np.ndarray, probe_end: np.ndarray) -> dict[str, np.ndarray]:
    """DMP parameters of normalized actions.

    Args:
        action: Normalized actions in [-1, 1], shape (E, 55).
        probe_end: Absolute X-Z pose at the end of probing [m], shape (E, 2).

    Returns:
        ``start`` (E, 2): within 10 cm of ``probe_end``; ``goal`` (E, 2): x in [0, 0.9] m,
        z in [0.05, 0.65] m; ``weights`` (E, 2, 25): forcing-term weights in [-300, 300];
        ``duration`` (E,): in [1, 3] s.
    """
    action = np.asarray(action, dtype=float)
    goal_x = GOAL_X_CENTRE + GOAL_X_HALF_RANGE * action[:, 2]
    goal_z = GOAL_Z_CENTRE + GOAL_Z_HALF_RANGE * action[:, 3]
    return {
        "start": probe_end + START_RANGE * action[:, 0:2],
        "goal": np.column_stack([goal_x, goal_z]),
        "weights": WEIGHT_RANGE * action[:, 4:54].reshape(-1, 2, NUM_BASIS),
        "duration": DURATION_CENTRE + DURATION_HALF_RANGE * action[:, 54],
    }


def encode_action(
    start_offset: np.ndarray, goal: np.ndarray, weights: np.ndarray, duration: float
) -> np.ndarray:
    """The normalized action of DMP parameters (inverse of :func:`decode_action`).

    Args:
        start_offset: DMP start relative to the probing end pose [m], shape (2,).
        goal: DMP goal (x, z) [m], shape (2,).
        weights: Forcing-term weights, shape (2, 25).
        duration: DMP duration [s].

    Returns:
        The action, shape (55,); values beyond [-1, 1] mean the parameters are out of range.
    """
    return np.concatenate(
        [
            np.asarray(start_offset, float) / START_RANGE,
            [
                (goal[0] - GOAL_X_CENTRE) / GOAL_X_HALF_RANGE,
                (goal[1] - GOAL_Z_CENTRE) / GOAL_Z_HALF_RANGE,
            ],
            np.asarray(weights, float).reshape(-1) / WEIGHT_RANGE,
            [(duration - DURATION_CENTRE) / DURATION_HALF_RANGE],
        ]
    )


#: A hand-made fling of the absolute frame (x, z) [m] with segment durations [s]: up, forward,
#: then down and back so the cloth lays itself out beyond the held edge.
DEMONSTRATED_FLING = (((0.0, 0.85), (0.0, 1.1), (0.4, 1.1), (0.0, 0.05)), (0.5, 0.4, 0.7))


def demonstrated_action(frame_dt: float = 1.0 / 60.0) -> np.ndarray:
    """The normalized action of :data:`DEMONSTRATED_FLING` encoded as a DMP (seed 000's
    conclusion: start the policy from a demonstrated trajectory), shape (55,). It assumes the
    probing motion ends where it starts, at (0, hold_height = 0.85)."""
    from clothlab.dmp import DMP
    from clothlab.primitives.trajectory import minimum_jerk

    waypoints, seconds = DEMONSTRATED_FLING
    parts = [np.array([waypoints[0]], dtype=float)]
    for a, b, duration in zip(waypoints[:-1], waypoints[1:], seconds, strict=True):
        parts.append(minimum_jerk(np.array(a), np.array(b), int(round(duration / frame_dt))))
    path = np.concatenate(parts)
    dmp = DMP.fit(np.arange(len(path)) * frame_dt, path, DMPConfig(num_basis=NUM_BASIS))
    action = encode_action(np.zeros(2), path[-1], dmp.weights, dmp.duration)
    if np.any(np.abs(action) > 1.0):
        raise ValueError("the demonstrated fling does not fit the action bounds")
    return action
