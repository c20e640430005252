"""The towel pipeline's folds on seed 003's two arms (:mod:`clothlab.pipeline.towel_arms`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("mink")

from clothlab.cloth.towels import towel  # noqa: E402
from clothlab.pipeline.towel_arms import ArmTowelCell  # noqa: E402
from clothlab.pipeline.towel_corners import halving_fold, order_corners  # noqa: E402
from clothlab.pipeline.towel_folding import Folding  # noqa: E402
from clothlab.pipeline.towel_scene import TowelCell  # noqa: E402
from clothlab.pipeline.towel_trial import PIPELINE_SPACING  # noqa: E402
from clothlab.sim import ClothSim  # noqa: E402


def _flat(name: str, offset=(0.0, 0.0)) -> TowelCell:
    """A floating-gripper cell with towel ``name`` lying flat, its centre at ``offset`` [m]."""
    item = towel(name)
    flat = ClothSim(item.spec(PIPELINE_SPACING)).flat_positions(center=offset)[0]
    return TowelCell.create(item, flat, PIPELINE_SPACING)


def _corners(cell: TowelCell) -> np.ndarray:
    return order_corners(cell.positions[cell.sim.mesh.corner_indices, :2])


def test_the_arms_fold_a_flat_towel_in_half_keeping_their_grasps_apart():
    floating = _flat("napkin-40x40")
    arms = ArmTowelCell.from_cell(floating)
    assert np.array_equal(arms.positions, floating.positions), "the towel as it lay"
    spans = []

    def span():
        if len(arms.held(0)) and len(arms.held(1)):
            spans.append(float(np.linalg.norm(np.diff(arms.gripper_positions(), axis=0))))

    arms.on_frame = span
    folding = Folding(arms, detector=None)
    folding.corners = _corners(arms)
    outcome = folding.fold_1()
    assert outcome.ok, outcome.detail
    assert outcome.coverage == pytest.approx(0.5, abs=0.1)
    assert arms.stats.unreached == 0 and arms.stats.ik_failures == 0
    # The arc keeps the grippers' distance; the arms' servos lag it by millimetres.
    assert len(spans) > 30 and np.ptp(spans) < 0.01
    assert not arms.held(0).size and not arms.held(1).size, "both let go"


def test_the_fold_the_arms_reach_is_chosen_and_floating_grippers_keep_theirs():
    # A 50 x 70 cm towel lying 15 cm beyond the table's centre: its far short edge lies
    # 0.85 m in front of the arms' bases, out of their reach; the near one within.
    floating = _flat("kitchen-towel-50x70", offset=(0.0, 0.15))
    corners = _corners(floating)
    _, b, c, _ = corners
    far, _ = halving_fold(corners, c - b)
    assert np.all(far[:, 1] > 0.4)
    folding = Folding(floating, detector=None)
    assert np.array_equal(folding._halving(corners, [c - b])[0], far)
    arms = ArmTowelCell.from_cell(floating)
    far_arc = Folding(arms, detector=None)._planned_arc(far, halving_fold(corners, c - b)[1])
    assert arms.reach_share(far_arc) < 1.0
    chosen, _ = Folding(arms, detector=None)._halving(corners, [c - b])
    assert np.all(chosen[:, 1] < 0.0), "the arms carry the near edge over instead"


def test_the_arms_reach_the_table_in_front_not_beyond_it():
    arms = ArmTowelCell.from_cell(_flat("washcloth-30x30"))
    near = np.tile([[[-0.2, 0.0, 0.05], [0.2, 0.0, 0.05]]], (4, 1, 1))
    assert arms.reach_share(near) == 1.0
    assert arms.reach_share(near + [0.0, 1.5, 0.0]) == 0.0


def test_the_arm_cell_refuses_what_arms_cannot_do():
    floating = _flat("washcloth-30x30")
    arms = ArmTowelCell.from_cell(floating)
    with pytest.raises(RuntimeError, match="teleport"):
        arms.teleport(0, [0.0, 0.0, 0.5])
    with pytest.raises(ValueError, match="from above"):
        arms.grasp(0, [0.0, 0.0, 0.0], approach=(1.0, 0.0, 0.0))
    corner = floating.positions[floating.sim.mesh.corner_indices[0]]
    assert floating.grasp(1, corner) > 0
    with pytest.raises(ValueError, match="release it first"):
        ArmTowelCell.from_cell(floating)


def test_the_benchmark_can_fold_on_the_arms(tmp_path):
    from clothlab.cli import main

    out = tmp_path / "arms.json"
    main(["bench", "towel-pipeline", "--trials", "1", "--fold-arms", "--json", str(out)])
    results = json.loads(out.read_text())
    assert results["config"]["fold_arms"] is True
    trial = results["trials"][0]
    if "fold_1" in trial["states"]:
        assert set(trial["arms"]) >= {"unreached", "ik_failures", "turned", "tilted"}
    else:
        assert trial["arms"] is None


def test_a_fold_on_the_arms_repeats_exactly():
    runs = []
    for _ in range(2):
        arms = ArmTowelCell.from_cell(_flat("washcloth-30x30"))
        folding = Folding(arms, detector=None)
        folding.corners = _corners(arms)
        assert folding.fold_1().ok
        runs.append(arms.positions.copy())
    assert np.array_equal(*runs), "seeded plans and IK: the same fold twice"


def test_a_drag_and_turn_keeps_the_grasps_apart_and_ends_turned_at_its_target():
    from clothlab.pipeline.towel_motions import turn_path

    held = np.array([[-0.2, -0.3, 0.01], [0.2, -0.3, 0.01]])
    path = turn_path(held, np.array([0.0, -0.2]), np.pi / 2, np.array([0.0, 0.0]), 50)
    assert path.shape == (50, 2, 3) and np.allclose(path[0], held, atol=1e-3), "starts there"
    spans = np.linalg.norm(path[:, 0] - path[:, 1], axis=1)
    assert np.allclose(spans, 0.4), "the stack is carried, not stretched"
    # A quarter turn about the centre, which ends at the target: (-0.2, -0.1) -> (0.1, -0.2).
    assert np.allclose(path[-1, :, :2], [[0.1, -0.2], [0.1, 0.2]])
    assert np.allclose(path[..., 2], 0.01), "on the table, at the grasps' height"
