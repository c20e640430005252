"""Action primitives and gripper trajectories."""

from clothlab.primitives.execute import follow
from clothlab.primitives.pick_place import (
    PickPlaceConfig,
    PickPlaceResult,
    pick_and_place,
    straight_path,
)
from clothlab.primitives.trajectory import lift_and_place, minimum_jerk

__all__ = [
    "PickPlaceConfig",
    "PickPlaceResult",
    "follow",
    "lift_and_place",
    "minimum_jerk",
    "pick_and_place",
    "straight_path",
]
