"""Action primitives and gripper trajectories."""

from clothlab.primitives.execute import follow
from clothlab.primitives.fling import FlingMotionConfig, fling
from clothlab.primitives.fold_arcs import arc_duration, fold_arc, fold_retreat
from clothlab.primitives.pick_place import (
    PickPlaceConfig,
    PickPlaceResult,
    guarded_descent,
    pick_and_place,
    straight_path,
)
from clothlab.primitives.trajectory import lift_and_place, minimum_jerk

__all__ = [
    "FlingMotionConfig",
    "fling",
    "guarded_descent",
    "PickPlaceConfig",
    "PickPlaceResult",
    "arc_duration",
    "fold_arc",
    "fold_retreat",
    "follow",
    "lift_and_place",
    "minimum_jerk",
    "pick_and_place",
    "straight_path",
]
