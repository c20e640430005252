"""Two-gripper motions the stages of seed 003's towel pipeline share: laying a held towel down
onto the table, stretching the edge between the grasps taut, letting go, dragging and turning
a folded stack (seed ``003_6657a2c65b0f0622.txt``, Figure 1.5, 1.7-1.8, 1.9-1.10 and the
turns between the folds).
"""

from __future__ import annotations

import numpy as np

from clothlab.pipeline.towel_scene import GRIP_RADIUS, HANG_XY, TowelCell
from clothlab.primitives.trajectory import minimum_jerk

#: Pull of the cloth on the two grasps along the line between them at which the edge
#: between them is taut [N]. A 40 cm napkin held 1 cm inside two corners reads under 0.1 N
#: while the edge sags; the pull passes 1 N at 38.4 cm, where the edge is straight, and 2 N
#: 4 mm further on, where the cloth next to the grasps is stretched 15 %.
TAUT_TENSION = 1.0
#: Farthest the grasps are moved apart when stretching [m] (the longest towel edge is 1.1 m).
MAX_SPAN = 1.2
#: A lay-down's sweep starts with the hanging towel this far above the table [m].
LAY_CLEARANCE = 0.2
#: How far each grasp moves outward per stretching step [m], and the step's length [s].
STRETCH_STEP = 0.002
STRETCH_STEP_SECONDS = 0.04
#: A swing of the hanging towel: this many back-and-forth cycles of this period [s].
SWING_CYCLES = 2
SWING_PERIOD = 1.0


def edge_tension(cell: TowelCell) -> float:
    """Pull of the cloth on grippers 0 and 1 towards each other, along the horizontal line
    between them, averaged over both [N] (negative when the cloth pushes them apart)."""
    grips = cell.sim.gripper_positions[0]
    forces = cell.sim.gripper_forces[0]
    apart = grips[0] - grips[1]
    apart[2] = 0.0
    norm = float(np.linalg.norm(apart))
    if norm < 1e-9:
        return 0.0
    apart /= norm
    return 0.5 * float(forces[1] @ apart - forces[0] @ apart)


def stretch_apart(cell: TowelCell, tension: float = TAUT_TENSION, max_span: float = MAX_SPAN):
    """Moves grippers 0 and 1 apart along the horizontal line between them until the cloth
    pulls them back with ``tension`` [N] (the edge between the grasps is taut) or they are
    ``max_span`` [m] apart; the span reached [m]. A force reading, as a robot's wrist
    force-torque sensors give: the span needs no knowledge of the towel's size."""
    frames = cell.frames_for(STRETCH_STEP_SECONDS)
    span = 0.0
    for _ in range(int(max_span / STRETCH_STEP) + 1):  # each step widens by 2 STRETCH_STEP
        grips = cell.sim.gripper_positions
        apart = grips[0, 0] - grips[0, 1]
        apart[2] = 0.0
        span = float(np.linalg.norm(apart))
        if span >= max_span or edge_tension(cell) >= tension or span < 1e-9:
            return span
        outward = STRETCH_STEP * apart / span
        grips[0, 0] += outward
        grips[0, 1] -= outward
        cell.sim.set_gripper_targets(grips)
        cell.step(frames)
    return span


def hanging_depth(cell: TowelCell) -> float:
    """How far the towel hangs below the higher of grippers 0 and 1 [m]: the side depth
    camera's lowest cloth point."""
    seen = cell.cloth_points("side")
    top = float(cell.sim.gripper_positions[0, :2, 2].max())
    return top - float(seen[:, 2].min()) if len(seen) else 0.0


def swing(cell: TowelCell, amplitude: float) -> None:
    """Swings grippers 0 and 1 together ``amplitude`` [m] to either side of where they are,
    horizontally across the line between them (:data:`SWING_CYCLES` cycles of
    :data:`SWING_PERIOD`), and lets the towel settle: folds that still hang closed after a
    lift, held where the cloth lies on itself, swing open more often.
    """
    grips = cell.sim.gripper_positions[0, [1, 0]].copy()
    line = grips[1] - grips[0]
    line[2] = 0.0
    norm = float(np.linalg.norm(line))
    if amplitude <= 0.0 or norm < 1e-9:
        return
    across = amplitude * np.array([-line[1], line[0], 0.0]) / norm
    for _ in range(SWING_CYCLES):
        cell.move([1, 0], grips + across, 0.25 * SWING_PERIOD)
        cell.move([1, 0], grips - across, 0.5 * SWING_PERIOD)
        cell.move([1, 0], grips, 0.25 * SWING_PERIOD)
    cell.settle(1.0)


