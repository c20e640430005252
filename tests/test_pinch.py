"""Friction-limited sliding pinches (clothlab.sim.pinch): hold below Coulomb's limit, slip
above it, slide along a taut cloth instead of overstretching it, and refuse bad input."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.cloth import ClothSpec, Rectangle, material
from clothlab.sim import ClothSim

GRAVITY = 9.81
#: Pads in the x-z plane (normal y): u = x, v = z.
VERTICAL_PADS = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
SPEC = ClothSpec(Rectangle(0.3, 0.3, (11, 11)), material("cotton-towel"))


def hanging_sheet(grippers: int = 1) -> ClothSim:
    """The 0.3 m sheet hanging flat in the x-z plane, its top edge at z = 1 m."""
    sim = ClothSim(SPEC, grippers=grippers)
    rest = sim.mesh.rest_positions
    top = rest[:, 1].max()
    sheet = np.column_stack([rest[:, 0], np.zeros(len(rest)), 1.0 - (top - rest[:, 1])])
    sim.reset(sheet[None])
    return sim


def sheet_mass(sim: ClothSim) -> float:
    return float(sim.flat_areas[0]) * SPEC.material.areal_density


@pytest.mark.parametrize("hold_ratio", [3.0, 0.3])
def test_a_pinch_holds_below_coulombs_limit_and_lets_go_above_it(hold_ratio):
    sim = hanging_sheet()
    mass = sheet_mass(sim)
    friction = 0.5
    force = hold_ratio * mass * GRAVITY / friction
    grippers = sim.gripper_positions
    grippers[0, 0] = [0.0, 0.0, 0.99]
    sim.teleport_grippers(grippers)
    assert sim.close_pinch(0, VERTICAL_PADS, (0.05, 0.03, 0.005), friction, force)[0] > 0
    start = sim.positions[0, :, 2].mean()
    sim.step(120)
    drop = start - sim.positions[0, :, 2].mean()
    if hold_ratio > 1:
        assert drop < 0.005, "static friction carries the sheet"
        assert sim.pinched_counts[0, 0] > 0
        pull = sim.gripper_forces[0, 0]
        assert pull[2] == pytest.approx(-mass * GRAVITY, rel=0.05), "the pinch reads m g"
    else:
        assert drop > 0.3, "a grip weaker than the weight lets the sheet slide out and fall"
        assert sim.pinched_counts[0, 0] == 0
    assert not sim.diverged[0]


def test_a_pinch_slides_along_a_taut_cloth_instead_of_stretching_it():
    # The sheet hangs from its whole top edge; a strong pinch on its left side edge moves
    # down: the cloth cannot follow, so it slides through the pads, which travel along the
    # edge with the cloth still between them.
    sim = hanging_sheet(grippers=2)
    x = sim.positions[0]
    top = x[:, 2] > x[:, 2].max() - 1e-9
    sim.clamp(1, top[None])
    left = x[:, 0].min()
    grippers = sim.gripper_positions
    grippers[0, 0] = [left + 0.004, 0.0, 0.95]
    sim.teleport_grippers(grippers)
    first = set(np.nonzero(sim.attachments[0] < 0)[0])
    sim.close_pinch(0, VERTICAL_PADS, (0.03, 0.03, 0.005), 0.8, 20.0)
    pinched_first = np.nonzero(sim.pinched[0] == 0)[0]
    assert len(pinched_first) and first.issuperset(pinched_first)
    strains = []
    for _ in range(60):  # 1 s at 0.15 m/s down
        targets = sim.gripper_positions
        targets[0, 0, 2] -= 0.15 / 60
        sim.set_gripper_targets(targets)
        sim.step(1)
        strains.append(sim.peak_strain[0])
    pinched_last = np.nonzero(sim.pinched[0] == 0)[0]
    assert len(pinched_last), "the edge is still between the pads"
    assert not set(pinched_last) & set(pinched_first), "other particles are between them now"
    assert sim.positions[0, pinched_last, 2].mean() < 0.85
    # The pads give way once an edge near them passes 3 % (pinch.TAUT_FACTOR x tolerance),
    # so the strain stays near that; held rigidly, it would pass 30 % within 5 frames.
    assert max(strains) < 0.05, "the pads slide instead of overstretching the cloth"
    assert not sim.diverged[0]


def test_opening_releases_and_bad_pinches_name_the_problem():
    sim = hanging_sheet(grippers=2)
    grippers = sim.gripper_positions
    grippers[0, 0] = [0.0, 0.0, 0.99]
    sim.teleport_grippers(grippers)
    sim.close_pinch(0, VERTICAL_PADS, (0.05, 0.03, 0.005), 0.5, 5.0)
    with pytest.raises(ValueError, match="teleport"):
        sim.teleport_grippers(grippers + 0.1)
    with pytest.raises(ValueError, match="sliding pinch"):
        sim.snapshot(0)
    sim.open_grippers([0])
    sim.step(1)
    assert sim.pinched_counts[0, 0] == 0
    with pytest.raises(ValueError, match="orthonormal"):
        sim.close_pinch(0, 2 * VERTICAL_PADS, (0.05, 0.03, 0.005), 0.5, 5.0)
    with pytest.raises(ValueError, match="half_extents"):
        sim.close_pinch(0, VERTICAL_PADS, (0.05, -0.03, 0.005), 0.5, 5.0)
    with pytest.raises(ValueError, match="force"):
        sim.close_pinch(0, VERTICAL_PADS, (0.05, 0.03, 0.005), 0.5, float("nan"))
    with pytest.raises(ValueError, match="friction"):
        sim.close_pinch(0, VERTICAL_PADS, (0.05, 0.03, 0.005), 0.0, 5.0)
    with pytest.raises(ValueError, match="gripper"):
        sim.close_pinch(5, VERTICAL_PADS, (0.05, 0.03, 0.005), 0.5, 5.0)
    sim.close_grippers([1])
    if sim.grasped_counts[0, 1] > 0:
        with pytest.raises(ValueError, match="already holds"):
            sim.close_pinch(1, VERTICAL_PADS, (0.05, 0.03, 0.005), 0.5, 5.0)


def test_cloth_joins_a_closed_pinch_only_along_the_fabric_it_holds():
    from clothlab.sim.pinch import update_pinch_members

    # Gripper 0's pads hold particle 0; 1 (its neighbour) and 2 (another layer) come between
    # them, 3 stays outside. Gripper 1's pads are elsewhere, around particle 3.
    x = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.001], [0.2, 0.0, 0.0]])
    edges = np.array([[0, 1], [2, 3]])
    frame = np.repeat(np.eye(3)[None], 2, axis=0)
    box = np.array([[0.03, 0.03, 0.005], [0.01, 0.01, 0.005]])
    pads = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]])
    grip = np.array([[0.5, 5.0], [0.0, 0.0]])
    counts = np.zeros(2, dtype=np.int64)
    free = np.full(4, -1)
    pinched = np.array([0, -1, -1, -1])
    args = (x, free, pinched, pads, frame, box, grip, counts, edges)
    update_pinch_members(*args, -1)
    assert pinched.tolist() == [0, 0, -1, -1] and counts.tolist() == [2, 0]
    grip[1] = [0.5, 5.0]  # gripper 1 closes: it takes all between its pads, gripper 0 does not
    update_pinch_members(*args, 1)
    assert pinched.tolist() == [0, 0, -1, 1] and counts.tolist() == [2, 1]
    pinched[:] = -1  # gripper 0 closes again; gripper 1 stays closed and takes no stranger
    update_pinch_members(*args, 0)
    assert pinched.tolist() == [0, 0, 0, -1], "closing pads take all the cloth between them"
    assert counts.tolist() == [3, 0]
