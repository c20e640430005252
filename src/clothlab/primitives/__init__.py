"""Action primitives and gripper trajectories."""

from clothlab.primitives.execute import follow
from clothlab.primitives.trajectory import lift_and_place, minimum_jerk

__all__ = ["follow", "lift_and_place", "minimum_jerk"]