def lay_down(
    cell: TowelCell,
    span: float,
    height: float,
    shift=(0.0, 0.0),
    stretch: bool = False,
    swing_amplitude: float = 0.0,
) -> tuple[float, float]:
    """Brings grippers 1 (left) and 0 (right) level ``span`` [m] apart at ``height`` [m] and
    sweeps the hanging towel down onto the table at 45 degrees, grasps leading, so that it
    lies flat behind them, centred on the table's middle moved by ``shift`` [m] ``(x, y)``.
    With ``swing_amplitude`` [m] above 0 the hanging towel is first swung (:func:`swing`);
    with ``stretch`` the grasps are then pulled apart until the edge between them is taut
    (:func:`stretch_apart`). The sweep starts :data:`LAY_CLEARANCE` above where the towel
    hangs to, and as far back as half that depth (the side camera's lowest point, not the
    towel's size: an oblong towel may hang by either edge).

    Returns:
        ``(span, depth)``: how far apart the grasps held the towel before the sweep and how
        far it hung below them [m] (its size as the robot saw it).
    """
    x, y = HANG_XY[0] + shift[0], HANG_XY[1] + shift[1]

    def level(apart: float, hang: float) -> np.ndarray:  # grippers 1 and 0, shape (2, 3)
        return np.array([[x - 0.5 * apart, y, hang], [x + 0.5 * apart, y, hang]])

    hang = height - 0.05
    cell.move([1, 0], level(span, hang), 1.5)
    cell.settle(1.0)
    swing(cell, swing_amplitude)
    apart = stretch_apart(cell) if stretch else span
    depth = hanging_depth(cell)
    lowered = max(0.0, hang - (depth + LAY_CLEARANCE))
    hang -= lowered
    # A sweep as long as it is deep: once the towel touches the table, the grasps move on as
    # far as they go down, so the rest of it lies flat behind them, about as long as it hung.
    drop = hang - 0.03
    grasps = level(apart, hang) + [0.0, drop - 0.5 * depth, 0.0]
    cell.move([1, 0], grasps, 1.0 + 2.0 * lowered)  # 0.5 m/s down at most
    cell.settle(1.0)
    cell.move([1, 0], grasps + [0.0, -drop, 0.03 - hang], 2.5)
    return apart, depth


def grasp_distance(cell: TowelCell) -> float:
    """How much cloth lies between what grippers 0 and 1 hold, at least [m]: the distance
    between the grippers (the robot's kinematics) less each grasp's reach."""
    grips = cell.sim.gripper_positions[0]
    return max(0.02, float(np.linalg.norm(grips[0] - grips[1])) - 2.0 * GRIP_RADIUS)


def release_both(cell: TowelCell) -> list[np.ndarray]:
    """Opens both grippers, lifts them clear and parks them; the particles gripper 1 and
    gripper 0 held."""
    ends = [cell.held(1), cell.held(0)]
    cell.open(0)
    cell.open(1)
    up = cell.gripper_positions() + [0.0, 0.0, 0.15]
    cell.move([0, 1], up, 0.5)
    cell.park(0)
    cell.park(1)
    cell.settle(1.0)
    return ends


def turn_path(
    held: np.ndarray, centre: np.ndarray, angle: float, target: np.ndarray, frames: int
) -> np.ndarray:
    """A drag and turn on the table: grasps at ``held`` [m], shape (2, 3), carried about
    ``centre`` [m] ``(x, y)`` by ``angle`` [rad] while that centre moves to ``target`` [m]
    ``(x, y)``, at their heights; one waypoint per frame, shape (frames, 2, 3)."""
    held = np.asarray(held, dtype=float)
    centre, target = np.asarray(centre, dtype=float), np.asarray(target, dtype=float)
    progress = minimum_jerk(np.zeros(1), np.ones(1), int(frames))[:, 0]
    path = np.repeat(held[None], len(progress), axis=0)
    for frame, share in enumerate(progress):
        cos, sin = np.cos(angle * share), np.sin(angle * share)
        rotation = np.array([[cos, -sin], [sin, cos]])
        moved = centre + share * (target - centre)
        path[frame, :, :2] = moved + (held[:, :2] - centre) @ rotation.T
    return path


__all__ = [
    "turn_path",
    "edge_tension",
    "grasp_distance",
    "hanging_depth",
    "lay_down",
    "release_both",
    "stretch_apart",
    "swing",
]
