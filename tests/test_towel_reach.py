"""The towel pipeline's reach check (benchmarks/towel_reach.py) on the dual-arm rig."""

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mink")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from towel_reach import GRID, Reach  # noqa: E402


@pytest.fixture(scope="module")
def reach():
    return Reach("dual_ur5")


def _cell(point):
    return tuple(int(k) for k in np.round(np.asarray(point) / GRID))


def test_the_arms_reach_the_table_in_front_of_them_but_not_the_hang_point(reach):
    # Seed 003's layout: arms at x = -0.45 / 0.45, 35 cm behind the table's centre.
    assert reach.reaches("left", _cell((-0.2, 0.0, 0.05)))
    assert reach.reaches("right", _cell((0.2, 0.0, 0.05)))
    assert not reach.reaches("left", _cell((0.0, 0.0, 1.4)))
    assert not reach.reaches("right", _cell((1.5, 0.0, 0.05)))


def test_highest_reach_above_the_table_centre_is_about_the_arm_length(reach):
    # A UR5's links stretch about 0.92 m from its shoulder (0.09 m up), 1.07 m with the 15 cm
    # gripper; the table's centre is 0.57 m from each base, so the TCP reaches about 1.0 m
    # above it.
    height = reach.highest_above("left", (0.0, 0.0))
    assert 0.85 < height < 1.15
    assert reach.reaches("left", _cell((0.0, 0.0, height - 0.02)))
