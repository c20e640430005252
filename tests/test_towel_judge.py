"""The evaluator's judgements of seed 003's pipeline (``clothlab.pipeline.towel_judge``): a
towel's edges, which of them lie exposed, which corner a detection or a grasp finds, and
the fold planning's refusal of corners that put the fold line between the grasps."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.cloth.towels import towel
from clothlab.pipeline.towel_judge import (
    adjacent,
    corner_at,
    exposed_edges,
    held_corner,
    towel_edges,
)
from clothlab.pipeline.towel_scene import TowelCell
from clothlab.pipeline.towel_trial import PIPELINE_SPACING
from clothlab.pipeline.towel_views import (
    CornerDetections,
    TrueCorners,
    corner_detections,
    with_outline_corners,
)


def _flat_cell(name: str = "tea-towel-45x70") -> TowelCell:
    item = towel(name)
    cell = TowelCell.create(item, np.zeros((_particles(item), 3)), PIPELINE_SPACING)
    cell.sim.reset(cell.sim.flat_positions())
    return cell


def _particles(item) -> int:
    from clothlab.sim import ClothSim

    return ClothSim(item.spec(PIPELINE_SPACING)).num_particles


def _lifting_cell(monkeypatch, coverage: float, **fields):
    """A stand-in cell for the alignment's lifts: grasps hold, the lay-down reports a
    0.3 x 0.5 m hanging towel and the release no held particles."""
    from types import SimpleNamespace

    from clothlab.pipeline import towel_folding

    monkeypatch.setattr(towel_folding, "lay_down", lambda *args, **kwargs: (0.3, 0.5))
    monkeypatch.setattr(towel_folding, "release_both", lambda cell: [[], []])
    defaults = {
        "grasp_pair": lambda points, inset, reaches: [5, 5],
        "coverage": lambda: coverage,
        "hang_height": 0.73,
        "diverged": False,
    }
    return SimpleNamespace(**{**defaults, **fields})


def test_a_towel_has_four_edges_along_its_outline():
    cell = _flat_cell()
    mesh = cell.sim.mesh
    rest = mesh.rest_positions
    edges = towel_edges(mesh)
    assert len(edges) == 4
    for a, b, outline in edges:
        assert {a, b} <= set(outline.tolist())
        side = np.linalg.norm(rest[b] - rest[a])
        assert len(outline) == round(side / PIPELINE_SPACING) + 1
        assert adjacent(mesh, a, b)
    first, _, _, _ = (int(c) for c in mesh.corner_indices)
    diagonal = max(
        (int(c) for c in mesh.corner_indices),
        key=lambda c: np.linalg.norm(rest[c] - rest[first]),
    )
    assert not adjacent(mesh, first, diagonal)


def test_a_flat_towel_exposes_its_four_edges_and_a_folded_one_only_the_top_edge():
    cell = _flat_cell()
    assert len(exposed_edges(cell, 0.75)) == 4
    # Folded in half across its length, the far half 3 cm above the near half.
    x = cell.positions.copy()
    far = x[:, 1] > 0
    x[far, 1] = -x[far, 1]
    x[far, 2] += 0.03
    cell.sim.reset(x[None])
    exposed = exposed_edges(cell, 0.75)
    assert len(exposed) == 1
    a, b = exposed[0]
    assert np.all(x[[a, b], 2] > 0.02), "the folded-over edge, on top"


def test_detections_and_grasps_find_the_corner_within_reach():
    cell = _flat_cell()
    mesh = cell.sim.mesh
    corner = int(mesh.corner_indices[0])
    point = cell.positions[corner, :2]
    assert corner_at(cell, point + [0.03, 0.0], 0.04) == corner
    assert corner_at(cell, point + [0.05, 0.0], 0.04) == -1
    rest = mesh.rest_positions
    near = np.flatnonzero(np.linalg.norm(rest - rest[corner], axis=1) < 0.03)
    assert held_corner(mesh, near, 0.04) == corner
    middle = np.array([int(np.argmin(np.linalg.norm(rest - rest.mean(axis=0), axis=1)))])
    assert held_corner(mesh, middle, 0.04) == -1
    assert held_corner(mesh, np.array([], dtype=int), 0.04) == -1


def test_a_grasp_that_closes_beside_the_towel_is_tried_once_more_on_the_cloth_seen():
    cell = _flat_cell()
    corners = cell.positions[cell.sim.mesh.corner_indices[:2], :2]
    outward = np.array([[-1.0, -1.0], [1.0, -1.0]]) / np.sqrt(2.0)  # diagonally off corners
    # 3 cm outside two corners: the pinches close on nothing, then on the cloth seen.
    beside = corners + 0.03 * outward
    assert min(cell.grasp_pair(beside, 0.0)) > 0
    held = [cell.positions[cell.held(g), :2].mean(axis=0) for g in (1, 0)]
    assert np.linalg.norm(np.array(held) - corners, axis=1).max() < 0.035
    cell.sim.open_grippers([0, 1])
    # 10 cm off, no cloth is near enough to try: still a miss.
    assert cell.grasp_pair(corners + 0.1 * outward, 0.0) == [0, 0]


def test_a_fold_line_between_the_grasps_is_a_keypoint_miss_not_a_crash():
    from clothlab.pipeline.towel_folding import Folding

    cell = _flat_cell()
    corners = cell.positions[cell.sim.mesh.corner_indices, :2]
    near = corners[np.argsort(corners[:, 1])[:2]]  # one short edge's two corners
    line = (np.array([0.0, -0.5]), np.array([0.0, 0.5]))  # runs between them
    folding = Folding(cell, None)
    outcome = folding._fold(near, line, layers=1)
    assert not outcome.ok and outcome.failure == "keypoint_miss"
    assert "one side of the fold line" in outcome.detail["reason"]
    assert len(cell.held(0)) == len(cell.held(1)) == 0, "both grippers let go"


def test_each_repeated_alignment_moves_the_lay_down_by_how_far_off_the_last_one_ended(
    monkeypatch,
):
    from types import SimpleNamespace

    from clothlab.pipeline import towel_folding
    from clothlab.pipeline.towel_folding import Folding

    rectangle = np.array([[-0.15, -0.25], [0.15, -0.25], [0.15, 0.25], [-0.15, 0.25]])
    seen = iter([rectangle + [0.0, 0.3], rectangle + [0.0, 0.12], rectangle + [0.0, 0.02]])
    shifts = []
    monkeypatch.setattr(
        towel_folding,
        "lay_down",
        lambda cell, span, height, shift, stretch, swing_amplitude: (
            shifts.append(np.array(shift)) or (0.3, 0.5)
        ),
    )
    monkeypatch.setattr(towel_folding, "release_both", lambda cell: [[], []])
    cell = SimpleNamespace(
        grasp_pair=lambda points, inset, reaches: [5, 5],
        coverage=lambda: 1.0,
        hang_height=0.73,
        diverged=False,
    )
    folding = Folding(cell, None)
    folding._corners = lambda: (next(seen), None)  # all four detected
    first = folding.align()  # laid down by lift_unfold: not corrected
    second = folding.align()  # laid down by the first alignment, 12 cm off
    third = folding.align()
    assert not first.done and not second.done and third.ok and third.done
    assert shifts[0] == pytest.approx([0.0, 0.0])
    assert shifts[1] == pytest.approx([0.0, -0.12])


def test_stretching_stops_when_the_edge_between_the_grasps_is_taut():
    from clothlab.pipeline.towel_motions import edge_tension, stretch_apart

    cell = _flat_cell("napkin-40x40")
    corners = cell.positions[cell.sim.mesh.corner_indices, :2]
    edge = corners[np.argsort(corners[:, 1])[:2]]  # two corners of one 40 cm edge
    assert min(cell.grasp_pair(edge, 0.01)) > 0
    # Lifted with the grasps 20 cm apart, the edge between them sags.
    cell.move([1, 0], np.array([[-0.1, 0.0, 0.6], [0.1, 0.0, 0.6]]), 1.5)
    cell.settle(1.0)
    assert edge_tension(cell) < 0.5
    span = stretch_apart(cell)
    assert 0.37 < span < 0.39, "taut: the grasps lie 1 cm inside the 40 cm edge's corners"
    assert edge_tension(cell) >= 1.0
    assert np.max(cell.sim.edge_strain()) < 0.1
    assert len(cell.held(0)) and len(cell.held(1))


def test_the_outline_runs_straight_along_an_edge_but_not_across_the_towel():
    from clothlab.pipeline.towel_views import CornerDetections, outline_evidence

    cloth = np.zeros((100, 100), dtype=bool)
    cloth[20:80, 20:80] = True
    pixels = np.array([[20.0, 20.0], [79.0, 20.0], [79.0, 79.0]])  # (u, v)
    found = CornerDetections(np.zeros((3, 2)), pixels, np.ones(3), cloth, 200.0)
    assert outline_evidence(found, 0, 1) == 1.0  # the top edge: table above, cloth below
    assert outline_evidence(found, 1, 2) == 1.0
    assert outline_evidence(found, 0, 2) == 0.0  # the diagonal: cloth on both sides
    assert outline_evidence(found, 0, 0) == 0.0


@pytest.mark.parametrize(
    ("width", "length", "degrees", "expected"),
    [(0.3, 0.5, 5.0, 5.0), (0.3, 0.5, 88.0, 88.0), (0.4, 0.4, 88.0, 2.0), (0.4, 0.4, 30.0, 30.0)],
)
def test_a_square_towel_turned_a_quarter_is_aligned_and_an_oblong_one_is_not(
    width, length, degrees, expected
):
    from clothlab.pipeline.towel_corners import order_corners, towel_turn

    half = 0.5 * np.array([[-width, -length], [width, -length], [width, length], [-width, length]])
    angle = np.radians(degrees)
    turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    corners = order_corners(half @ turn.T + [0.1, -0.05])
    assert np.degrees(towel_turn(corners)) == pytest.approx(expected, abs=1e-6)


def test_the_four_corners_are_the_detections_the_outline_follows_not_the_strongest():
    from clothlab.pipeline.towel_corners import outlined_quadrilateral
    from clothlab.pipeline.towel_views import CornerDetections

    cloth = np.zeros((100, 100), dtype=bool)
    cloth[20:80, 30:70] = True
    crease = [50.0, 45.0]  # a corner-like fold inside the towel, detected strongest
    pixels = np.array([crease, [30.0, 20.0], [69.0, 20.0], [69.0, 79.0], [30.0, 79.0]])
    scores = np.array([0.9, 0.5, 0.4, 0.3, 0.2])
    found = CornerDetections(pixels / 100.0, pixels, scores, cloth, 200.0)
    assert sorted(outlined_quadrilateral(found).tolist()) == [1, 2, 3, 4]
    three = CornerDetections(pixels[:3] / 100.0, pixels[:3], scores[:3], cloth, 200.0)
    assert outlined_quadrilateral(three) is None


@pytest.mark.parametrize("missing", range(4))
def test_three_corners_of_a_turned_rectangle_give_the_fourth(missing):
    from clothlab.pipeline.towel_corners import completed_rectangle

    turn = np.radians(25.0)
    rotation = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    corners = np.array([[0.0, 0.0], [0.3, 0.0], [0.3, 0.5], [0.0, 0.5]]) @ rotation.T + 0.1
    three = np.delete(corners, missing, axis=0)[::-1]
    completed = completed_rectangle(three)
    assert completed[:3] == pytest.approx(three)
    assert completed[3] == pytest.approx(corners[missing], abs=1e-9)
    # Three detections that are not three corners (a crease among them): no rectangle.
    assert completed_rectangle([[0.0, 0.0], [0.3, 0.0], [0.15, 0.05]]) is None


@pytest.mark.parametrize("edge", ["short", "long"])
def test_a_towel_lifted_by_either_edge_is_laid_down_flat_on_the_table_centre(edge):
    from clothlab.pipeline.towel_motions import lay_down, release_both
    from clothlab.pipeline.towel_scene import HANG_XY

    cell = _flat_cell("guest-towel-30x50")
    corners = cell.positions[cell.sim.mesh.corner_indices, :2]
    apart = np.linalg.norm(corners[0] - corners[1:], axis=1)
    other = 1 + int(np.argmin(apart) if edge == "short" else np.argsort(apart)[1])
    pair = corners[[0, other]]
    pair = pair[np.argsort(pair[:, 0])]  # gripper 1 left, gripper 0 right
    assert min(cell.grasp_pair(pair, 0.01)) > 0
    length = float(np.linalg.norm(pair[1] - pair[0]))
    lay_down(cell, length - 0.02, 0.8, stretch=True)
    release_both(cell)
    centre = cell.positions[:, :2].mean(axis=0)
    assert np.linalg.norm(centre - np.asarray(HANG_XY)) < 0.06, f"{edge} edge: off centre"
    assert cell.coverage() > 0.85


def test_the_exposed_edge_runs_from_the_held_corner_along_the_outline():
    from clothlab.pipeline.towel_views import CornerDetections, edge_ends, outline_evidence

    cloth = np.zeros((100, 100), dtype=bool)
    cloth[20:80, 20:80] = True
    pixels = np.array([[79.0, 79.0], [50.0, 50.0], [20.0, 79.0], [21.0, 21.0]])
    scores = np.array([0.5, 0.9, 1.0, 0.7])
    found = CornerDetections(pixels / 100.0, pixels, scores, cloth, 200.0)
    start = np.array([0.2, 0.79])  # the held corner lies at detection 2
    # Detection 1 (inside the towel) scores high but no outline runs to it; the outline runs
    # to 0 and to 3, and 3 scores higher.
    first, second, evidence = edge_ends(found, start, 0.15)
    assert (first, second, evidence) == (2, 3, 1.0)
    assert outline_evidence(found, 2, 1) == 0.0
    # A grasp that let go at 3 held the edge between corners: 3 is none.
    assert edge_ends(found, start, 0.15, avoid=np.array([0.22, 0.2]))[1] == 0
    assert edge_ends(found, start, 0.9) is None  # no detection an edge's length away
    missed = CornerDetections(pixels[:2] / 100.0, pixels[:2], scores[:2], cloth, 200.0)
    first, second, _ = edge_ends(missed.with_corner(start, [20.0, 79.0]), start, 0.15)
    assert (first, second) == (2, 0)


def test_a_grasp_at_a_corner_that_only_completes_the_rectangle_looks_for_cloth_farther():
    from clothlab.pipeline.towel_configs import FoldConfig
    from clothlab.pipeline.towel_folding import Folding
    from clothlab.pipeline.towel_scene import REGRASP_REACH

    cell = _flat_cell()
    corners = cell.positions[cell.sim.mesh.corner_indices[:2], :2]
    outward = np.array([[-1.0, -1.0], [1.0, -1.0]]) / np.sqrt(2.0)
    beside = corners + 0.06 * outward  # 6 cm off: beyond the 4 cm retry
    assert cell.grasp_pair(beside, 0.0) == [0, 0]
    folding = Folding(cell, None, FoldConfig(inferred_reach=0.08))
    # Only the grasp at the completed corner reaches farther.
    reaches = folding._reaches(beside, inferred=beside[1].copy())
    assert reaches == (REGRASP_REACH, 0.08)
    assert folding._reaches(beside, inferred=None) == (REGRASP_REACH, REGRASP_REACH)
    counts = cell.grasp_pair(beside, 0.0, reaches=(0.08, 0.08))
    assert min(counts) > 0
    held = [cell.positions[cell.held(g), :2].mean(axis=0) for g in (1, 0)]
    assert np.linalg.norm(np.array(held) - corners, axis=1).max() < 0.04


def test_the_corners_say_which_one_completes_a_rectangle_of_three(monkeypatch):
    from clothlab.pipeline import towel_folding
    from clothlab.pipeline.towel_folding import Folding
    from clothlab.pipeline.towel_views import CornerDetections

    rectangle = np.array([[-0.15, -0.25], [0.15, -0.25], [0.15, 0.25], [-0.15, 0.25]])
    three = CornerDetections(
        rectangle[:3], np.zeros((3, 2)), np.ones(3), np.zeros((8, 8), bool), 100.0
    )
    monkeypatch.setattr(towel_folding, "corner_detections", lambda *args: three)
    corners, inferred = Folding(None, None)._corners()
    assert inferred == pytest.approx(rectangle[3], abs=1e-9)
    assert sorted(map(tuple, np.round(corners, 9))) == sorted(map(tuple, rectangle))


def test_no_fold_arc_takes_a_gripper_below_its_lowest_grasp(monkeypatch):
    from clothlab.pipeline import towel_folding
    from clothlab.pipeline.towel_corners import halving_fold, order_corners
    from clothlab.pipeline.towel_folding import Folding

    cell = _flat_cell("napkin-40x40")
    corners = order_corners(cell.positions[cell.sim.mesh.corner_indices, :2])
    grasps, line = halving_fold(corners, corners[2] - corners[1])
    real_arc = towel_folding.fold_arc

    def dipping_arc(*args, **kwargs):  # as from a grasp 10 cm above the fold line
        path = real_arc(*args, **kwargs)
        path[-10:, 0, 2] -= 0.1
        return path

    followed = []
    real_follow = cell.follow

    def recording_follow(path, grippers):
        followed.append((np.array(path), cell.gripper_positions()[[1, 0], 2].copy()))
        return real_follow(path, grippers)

    monkeypatch.setattr(towel_folding, "fold_arc", dipping_arc)
    monkeypatch.setattr(cell, "follow", recording_follow)
    outcome = Folding(cell, None)._fold(grasps, line, layers=1)
    arc, grasp_heights = followed[0]
    assert arc[:, :, 2].min() >= grasp_heights.min() - 1e-12
    assert not cell.diverged and outcome.failure != "grip_lost"


def test_true_corners_are_the_corners_the_top_camera_sees():
    cell = _flat_cell()
    corners = cell.sim.mesh.corner_indices
    found = corner_detections(cell, TrueCorners(), max_corners=4)
    assert len(found) == 4 and np.all(found.scores == 1.0)
    expected = cell.positions[corners, :2]
    assert np.abs(found.points - expected).max() < 0.005
    # Folded in half, the far half 3 cm above: its corners cover the near half's.
    x = cell.positions.copy()
    far = x[:, 1] > 0
    x[far, 1] = -x[far, 1]
    x[far, 2] += 0.03
    cell.sim.reset(x[None])
    found = corner_detections(cell, TrueCorners(), max_corners=4)
    on_top = [c for c in corners if x[c, 2] > 0.02]
    assert len(found) == len(on_top) == 2
    for corner in on_top:  # a corner's pixel may see the table 3 cm below: 1 cm of parallax
        assert np.linalg.norm(found.points - x[corner, :2], axis=1).min() < 0.015
    assert len(corner_detections(cell, TrueCorners(), max_corners=1)) == 1


def test_outline_corners_add_the_corners_a_detector_missed_and_no_others():
    cell = _flat_cell()
    corners = cell.positions[cell.sim.mesh.corner_indices, :2]
    found = corner_detections(cell, TrueCorners(), max_corners=4)
    # The detector found one corner only: the outline gives the other three, at score 0.25.
    one = CornerDetections(
        found.points[:1], found.pixels[:1], found.scores[:1], found.cloth, found.pixels_per_metre
    )
    more = with_outline_corners(one, cell, 120.0, 0.02, 0.25)
    assert len(more) == 4
    assert more.scores.tolist() == [1.0, 0.25, 0.25, 0.25]
    for corner in corners:
        assert np.linalg.norm(more.points - corner, axis=1).min() < 0.015
    # With all four found, the outline adds nothing; with right angles excluded, neither.
    assert len(with_outline_corners(found, cell, 120.0, 0.02, 0.25)) == 4
    assert len(with_outline_corners(one, cell, 60.0, 0.02, 0.25)) == 1


def _towel_mask() -> tuple[np.ndarray, np.ndarray]:
    """A 40 x 60 px towel's mask (200 px/m) and its corners' pixels (u, v), counter-clockwise."""
    cloth = np.zeros((100, 100), dtype=bool)
    cloth[20:80, 30:70] = True
    return cloth, np.array([[30.0, 20.0], [69.0, 20.0], [69.0, 79.0], [30.0, 79.0]])


def test_four_detections_along_one_edge_are_a_sliver_not_the_towel():
    from clothlab.pipeline.towel_corners import outlined_quadrilateral, quadrilateral_fill

    cloth, corners = _towel_mask()
    assert quadrilateral_fill(cloth, corners) == pytest.approx(1.0, abs=0.05)
    along = np.array([[45.0, 77.0], [55.0, 77.0]])  # two more on the bottom edge
    sliver = np.array([corners[3], along[0], along[1], corners[2]])
    assert quadrilateral_fill(cloth, sliver) < 0.1
    pixels = np.vstack([corners, along])
    scores = np.array([0.3, 0.3, 0.9, 0.9, 0.9, 0.9])  # the sliver's detections score higher
    found = CornerDetections(pixels / 100.0, pixels, scores, cloth, 200.0)
    assert sorted(outlined_quadrilateral(found).tolist()) == [0, 1, 2, 3]


def test_a_crease_detected_where_a_corner_is_folded_under_gives_way_to_the_completed_one():
    from clothlab.pipeline.towel_corners import framed_rectangle

    cloth, corners = _towel_mask()
    crease = np.array([[50.0, 60.0]])  # inside the towel, not its bottom-right corner
    pixels = np.vstack([corners[[0, 1, 3]], crease])
    found = CornerDetections(pixels / 200.0, pixels, np.ones(4), cloth, 200.0)
    framed, inferred = framed_rectangle(found)
    assert inferred == pytest.approx(corners[2] / 200.0, abs=1e-9)
    assert sorted(map(tuple, np.round(framed * 200.0, 6))) == sorted(map(tuple, corners))
    # Weighted down to nothing, a rectangle of three never wins over four detections.
    framed, inferred = framed_rectangle(found, inferred_weight=0.0)
    assert inferred is None and sorted(map(tuple, np.round(framed * 200.0, 6))) == sorted(
        map(tuple, pixels)
    )


def test_an_aligned_towel_with_a_corner_folded_under_is_lifted_once_by_its_other_edge(
    monkeypatch,
):
    from types import SimpleNamespace

    from clothlab.pipeline import towel_folding
    from clothlab.pipeline.towel_corners import order_corners
    from clothlab.pipeline.towel_folding import Folding

    rectangle = order_corners(
        np.array([[-0.15, -0.25], [0.15, -0.25], [0.15, 0.25], [-0.15, 0.25]])
    )
    monkeypatch.setattr(towel_folding, "lay_down", lambda *args, **kwargs: (0.3, 0.5))
    monkeypatch.setattr(towel_folding, "release_both", lambda cell: [[], []])
    grasped = []

    def grasp_pair(points, inset, reaches):
        grasped.append(np.array(points))
        return [5, 5]

    cell = SimpleNamespace(
        grasp_pair=grasp_pair, coverage=lambda: 1.0, hang_height=0.73, diverged=False
    )
    folding = Folding(cell, None, max_alignments=3)
    folding._corners = lambda: (rectangle, rectangle[1].copy())  # corner 1 only inferred
    first = folding.align()
    assert first.ok and not first.done and first.detail["relaid_for"] == "a corner folded under"
    # Lifted by the short edge without the inferred corner.
    assert sorted(map(tuple, grasped[0])) == sorted(map(tuple, rectangle[2:]))
    second = folding.align()  # still inferred: folded as it lies, not lifted again
    assert second.ok and second.done and len(grasped) == 1
    # Not on the last attempt, which must leave the towel aligned.
    last = Folding(cell, None, max_alignments=1)
    last._corners = folding._corners
    assert last.align().done


def test_an_aligned_towel_that_still_lies_folded_is_not_folded_but_fails(monkeypatch):
    from types import SimpleNamespace

    from clothlab.pipeline.towel_configs import FoldConfig
    from clothlab.pipeline.towel_corners import order_corners
    from clothlab.pipeline.towel_folding import Folding

    rectangle = order_corners(
        np.array([[-0.15, -0.25], [0.15, -0.25], [0.15, 0.25], [-0.15, 0.25]])
    )
    for coverage, ok in ((0.79, False), (0.81, True)):
        cell = SimpleNamespace(coverage=lambda coverage=coverage: coverage)
        folding = Folding(cell, None, FoldConfig(min_unfolded=0.8))
        folding._corners = lambda: (rectangle, None)  # aligned and centred
        outcome = folding.align()
        assert outcome.ok is ok and outcome.coverage == coverage
        if not ok:
            assert outcome.failure == "other" and "lies folded" in outcome.detail["reason"]
            assert folding.corners is None, "nothing is planned on a folded towel"
    with pytest.raises(ValueError, match="min_unfolded"):
        FoldConfig(min_unfolded=1.5)


def test_a_lift_for_a_misaligned_towel_does_not_use_up_opening_a_folded_corner(monkeypatch):

    from clothlab.pipeline.towel_corners import order_corners
    from clothlab.pipeline.towel_folding import Folding

    rectangle = order_corners(
        np.array([[-0.15, -0.25], [0.15, -0.25], [0.15, 0.25], [-0.15, 0.25]])
    )
    cell = _lifting_cell(monkeypatch, coverage=1.0)
    folding = Folding(cell, None, max_alignments=3)
    seen = iter([rectangle + [0.0, 0.3], rectangle, rectangle])  # off centre, then centred
    folding._corners = lambda: (corners := next(seen), corners[1].copy())
    reasons = [folding.align().detail.get("relaid_for") for _ in range(3)]
    assert reasons == ["misaligned", "a corner folded under", None]


def test_an_aligned_towel_that_covers_less_than_it_showed_hanging_is_lifted_again(
    monkeypatch,
):

    from clothlab.pipeline.towel_corners import order_corners
    from clothlab.pipeline.towel_folding import Folding

    rectangle = order_corners(
        np.array([[-0.15, -0.25], [0.15, -0.25], [0.15, 0.25], [-0.15, 0.25]])
    )
    cell = _lifting_cell(monkeypatch, coverage=0.9)
    for seen, relaid in ((0.10, True), (0.14, False)):  # hung open: 0.15 m^2
        folding = Folding(cell, None, max_alignments=2)
        folding.hung_area = 0.15

        def corners(folding=folding, seen=seen):
            folding._seen_area = seen
            return rectangle, None

        folding._corners = corners
        first = folding.align()
        assert first.ok and first.done is not relaid
        assert first.detail["seen_over_hung"] == pytest.approx(seen / 0.15)
        if relaid:
            assert first.detail["relaid_for"] == "folded"
            last = folding.align()  # the last attempt folds the towel as it lies
            assert last.ok and last.done


def test_a_towel_still_folded_after_a_lift_is_lifted_by_its_other_short_edge(monkeypatch):
    from types import SimpleNamespace

    from clothlab.pipeline import towel_folding
    from clothlab.pipeline.towel_corners import order_corners
    from clothlab.pipeline.towel_folding import Folding

    rectangle = order_corners(
        np.array([[-0.15, -0.25], [0.15, -0.25], [0.15, 0.25], [-0.15, 0.25]])
    )
    grasped = []

    def grasp_pair(points, inset, reaches):
        grasped.append(np.array(points))
        return [5, 5]

    positions = np.zeros((1, 3))

    def release_both(cell):  # they let go of particle 0, where the lifted edge now lies
        positions[0, :2] = grasped[-1].mean(axis=0)
        return [np.array([0]), np.array([0])]

    monkeypatch.setattr(towel_folding, "lay_down", lambda *args, **kwargs: (0.4, 0.5))
    monkeypatch.setattr(towel_folding, "release_both", release_both)
    cell = SimpleNamespace(
        grasp_pair=grasp_pair,
        coverage=lambda: 0.9,
        hang_height=0.73,
        diverged=False,
        positions=positions,
    )
    folding = Folding(cell, None, max_alignments=4)
    folding.hung_area = 0.15

    def corners():
        folding._seen_area = 0.1  # it lies folded: less than it showed hanging
        return rectangle, None

    folding._corners = corners
    lifted = []
    for _ in range(3):
        outcome = folding.align()
        assert outcome.ok and not outcome.done and outcome.detail["relaid_for"] == "folded"
        lifted.append(grasped[-1].mean(axis=0))
    assert folding.hung_area == pytest.approx(0.15), "compared with the towel hung by an edge"
    assert np.linalg.norm(lifted[1] - lifted[0]) > 0.4, "the other short edge"
    np.testing.assert_allclose(lifted[2], lifted[0])


def test_a_simulation_that_diverges_in_an_alignment_lift_ends_the_trial(monkeypatch):
    from types import SimpleNamespace

    from clothlab.pipeline.towel_corners import order_corners
    from clothlab.pipeline.towel_folding import Folding

    rectangle = order_corners(np.array([[-0.15, 0.05], [0.15, 0.05], [0.15, 0.55], [-0.15, 0.55]]))
    cell = _lifting_cell(
        monkeypatch,
        coverage=0.9,
        diverged=True,
        sim=SimpleNamespace(divergence_reasons=["an edge exceeded max strain"]),
    )
    folding = Folding(cell, None, max_alignments=3)
    folding._corners = lambda: (rectangle, None)  # off centre: lifted again
    outcome = folding.align()
    assert not outcome.ok and outcome.failure == "other"
    assert outcome.detail["reason"].startswith("simulation diverged")


def test_the_swing_moves_both_grasps_across_the_line_between_them_and_back():
    from types import SimpleNamespace

    from clothlab.pipeline.towel_configs import FoldConfig, UnfoldConfig
    from clothlab.pipeline.towel_motions import SWING_CYCLES, swing

    grips = np.array([[[0.2, 0.1, 0.6], [-0.2, 0.1, 0.6]]])  # grippers 0 and 1
    moves = []
    cell = SimpleNamespace(
        sim=SimpleNamespace(gripper_positions=grips),
        move=lambda grippers, targets, seconds: moves.append((grippers, targets.copy())),
        settle=lambda seconds: None,
    )
    swing(cell, 0.0)
    assert moves == []
    swing(cell, 0.1)
    assert len(moves) == 3 * SWING_CYCLES and all(g == [1, 0] for g, _ in moves)
    offsets = np.array([targets - grips[0, [1, 0]] for _, targets in moves])
    assert np.allclose(offsets[:, 0], offsets[:, 1]), "both grasps move together"
    assert np.allclose(np.abs(offsets[:3, 0, 1]), [0.1, 0.1, 0.0]), "across the x line, by 0.1"
    assert np.allclose(offsets[..., [0, 2]], 0.0) and np.allclose(offsets[-1], 0.0)
    with pytest.raises(ValueError, match="swing"):
        FoldConfig(swing=-0.1)
    with pytest.raises(ValueError, match="swing"):
        UnfoldConfig(swing=float("nan"))


class _FixedDetector:
    """Reports the top-camera pixels of given table points, each with score 1."""

    def __init__(self, pixels: np.ndarray):
        self.pixels = pixels

    def detect(self, rgb, threshold, max_corners, mask=None):
        return np.column_stack([self.pixels, np.ones(len(self.pixels))])


@pytest.mark.parametrize("stop_on_judged", [True, False])
def test_a_detection_that_is_no_corner_ends_the_trial_or_is_grasped_as_seen(stop_on_judged):
    from clothlab.pipeline.towel_configs import UnfoldConfig
    from clothlab.pipeline.unfold_ir import Unfolding

    cell = _flat_cell()
    corner = cell.positions[cell.sim.mesh.corner_indices[0]]
    centre = cell.positions.mean(axis=0)
    pixels = cell.renderer("top").camera.project(np.stack([corner, centre]))[0]
    config = UnfoldConfig(outline_angle=0.0, stop_on_judged=stop_on_judged)
    unfolding = Unfolding(cell, _FixedDetector(pixels), config)
    unfolding.laid_ends = np.stack([corner, centre])
    unfolding.trace_status = "corner"
    outcome = unfolding.detect_edge()
    assert outcome.detail["reason"] == "a chosen detection is no corner"
    if stop_on_judged:
        assert not outcome.ok and outcome.failure == "keypoint_miss" and outcome.judged is None
    else:  # the robot cannot tell: it goes on to grasp the two points it chose
        assert outcome.ok and outcome.judged == "keypoint_miss"
        np.testing.assert_allclose(unfolding.edge_corners[1], centre[:2], atol=0.02)
