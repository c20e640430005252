"""Seed 003's towel pipeline on the simulator: the pretrace's geometry, tracing a hanging
towel's edge with the tactile fingertips, the fold planning, one whole trial, and the
benchmark's command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from clothlab.cloth.towels import towel
from clothlab.perception.keypoints import KeypointDetector
from clothlab.pipeline.towel_corners import halving_fold, order_corners
from clothlab.pipeline.towel_scene import TowelCell
from clothlab.pipeline.towel_trial import PIPELINE_SPACING, crumpled_starts, run_trial
from clothlab.pipeline.towel_views import plane_normal, silhouette_edge
from clothlab.pipeline.unfold_ir import UnfoldConfig, Unfolding


def test_the_pretrace_finds_the_edge_of_a_hanging_sheet():
    # A sheet in the plane y = 0.1, its right edge at x = 0.2, held at its top right corner.
    xs, zs = np.meshgrid(np.linspace(-0.2, 0.2, 41), np.linspace(0.4, 1.0, 61))
    points = np.column_stack([xs.ravel(), np.full(xs.size, 0.1), zs.ravel()])
    hold = np.array([0.2, 0.1, 1.0])
    assert abs(plane_normal(points) @ [0.0, 1.0, 0.0]) == pytest.approx(1.0)
    point, rotation = silhouette_edge(points, hold, 0.07, np.array([1.0, 0.0, 0.0]))
    assert point == pytest.approx([0.2, 0.1, 0.93], abs=0.011)
    u, v, n = rotation.T
    assert u == pytest.approx([0.0, 0.0, -1.0], abs=1e-6), "down along the edge"
    assert v == pytest.approx([1.0, 0.0, 0.0], abs=1e-6), "out of the cloth"
    assert np.allclose(rotation.T @ rotation, np.eye(3)) and np.linalg.det(rotation) > 0
    assert abs(n[1]) == pytest.approx(1.0)
    assert silhouette_edge(points[:5], hold, 0.07, np.array([1.0, 0.0, 0.0])) is None


def test_the_pads_frame_follows_the_cloth_at_the_edge_not_the_whole_sheet():
    # A sheet in the plane y = 0.1 whose last 8 cm turn by 60 degrees about a vertical line
    # at x = 0.1 (a hanging towel is far from flat): the pads must close across that flap.
    zs = np.linspace(0.8, 1.0, 41)
    flat = [(x, 0.1, z) for x in np.linspace(-0.4, 0.1, 101) for z in zs]
    turn = np.radians(60.0)
    flap = [
        (0.1 + s * np.cos(turn), 0.1 + s * np.sin(turn), z)
        for s in np.linspace(0.005, 0.08, 16)
        for z in zs
    ]
    points = np.array(flat + flap)
    hold = np.array([0.08, 0.1, 1.0])
    point, rotation = silhouette_edge(points, hold, 0.07, np.array([1.0, 0.0, 0.0]))
    tip = [0.1 + 0.08 * np.cos(turn), 0.1 + 0.08 * np.sin(turn)]
    assert point[:2] == pytest.approx(tip, abs=0.006)
    u, v, n = rotation.T
    assert u == pytest.approx([0.0, 0.0, -1.0], abs=1e-6)
    assert v == pytest.approx([np.cos(turn), np.sin(turn), 0.0], abs=0.02), "out of the flap"
    assert abs(n @ [-np.sin(turn), np.cos(turn), 0.0]) == pytest.approx(1.0, abs=1e-3)
    # The plane of all the cloth is the sheet's: its frame would close across the flap.
    assert abs(plane_normal(points) @ [0.0, 1.0, 0.0]) > 0.95


def test_tracing_and_its_lay_down_never_read_the_towels_true_size():
    # A robot does not know which towel it holds: every height, span and trace limit must
    # come from what the cameras, the fingertips and its own kinematics measure.
    class UnknownTowel:
        def __getattr__(self, name):
            raise AssertionError(f"a stage read the towel's {name}")

    item = towel("kitchen-towel-50x70")
    cell = TowelCell.create(item, crumpled_starts(item, 1, 0)[0], PIPELINE_SPACING)
    cell.towel = UnknownTowel()
    unfolding = Unfolding(cell, None)
    stages = (unfolding.grasp_highest, unfolding.grasp_lowest, unfolding.trace)
    assert all(stage().ok for stage in stages)
    assert unfolding.lay_down_traced().coverage > 0


def test_the_fingertips_count_the_layers_in_the_dark_cluster():
    from clothlab.perception.tactile import adaptive_threshold
    from clothlab.pipeline.unfold_ir import layers_under

    t = 0.35
    for layers in (1, 2, 3):
        reading = np.r_[np.full(16, 255.0), np.full(16, 255.0 * t**layers)]
        reading[16] = 255.0 * t ** (layers + 1)  # one cell behind a further layer
        level = adaptive_threshold(reading).level
        assert layers_under(reading, level, t) == layers
    covered = np.full(32, 255.0 * t)  # cloth over every cell: no edge, one layer
    assert layers_under(covered, adaptive_threshold(covered).level, t) == 1
    assert layers_under(np.full(32, 255.0), 128.0, t) == 0


def _hung_by_a_corner(config=None) -> tuple[TowelCell, Unfolding]:
    """A kitchen towel hanging flat from one corner, held by gripper 1, and its unfolding."""
    item = towel("kitchen-towel-50x70")
    cell = TowelCell.create(item, np.zeros((1, 3)).repeat(_particles(item), 0), PIPELINE_SPACING)
    rest = cell.sim.mesh.rest_positions
    corners = cell.sim.mesh.corner_indices
    offset = rest - rest[corners[0]]
    diagonal = (rest[corners[2]] - rest[corners[0]]) / np.linalg.norm(
        rest[corners[2]] - rest[corners[0]]
    )
    down = offset @ diagonal
    side = offset @ np.array([-diagonal[1], diagonal[0]])
    hanging = np.column_stack([side - 0.1, 0.003 * np.sin(9 * down), cell.hang_height - down])
    cell.sim.reset(hanging[None])
    cell.teleport(1, hanging[corners[0]])
    assert cell.sim.close_grippers([1])[0, 1] > 0
    cell.settle(3.0)
    return cell, Unfolding(cell, KeypointDetector.load(), config)


def test_tracing_a_hanging_towel_stops_at_the_next_corner():
    # A kitchen towel hangs from one corner; the fingertips close on the edge 7 cm below
    # it (found in the side camera's point cloud) and slide down it to the next corner.
    cell, unfolding = _hung_by_a_corner()
    outcome = unfolding.trace()
    corners = cell.sim.mesh.corner_indices
    assert outcome.ok and outcome.detail["trace_status"] == "corner"
    assert outcome.detail["travelled"] > 0.2
    pads = cell.sim.gripper_positions[0, 0]
    nearest = np.linalg.norm(cell.positions[corners[1:]] - pads, axis=1).min()
    assert nearest < 0.03, "the trace ends with the next corner between the fingertips"
    assert cell.sim.grasped_counts[0, 0] > 0 and not cell.diverged


def test_the_traced_edge_is_laid_down_taut_unless_asked_not_to():
    # Traced to the next corner, then the grasps brought to 60 % of the way apart, as on a
    # crumpled towel whose edge hangs folded between them: pulled taut before the lay-down
    # the edge lands as long as it is; laid down as it hangs, it lands shorter.
    laid = {}
    for stretch in (True, False):
        cell, unfolding = _hung_by_a_corner(UnfoldConfig(stretch_traced=stretch))
        assert unfolding.trace().ok
        grips = cell.sim.gripper_positions[0]
        closer = grips.copy()
        closer[0] = grips[1] + 0.6 * (grips[0] - grips[1])
        cell.move([0, 1], closer[:2], 1.0)
        assert unfolding.lay_down_traced().ok, "the traced edge lies exposed"
        laid[stretch] = float(np.linalg.norm(np.diff(unfolding.laid_ends[:, :2], axis=0)))
        assert not cell.diverged
    rest = cell.sim.mesh.rest_positions
    corners = cell.sim.mesh.corner_indices
    edge = min(np.linalg.norm(rest[corners[1:]] - rest[corners[0]], axis=1))
    assert laid[True] > 0.85 * edge, (laid, edge)
    assert laid[True] > laid[False] + 0.03, laid


def _particles(item) -> int:
    from clothlab.cloth import build_mesh

    return build_mesh(item.spec(PIPELINE_SPACING)).num_particles


def test_fold_planning_halves_the_towel_along_the_asked_axis():
    corners = np.array([[0.3, 0.5], [-0.3, 0.5], [-0.3, -0.5], [0.3, -0.5]])
    ordered = order_corners(corners[[2, 0, 3, 1]])
    assert np.linalg.norm(ordered[1] - ordered[0]) == pytest.approx(0.6), "short edge first"
    grasps, (a, b) = halving_fold(ordered, np.array([0.0, 1.0]))
    assert sorted(grasps[:, 1]) == [0.5, 0.5], "the far short edge is carried"
    assert a[1] == pytest.approx(0.0) and b[1] == pytest.approx(0.0), "over the middle"
    with pytest.raises(ValueError, match="four corners"):
        order_corners(corners[:3])


def test_one_trial_is_logged_and_repeats_exactly():
    item = towel("washcloth-30x30")
    start = crumpled_starts(item, 1, seed=0)[0]
    detector = KeypointDetector.load()
    seen = []
    first, cell = run_trial(item, start, detector, on_stage=seen.append)
    again, _ = run_trial(item, start, detector)
    log = first.to_json()
    ran = log["states"]
    if log["outcomes"][-1].get("reason", "").startswith("still misaligned"):
        ran = ran[:-1]  # the machine's verdict after the last alignment, not a stage it ran
    assert ran == seen and ran[0] == "grasp_highest"
    assert _without_timing(log) == _without_timing(again.to_json()), "same start, same trial"
    assert json.loads(json.dumps(log))["towel"] == item.name and log["frames"] > 0
    assert 0.0 < log["coverage"]["initial"] <= 1.0
    assert log["success"] or log["failure"] is not None


def _without_timing(log: dict) -> dict:
    return {k: v for k, v in log.items() if k != "seconds"}


def test_the_benchmark_writes_the_seeds_tables_as_json(tmp_path):
    from clothlab.cli import main

    out = tmp_path / "towel.json"
    main(["bench", "towel-pipeline", "--trials", "2", "--json", str(out), "--no-progress"])
    results = json.loads(out.read_text())
    assert results["end_to_end_success"][1] == 2 and len(results["trials"]) == 2
    assert results["end_to_end_flawless"] == results["end_to_end_success"], "judged stops"
    low, high = results["end_to_end_ci95"]
    share = results["end_to_end_success"][0] / 2
    assert 0.0 <= low <= share <= high <= 1.0
    assert results["substeps"]["tracing_can_start"][1] == 2
    assert set(results["coverage"]) == {
        "initial",
        "tracing_result",
        "lift_result",
        "first_fold",
        "second_fold",
    }
    assert results["coverage"]["initial"]["trials"] == 2
    assert sum(results["failures"].values()) + results["end_to_end_success"][0] == 2
    assert [t["towel"] for t in results["trials"]] == ["washcloth-30x30", "napkin-40x40"]
    by_corners = results["by_visible_corners"].values()
    assert sum(row["trials"] for row in by_corners) == 2
    exposed = results["substeps"]["edge_visible_after_tracing"][0]
    assert sum(row["edge_exposed"] for row in by_corners) == exposed
    assert sum(row["end_to_end"] for row in by_corners) == results["end_to_end_success"][0]


def test_the_pipeline_demo_films_the_whole_run(tmp_path, capsys):
    import imageio.v3 as iio

    from clothlab.cli import main

    main(["demo", "--stage", "pipeline", "--out", str(tmp_path), "--no-progress"])
    printed = capsys.readouterr().out
    metrics = json.loads((tmp_path / "metrics.json").read_text())["pipeline"]
    assert metrics["success"], "the demo's default trial folds the towel twice"
    assert metrics["states"][-1] == "fold_2" and "folded twice" in printed
    video = iio.imread(tmp_path / "pipeline.gif")
    assert video.ndim == 4 and len(video) > 100


def test_with_true_corners_the_exposed_edge_ends_at_a_corner(tmp_path):
    from clothlab.cli import main

    out = tmp_path / "towel_true.json"
    argv = ["bench", "towel-pipeline", "--trials", "2", "--edge-detector", "true-corners"]
    main([*argv, "--json", str(out), "--no-progress"])
    results = json.loads(out.read_text())
    assert results["config"]["edge_detector"] == "true-corners"
    chosen = [
        o["corners"]
        for t in results["trials"]
        for o in t["outcomes"]
        if o["stage"] == "detect_edge" and "corners" in o
    ]
    assert chosen, "a trial reached the exposed edge's corners"
    # The second corner is always one the oracle saw: a towel corner (the network's second
    # detection on the napkin of trial 1 lies 4 cm or more from every corner).
    assert all(second >= 0 for _, second in chosen)


def test_the_hang_height_is_the_cells_and_checked():
    from clothlab.bench.towel_pipeline import DEFAULT_HANG_HEIGHT
    from clothlab.cloth.towels import TOWELS
    from clothlab.pipeline.towel_scene import HANG_HEIGHT, TowelCell
    from clothlab.pipeline.towel_trial import PIPELINE_SPACING, crumpled_starts

    assert DEFAULT_HANG_HEIGHT == HANG_HEIGHT
    towel = TOWELS[0]
    start = crumpled_starts(towel, 1, 0)[0]
    assert TowelCell.create(towel, start, PIPELINE_SPACING, 1.0).hang_height == 1.0
    with pytest.raises(ValueError, match="hang_height"):
        TowelCell.create(towel, start, PIPELINE_SPACING, 0.2)
