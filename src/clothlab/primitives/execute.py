"""Running gripper trajectories on a simulator."""

from __future__ import annotations

import numpy as np

from clothlab.sim import ClothSim


def follow(
    sim: ClothSim, path: np.ndarray, grippers: np.ndarray | None = None, on_frame=None
) -> None:
    """Moves grippers through one waypoint per frame.

    Args:
        sim: The simulator.
        path: Fingertip targets [m], shape (num_frames, num_envs, num_moving, 3).
        grippers: Indices of the ``num_moving`` grippers the path moves; default: all.
        on_frame: Optional callback ``on_frame(frame_index)`` after every frame (recording).
    """
    path = np.asarray(path, dtype=float)
    moving = np.arange(sim.num_grippers) if grippers is None else np.asarray(grippers)
    if path.ndim != 4 or path.shape[1:] != (sim.num_envs, len(moving), 3):
        raise ValueError(
            f"path must have shape (num_frames, {sim.num_envs}, {len(moving)}, 3), got {path.shape}"
        )
    for k, waypoint in enumerate(path):
        targets = sim.gripper_positions
        targets[:, moving] = waypoint
        sim.set_gripper_targets(targets)
        sim.step(1)
        if on_frame is not None:
            on_frame(k)
