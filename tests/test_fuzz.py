"""Property-based fuzzing: random gripper motions never produce NaN or unbounded strain."""

from __future__ import annotations

import numpy as np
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
        st.floats(-0.1, 0.6),  # target [m]
        st.integers(1, 20),  # frames to get there
        st.booleans(),  # release afterwards
    ),
    min_size=1,
    max_size=4,
)


@settings(max_examples=25, deadline=None)
@given(moves=moves)
def test_random_gripper_motions_stay_finite_and_bounded(moves):
    sim = ClothSim(CLOTH, grippers=1)
    limit = sim.config.max_strain
    for particle, tx, ty, tz, frames, release in moves:
        tip = sim.positions[:, [particle]]
        if sim.grasped_counts[0, 0] == 0:
            sim.teleport_grippers(tip)
            sim.close_grippers()
        sim.set_gripper_targets(np.array([[[tx, ty, tz]]]))
        sim.step(frames)
        x = sim.positions
        assert np.all(np.isfinite(x)) and np.all(np.isfinite(sim.velocities))
        if not sim.diverged[0]:
            assert sim.edge_strain()[0] <= limit
        if release:
            sim.open_grippers()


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
