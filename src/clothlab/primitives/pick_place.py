"""Batched pick-and-place with one gripper per environment.

The routine follows the TIAGo++ pick-and-place of seed ``001_b15a5bf560fb09e7.txt`` adapted to
cloth on a table: move above the pick point (pre-pick height), descend until the fingertip
reaches the cloth surface (a guarded move that reads the surface from the simulation every
frame and stops at the first contact), close, lift, follow the place trajectory, descend at
the place point, open, retreat.

Every phase lasts a fixed number of frames, so an environment's outcome depends only on its own
state and action, never on the other environments of the batch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from clothlab.checks import require_fields
from clothlab.primitives.execute import follow
from clothlab.primitives.trajectory import minimum_jerk
from clothlab.sim import ClothSim


@dataclass(frozen=True)
class PickPlaceConfig:
    """Timing and geometry of the primitive.

    Attributes:
        pre_pick_height: Height of the approach above the cloth surface [m].
        lift_height: Height of the carried point above the table while travelling [m].
        place_height: Height above the surface at the place point where the gripper opens [m].
        descent_speed: Speed of the guarded descent [m/s].
        lift_seconds: Duration of the lift [s].
        travel_seconds: Duration of the default straight-line travel [s].
        lower_seconds: Duration of the descent at the place point [s].
        settle_seconds: Time after opening, while the gripper retreats [s].
    """

    pre_pick_height: float = 0.06
    lift_height: float = 0.10
    place_height: float = 0.01
    descent_speed: float = 0.5
    lift_seconds: float = 0.25
    travel_seconds: float = 0.8
    lower_seconds: float = 0.25
    settle_seconds: float = 0.5

    def __post_init__(self) -> None:
        require_fields(
            self,
            positive=(
                "pre_pick_height",
                "lift_height",
                "descent_speed",
                "lift_seconds",
                "travel_seconds",
                "lower_seconds",
                "settle_seconds",
            ),
            non_negative=("place_height",),
        )

    def frames(self, frame_dt: float) -> dict[str, int]:
        """Frames per phase at ``frame_dt`` [s]."""

        def count(seconds: float) -> int:
            return max(1, int(round(seconds / frame_dt)))

        return {
            "descend": count(self.pre_pick_height / self.descent_speed) + 3,
            "lift": count(self.lift_seconds),
            "travel": count(self.travel_seconds),
            "lower": count(self.lower_seconds),
            "settle": count(self.settle_seconds),
        }


@dataclass(frozen=True, eq=False)
class PickPlaceResult:
    """What one batched pick-and-place did.

    Attributes:
        grasped: Particles grasped per environment (0: the pick missed the cloth), shape (E,).
        pick: Where the fingertip closed [m], shape (E, 3).
        place: Where the fingertip opened [m], shape (E, 3).
    """

    grasped: np.ndarray
    pick: np.ndarray
    place: np.ndarray


def straight_path(start: np.ndarray, end: np.ndarray, num_frames: int) -> np.ndarray:
    """The default travel: a minimum-jerk straight line [m], shape (num_frames, E, 3)."""
    return minimum_jerk(start, end, num_frames)


def pick_and_place(
    sim: ClothSim,
    pick_xy: np.ndarray,
    place_xy: np.ndarray,
    config: PickPlaceConfig | None = None,
    *,
    active: np.ndarray | None = None,
    path: np.ndarray | None = None,
    carry: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    gripper: int = 0,
    on_frame: Callable[[], None] | None = None,
) -> PickPlaceResult:
    """Runs one pick-and-place in every environment at once.

    Args:
        sim: The simulator; its gripper ``gripper`` does the work and must be open.
        pick_xy: Pick points on the table plane [m], shape (E, 2).
        place_xy: Place points [m], shape (E, 2).
        config: Timing and geometry.
        active: Environments that act, shape (E,); the others are not simulated at all and
            keep their gripper parked.
        path: Optional travel waypoints from above the pick to above the place point [m],
            shape (F, E, 3); default: a straight line at ``lift_height``.
        carry: Optional motion generator that replaces lift, travel and lowering: called
            with the grasp points and the release points [m], each shape (E, 3), once the
            grippers have closed; returns waypoints ending at the release points, shape
            (F, E, 3) (e.g. a task-weighted DMP rollout, ``clothlab.dmp``).
        gripper: Index of the gripper to use.
        on_frame: Called with no arguments after every simulated frame (recording).

    Returns:
        Grasp counts and the actual pick and place points.
    """
    config = config or PickPlaceConfig()
    num_envs = sim.num_envs
    pick_xy = _check_xy("pick_xy", pick_xy, num_envs)
    place_xy = _check_xy("place_xy", place_xy, num_envs)
    active = np.ones(num_envs, bool) if active is None else np.asarray(active, dtype=bool)
    if active.shape != (num_envs,):
        raise ValueError(f"active must have shape ({num_envs},), got {active.shape}")
    if path is not None:
        path = np.asarray(path, dtype=float)
        if path.ndim != 3 or path.shape[1:] != (num_envs, 3) or not np.all(np.isfinite(path)):
            raise ValueError(f"path must be finite with shape (F, {num_envs}, 3), got {path.shape}")
    frames = config.frames(sim.config.frame_dt)
    radius = sim.gripper_specs[gripper].radius

    def move(targets: np.ndarray) -> None:
        """Follows ``targets`` [m], shape (F, E, 3), with the working gripper."""
        follow(sim, targets[:, :, None], [gripper], active=active, on_frame=on_frame)

    # Approach: above the pick point, out of contact (free-space motion is not simulated).
    surface = sim.surface_height(pick_xy[:, None, :], radius)[:, 0]
    # The height of the stack at the place point, before the carried cloth hangs over it.
    place_surface = sim.surface_height(place_xy[:, None, :], radius)[:, 0]
    parked = sim.gripper_positions
    approach = parked.copy()
    approach[active, gripper, :2] = pick_xy[active]
    approach[active, gripper, 2] = surface[active] + config.pre_pick_height
    sim.teleport_grippers(approach)
    guarded_descent(
        sim, np.array([gripper]), active, config.descent_speed, frames["descend"], on_frame
    )
    mask = np.zeros((num_envs, sim.num_grippers), dtype=bool)
    mask[active, gripper] = True
    grasped = sim.close_grippers(mask)[:, gripper]
    pick = sim.gripper_positions[:, gripper]
    if carry is not None:
        release = np.concatenate([place_xy, (place_surface + config.place_height)[:, None]], axis=1)
        waypoints = np.asarray(carry(pick.copy(), release), dtype=float)
        if waypoints.ndim != 3 or waypoints.shape[1:] != (num_envs, 3):
            raise ValueError(
                f"carry must return waypoints of shape (F, {num_envs}, 3), got {waypoints.shape}"
            )
        if not np.all(np.isfinite(waypoints)):
            raise ValueError("carry returned NaN or infinite waypoints")
        move(waypoints)
    else:
        _lift_travel_lower(sim, config, frames, pick, place_xy, place_surface, path, move, gripper)
    place = sim.gripper_positions[:, gripper]
    sim.open_grippers(mask)
    retreat = place + np.array([0.0, 0.0, config.pre_pick_height])
    move(minimum_jerk(place, retreat, frames["settle"]))
    parked_back = sim.gripper_positions
    parked_back[active, gripper] = parked[active, gripper]
    sim.teleport_grippers(parked_back)
    return PickPlaceResult(np.where(active, grasped, 0), pick, place)


def _lift_travel_lower(sim, config, frames, pick, place_xy, place_surface, path, move, gripper):
    """The default carry: straight up to ``lift_height``, along ``path`` (default: a straight
    line), straight down to the place point."""
    table = sim.table_heights
    lifted = pick.copy()
    lifted[:, 2] = table + config.lift_height
    move(minimum_jerk(pick, lifted, frames["lift"]))
    above_place = np.concatenate([place_xy, lifted[:, 2:]], axis=1)
    travel = path if path is not None else straight_path(lifted, above_place, frames["travel"])
    move(travel)
    start = sim.gripper_positions[:, gripper]
    down = np.concatenate([start[:, :2], (place_surface + config.place_height)[:, None]], axis=1)
    move(minimum_jerk(start, down, frames["lower"]))


def guarded_descent(
    sim: ClothSim,
    grippers: np.ndarray,
    active: np.ndarray,
    speed: float,
    num_frames: int,
    on_frame: Callable[[], None] | None = None,
) -> None:
    """Lowers grippers until they touch the cloth or the table, reading the simulation.

    Each frame a gripper moves down by ``speed * frame_dt`` unless a particle is already
    within 90 % of its grasp radius (contact) and never below the top of the cloth (or table)
    directly under it.

    Args:
        sim: The simulator.
        grippers: Indices of the grippers to lower.
        active: Environments whose grippers move, shape (E,).
        speed: Descent speed [m/s].
        num_frames: Frames to spend (the move ends early in place once in contact).
        on_frame: Called with no arguments after every frame.
    """
    step = speed * sim.config.frame_dt
    radius = np.array([sim.gripper_specs[g].radius for g in grippers])
    for _ in range(num_frames):
        positions = sim.gripper_positions
        tips = positions[:, grippers]
        floor = sim.surface_height(tips[..., :2], 0.5 * float(radius.min()))
        touching = sim.nearest_particle_distance(tips) < 0.9 * radius[None, :]
        lowered = np.where(touching, tips[..., 2], np.maximum(tips[..., 2] - step, floor))
        tips[..., 2] = np.where(active[:, None], lowered, tips[..., 2])
        positions[:, grippers] = tips
        sim.set_gripper_targets(positions)
        sim.step(1, env_mask=active)
        if on_frame is not None:
            on_frame()


def _check_xy(name: str, value, num_envs: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (num_envs, 2):
        raise ValueError(f"{name} must have shape ({num_envs}, 2), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return array
