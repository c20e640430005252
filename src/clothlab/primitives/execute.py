"""Running gripper trajectories on a simulator: the one waypoint-following loop."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from clothlab.sim import ClothSim


def follow(
    sim: ClothSim,
    path: np.ndarray,
    grippers: np.ndarray | list[int] | None = None,
    *,
    active: np.ndarray | None = None,
    run: np.ndarray | None = None,
    on_frame: Callable[[], None] | None = None,
) -> None:
    """Moves grippers through one waypoint per frame.

    Args:
        sim: The simulator.
        path: Fingertip targets [m], shape (num_frames, num_envs, num_moving, 3); rows of
            environments that are not ``active`` are ignored.
        grippers: Indices of the ``num_moving`` grippers the path moves; default: all.
        active: Environments whose grippers follow the path, shape (num_envs,); default: all.
        run: Environments to simulate, shape (num_envs,); default: ``active``. The others
            are not advanced at all (finished episodes cost nothing).
        on_frame: Called with no arguments after every simulated frame (recording).
    """
    path = np.asarray(path, dtype=float)
    moving = np.arange(sim.num_grippers) if grippers is None else np.asarray(grippers)
    if path.ndim != 4 or path.shape[1:] != (sim.num_envs, len(moving), 3):
        raise ValueError(
            f"path must have shape (num_frames, {sim.num_envs}, {len(moving)}, 3), got {path.shape}"
        )
    active = np.ones(sim.num_envs, bool) if active is None else np.asarray(active, bool)
    if active.shape != (sim.num_envs,):
        raise ValueError(f"active must have shape ({sim.num_envs},), got {active.shape}")
    run = active if run is None else np.asarray(run, bool)
    rows = np.nonzero(active)[0]
    for waypoint in path:
        targets = sim.gripper_positions
        targets[np.ix_(rows, moving)] = waypoint[rows]
        sim.set_gripper_targets(targets)
        sim.step(1, env_mask=run)
        if on_frame is not None:
            on_frame()
