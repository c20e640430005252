"""A basic bimanual fling: two grippers hold a cloth edge, lift, swing forward, lay it down.

Seed ``000_d62a6d0bedc103ee.txt`` learns the shape of this motion (DMP parameters through PPO);
this scripted version is the baseline that issue generalizes. As in pick-and-place, every phase
has a fixed duration so environments of a batch never influence each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clothlab.checks import require_fields
from clothlab.primitives.execute import follow
from clothlab.primitives.pick_place import guarded_descent
from clothlab.primitives.trajectory import minimum_jerk
from clothlab.sim import ClothSim


@dataclass(frozen=True)
class FlingMotionConfig:
    """Shape and timing of the fling.

    Attributes:
        lift_height: Height of the grippers above the table at the top of the lift [m].
        spread: Distance between the grippers while flinging, as a fraction of the distance
            between the grasped particles in the flat cloth (below 1 keeps the edge loose).
        swing_distance: How far forward the grippers swing before laying the cloth down [m].
        lay_distance: How far back they pull while lowering, laying the cloth flat [m].
        release_height: Height of the grippers above the table when they open [m].
        lift_seconds, swing_seconds, lay_seconds, settle_seconds: Phase durations [s].
    """

    lift_height: float = 0.55
    spread: float = 0.9
    swing_distance: float = 0.25
    lay_distance: float = 0.35
    release_height: float = 0.02
    lift_seconds: float = 1.0
    swing_seconds: float = 0.35
    lay_seconds: float = 0.6
    settle_seconds: float = 0.8

    def __post_init__(self) -> None:
        require_fields(
            self,
            positive=(
                "lift_height",
                "spread",
                "lift_seconds",
                "swing_seconds",
                "lay_seconds",
                "settle_seconds",
            ),
            non_negative=("swing_distance", "lay_distance", "release_height"),
        )


def fling(
    sim: ClothSim,
    grasp_xy: np.ndarray,
    direction_xy: np.ndarray,
    config: FlingMotionConfig | None = None,
    *,
    rest_distance: np.ndarray | None = None,
    on_frame=None,
) -> np.ndarray:
    """Grasps two points with grippers 0 and 1 and flings the cloth along ``direction_xy``.

    Args:
        sim: A simulator with at least two open grippers.
        grasp_xy: Points to pinch [m], shape (E, 2, 2) (gripper, xy), with the grippers
            pinched in top-layer mode (the grippers' own setting).
        direction_xy: Forward direction of the swing per environment, shape (E, 2).
        config: Shape and timing.
        on_frame: Optional callback after every frame.

    Returns:
        Particles grasped per environment and gripper, shape (E, 2); 0 where a grasp missed.
    """
    config = config or FlingMotionConfig()
    grasp_xy = np.asarray(grasp_xy, dtype=float)
    direction = np.asarray(direction_xy, dtype=float)
    num_envs = sim.num_envs
    if sim.num_grippers < 2:
        raise ValueError("fling needs a simulator with two grippers")
    if grasp_xy.shape != (num_envs, 2, 2) or not np.all(np.isfinite(grasp_xy)):
        raise ValueError(f"grasp_xy must be finite with shape ({num_envs}, 2, 2)")
    norm = np.linalg.norm(direction, axis=-1, keepdims=True) if direction.ndim == 2 else None
    if direction.shape != (num_envs, 2) or not np.all(np.isfinite(direction)) or np.any(norm == 0):
        raise ValueError(f"direction_xy must be non-zero with shape ({num_envs}, 2)")
    direction = direction / norm
    frame_dt = sim.config.frame_dt

    def frames(seconds: float) -> int:
        return max(1, int(round(seconds / frame_dt)))

    both = [0, 1]
    radius = min(spec.radius for spec in sim.gripper_specs[:2])
    surface = sim.surface_height(grasp_xy, radius)
    approach = sim.gripper_positions
    approach[:, :2, :2] = grasp_xy
    approach[:, :2, 2] = surface + 0.05
    sim.teleport_grippers(approach)
    guarded_descent(sim, np.array([0, 1]), np.ones(num_envs, bool), 0.5, frames(0.15) + 3, on_frame)
    grasped = sim.close_grippers([0, 1])[:, :2]
    start = sim.gripper_positions[:, :2]
    centre = start.mean(axis=1)
    axis = start[:, 1, :2] - start[:, 0, :2]
    axis_norm = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.where(
        axis_norm > 1e-6,
        axis / np.maximum(axis_norm, 1e-9),
        np.stack([-direction[:, 1], direction[:, 0]], axis=1),
    )
    spacing = (
        axis_norm[:, 0]
        if rest_distance is None
        else config.spread * np.asarray(rest_distance, dtype=float)
    )
    table = sim.table_heights

    def pose(offset: np.ndarray, height: np.ndarray) -> np.ndarray:
        middle = centre[:, :2] + offset
        left = middle - 0.5 * spacing[:, None] * axis
        right = middle + 0.5 * spacing[:, None] * axis
        z = np.repeat(height[:, None], 2, axis=1)
        return np.concatenate([np.stack([left, right], axis=1), z[..., None]], axis=2)

    back = -0.5 * config.swing_distance * direction
    lifted = pose(back, table + config.lift_height)
    follow(sim, minimum_jerk(start, lifted, frames(config.lift_seconds)), both, on_frame=on_frame)
    swung = pose(back + config.swing_distance * direction, table + config.lift_height + 0.05)
    follow(sim, minimum_jerk(lifted, swung, frames(config.swing_seconds)), both, on_frame=on_frame)
    laid = pose(
        back + (config.swing_distance - config.lay_distance) * direction,
        table + config.release_height,
    )
    follow(sim, minimum_jerk(swung, laid, frames(config.lay_seconds)), both, on_frame=on_frame)
    sim.open_grippers([0, 1])
    for _ in range(frames(config.settle_seconds)):
        sim.step(1)
        if on_frame is not None:
            on_frame()
    return grasped
