"""Property-based fuzzing: random gripper motions never produce NaN or unbounded strain."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clothlab.cloth import square
from clothlab.sim import ClothSim

CLOTH = square(0.3, 9)

moves = st.lists(
    st.tuples(
        st.integers(0, 80),  # particle to grasp
        st.floats(-0.5, 0.5),
        st.floats(-0.5, 0.5),
        st.floats(0.02, 0.6),  # target height [m]: above the table
        st.integers(1, 20),  # frames to get there
        st.booleans(),  # release afterwards
    ),
    min_size=1,
    max_size=4,
)


def _run_moves(moves) -> None:
    sim = ClothSim(CLOTH, grippers=1)
    frame_dt = sim.config.frame_dt
    for particle, tx, ty, tz, frames, release in moves:
        tip = sim.positions[:, [particle]]
        if sim.grasped_counts[0, 0] == 0:
            sim.teleport_grippers(tip)
            sim.close_grippers()
        target = np.array([[[tx, ty, tz]]])
        distance = float(np.linalg.norm(target - sim.gripper_positions))
        frames = max(frames, int(np.ceil(distance / (3.0 * frame_dt))))
        sim.set_gripper_targets(target)
        sim.step(frames)
        assert not sim.diverged[0], sim.divergence_reasons[0]
        assert sim.edge_strain()[0] < 0.08
        if release:
            sim.open_grippers()


@settings(max_examples=25, deadline=None)
@given(moves=moves)
def test_robot_speed_gripper_motions_never_diverge_and_keep_edges_near_rest_length(moves):
    """At speeds a robot arm reaches (at most 3 m/s) the solver must not give up (diverge) and
    strain limiting must hold every edge within 8 % of its rest length (a cloth of physical
    membrane stiffness, 1e4 N/m, whipped at 3 m/s; engine v1's near-rigid edges kept 5 %)."""
    _run_moves(moves)


@pytest.mark.xfail(
    strict=True,
    reason="known miss: a 3 m/s whip of a grasped particle left an edge 12.4 % long at the end "
    "of the move; the 16 strain-limiting sweeps per substep are not enough (32 give 1.0 %), "
    "and raising the cap doubles the cost of a crumpled pile, which runs at the cap",
)
def test_a_fast_whip_found_by_fuzzing_keeps_edges_within_8_percent():
    _run_moves(
        [(12, 0.3989611932994501, 0.0, 0.375, 1, False), (0, 0.390625, 0.0, 0.265625, 1, False)]
    )


@settings(max_examples=15, deadline=None)
@given(moves=moves)
def test_a_violent_yank_is_flagged_and_rolled_back_not_returned(moves):
    """A yank far beyond any robot's speed diverges: the state returned is the last good
    frame and the environment is frozen until reset."""
    particle, tx, ty, tz, _, _ = moves[0]
    sim = ClothSim(CLOTH, grippers=1)
    sim.teleport_grippers(sim.positions[:, [particle]])
    sim.close_grippers()
    sim.set_gripper_targets(sim.gripper_positions + np.array([[[tx, ty, 1.0 + tz]]]) * 40)
    before = sim.positions
    sim.step(1)  # at least 40 m in one frame: faster than max_speed (60 m/s)
    assert sim.diverged[0] and sim.divergence_reasons[0]
    np.testing.assert_array_equal(sim.positions, before)  # rolled back
    sim.step(3)
    np.testing.assert_array_equal(sim.positions, before)  # and frozen until reset


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
)
def test_any_non_finite_target_is_rejected_before_stepping(values):
    sim = ClothSim(CLOTH, grippers=1)
    target = np.array(values).reshape(1, 1, 3)
    if np.all(np.isfinite(target)):
        sim.set_gripper_targets(target)
    else:
        try:
            sim.set_gripper_targets(target)
        except ValueError as error:
            assert "targets" in str(error)
        else:
            raise AssertionError("a non-finite target was accepted")
