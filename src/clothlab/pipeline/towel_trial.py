"""One simulated run of seed 003's pipeline, crumpled towel to towel folded twice (seed
``003_6657a2c65b0f0622.txt``): the state machine of :mod:`clothlab.pipeline.towel` driving
the stages of :mod:`clothlab.pipeline.unfold_ir` and :mod:`clothlab.pipeline.towel_folding`.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from clothlab.cloth.towels import TOWELS, Towel
from clothlab.perception.keypoints import KeypointDetector
from clothlab.pipeline.towel import Trial, run_pipeline
from clothlab.pipeline.towel_folding import FoldConfig, Folding
from clothlab.pipeline.towel_motions import release_both
from clothlab.pipeline.towel_scene import HANG_HEIGHT, TowelCell
from clothlab.pipeline.towel_views import TrueCorners
from clothlab.pipeline.unfold_ir import UnfoldConfig, Unfolding

#: Vertex spacing of the pipeline's towel meshes [m]: finer than the tactile pads would be
#: best, but the engine's hanging strain grows with resolution (a 50 cm towel hanging from
#: a corner: 1.0 % at 3.5 cm, 1.6 % at 2.5 cm, 6.1 % at 1.5 cm), so 2.5 cm, with the pinch
#: region reaching half a spacing beyond the pads.
PIPELINE_SPACING = 0.025


def crumpled_starts(towel: Towel, count: int, seed: int) -> np.ndarray:
    """``count`` crumpled states of a towel on the table [m], shape (count, P, 3); start
    ``i`` depends only on ``(seed, i)``."""
    from clothlab.scenes import generate_starts

    return generate_starts(towel.spec(PIPELINE_SPACING), "crumpled", count, seed=seed).positions


def trial_towels(trials: int) -> list[tuple[Towel, int]]:
    """The towel of each trial and its start index: the 12 towels in turn (5 trials each for
    the seed's 60)."""
    return [(TOWELS[i % len(TOWELS)], i // len(TOWELS)) for i in range(trials)]


def trial_starts(trials: int, seed: int) -> list[tuple[Towel, int, np.ndarray]]:
    """Each trial's towel, start index and crumpled start [m], shape (P, 3), from the start
    set with ``seed`` (:func:`trial_towels`, :func:`crumpled_starts`)."""
    plan = trial_towels(trials)
    starts: dict[str, np.ndarray] = {}
    for towel, _ in plan:
        if towel.name not in starts:
            count = sum(t.name == towel.name for t, _ in plan)
            starts[towel.name] = crumpled_starts(towel, count, seed)
    return [(towel, index, starts[towel.name][index]) for towel, index in plan]


def run_trial(
    towel: Towel,
    positions: np.ndarray,
    detector: KeypointDetector,
    *,
    edge_detector: KeypointDetector | TrueCorners | None = None,
    unfold: UnfoldConfig | None = None,
    fold: FoldConfig | None = None,
    max_alignments: int = 4,
    on_stage: Callable[[str], None] | None = None,
    on_frame: Callable[[TowelCell], None] | None = None,
    hang_height: float = HANG_HEIGHT,
    fold_arms: bool = False,
) -> tuple[Trial, TowelCell]:
    """Runs the pipeline once on a towel lying at ``positions`` [m], shape (P, 3).

    Args:
        towel: The towel.
        positions: Its crumpled state on the :data:`PIPELINE_SPACING` mesh.
        detector: The corner keypoint detector.
        edge_detector: Finds the corners of the edge the unfolding exposed (stage
            ``detect_edge``) instead of ``detector``: :class:`TrueCorners` for an ablation
            with perfect ones. Alignment and folding use ``detector`` (the corners of a
            folded stack are not the towel's corners, which is all ``TrueCorners`` knows).
        unfold: Unfolding settings.
        fold: Alignment and folding settings.
        max_alignments: Most alignment attempts.
        on_stage: Called with each stage's name as it starts (a video's caption).
        on_frame: Called with the cell after every simulated frame (recording).
        hang_height: Height at which a gripper holds the towel up [m]
            (:data:`~clothlab.pipeline.towel_scene.HANG_HEIGHT`; the seed's arms reach
            about 1.0 m above the table's centre, ``benchmarks/towel_reach.py``).
        fold_arms: Hand the aligned towel to the robot layer's two arms for the folds
            (stages ``fold_1`` to ``fold_2``; :class:`~clothlab.pipeline.towel_arms.ArmTowelCell`):
            the stages on the table, which the arms reach. What they could not do is
            logged in ``trial.extra["arms"]``.

    Returns:
        ``(trial, cell)``: the logged trial (its stages' outcomes, coverage, timing in
        ``trial.extra``) and the cell in its final state (the arms' cell once the folds
        began on them).
    """
    cell = TowelCell.create(towel, positions, PIPELINE_SPACING, hang_height)
    if on_frame is not None:
        cell.on_frame = lambda: on_frame(cell)
    unfolding = Unfolding(cell, detector if edge_detector is None else edge_detector, unfold)
    folding = Folding(cell, detector, fold, max_alignments)
    stages = {
        name: getattr(unfolding, name)
        for name in (
            "grasp_highest",
            "grasp_lowest",
            "trace",
            "lay_down_traced",
            "detect_edge",
            "grasp_edge",
            "lift_unfold",
        )
    }
    stages.update(
        {name: getattr(folding, name) for name in ("align", "fold_1", "reposition", "fold_2")}
    )
    lift = stages["lift_unfold"]

    def lift_unfold():  # alignment compares what it sees with the towel's size as lifted
        outcome = lift()
        folding.hung_area = unfolding.hung_area
        return outcome

    stages["lift_unfold"] = lift_unfold
    cells = [cell]
    if fold_arms:
        stages["fold_1"] = _on_arms(stages["fold_1"], folding, cells, on_frame)
    if on_stage is not None:
        stages = {name: _announced(name, step, on_stage) for name, step in stages.items()}
    corners = cell.sim.mesh.corner_indices
    visible = int(cell.visible_corners(corners).sum())
    began = time.perf_counter()
    trial = run_pipeline(stages, cell.coverage(), max_alignments)
    trial.extra = {
        "towel": towel.name,
        "visible_corners_initially": visible,
        "frames": cells[-1].frames,
        "seconds": time.perf_counter() - began,
    }
    if fold_arms:
        stats = getattr(cells[-1], "stats", None)
        trial.extra["arms"] = None if stats is None else stats.to_json()
    return trial, cells[-1]


def _on_arms(fold_1, folding: Folding, cells: list, on_frame):
    """``fold_1`` after the towel is handed, as it lies, to the arms' cell (appended to
    ``cells``), on which the later stages run too."""

    def run():
        from clothlab.pipeline.towel_arms import ArmTowelCell

        if isinstance(cells[-1], ArmTowelCell):
            return fold_1()
        arms = ArmTowelCell.from_cell(cells[-1])
        if on_frame is not None:
            arms.on_frame = lambda: on_frame(arms)
        folding.cell = arms
        cells.append(arms)
        return fold_1()

    return run


def _announced(name: str, step, on_stage):
    def run():
        on_stage(name)
        return step()

    return run


#: The unfolding stages a laid-down state (:func:`traced_lay_down`) goes through.
LAY_DOWN_STAGES = ("grasp_highest", "grasp_lowest", "trace", "lay_down_traced")


def traced_lay_down(towel: Towel, seed: int, index: int) -> np.ndarray:
    """Crumpled start ``index`` of set ``seed`` taken through the unfolding up to the lay-down
    after tracing (:data:`LAY_DOWN_STAGES`), as the towel lies then [m], shape (P, 3), on the
    :data:`PIPELINE_SPACING` mesh: the states the pipeline's corner detection looks at.

    A stage that fails ends the run there, and a towel still held is let go onto the table.
    Depends only on ``(towel, seed, index)``.
    """
    from clothlab.scenes import generate_starts

    start = generate_starts(
        towel.spec(PIPELINE_SPACING), "crumpled", indices=[index], seed=seed
    ).positions[0]
    cell = TowelCell.create(towel, start, PIPELINE_SPACING)
    unfolding = Unfolding(cell, detector=None)  # no stage before detect_edge detects corners
    for stage in LAY_DOWN_STAGES:
        if not getattr(unfolding, stage)().ok:
            if len(cell.held(0)) or len(cell.held(1)):
                release_both(cell)
            break
    return cell.positions.copy()
