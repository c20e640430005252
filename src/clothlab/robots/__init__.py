"""Robots in the loop (extra ``clothlab[robots]``): models from ``example-robot-data``, scenes
built with ``mujoco.MjSpec``, inverse kinematics with ``mink`` and motion planning with
``ompl``. Importing this package is light; MuJoCo and the solvers load on first use."""

from clothlab.robots.models import (
    ROBOTS,
    ArmSpec,
    Mount,
    ParallelGripperSpec,
    RobotSpec,
    robot_spec,
)

__all__ = ["ROBOTS", "ArmSpec", "Mount", "ParallelGripperSpec", "RobotSpec", "robot_spec"]
