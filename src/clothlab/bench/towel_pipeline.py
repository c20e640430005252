"""``clothlab bench towel-pipeline``: seed 003's crumpled-to-folded towel pipeline in
simulation, scored the seed's way (seed ``003_6657a2c65b0f0622.txt``, Tables 1-2).

Trial ``i`` takes towel ``i mod 12`` of :data:`clothlab.cloth.towels.TOWELS` from crumpled
start ``i div 12`` of the set with seed ``--seed`` (60 trials: 5 per towel, as the seed).
Each trial runs the state machine once (:func:`clothlab.pipeline.towel_trial.run_trial`).
Reported: ``end_to_end_success`` (and ``end_to_end_ci95``, its share's 95 % bootstrap
interval over the trials: one set of 60 pins the rate down to about +-12 points),
``end_to_end_flawless`` (every stage judged right on the way: the same count unless
``--carry-on`` lets the robot go on past the verdicts judged from the simulator's state),
``substeps`` (Table 1: each row counts the trials that got through the row before it),
``coverage`` (Table 2: mean coverage at each row over the trials that reached it, with their
number), ``failures`` (failed trials by their first failure mode), the fold quality per towel
(rectangularity and corner spread after the second fold), the outcomes by the corners
visible at the start (``by_visible_corners``) and every trial's log.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from clothlab.bench import Suite, git_revision
from clothlab.checks import CommandConfig, require_flag, require_writable
from clothlab.serialization import jsonable, machine

#: The seed's Table 1 [successes, trials counted] and Table 2 [mean coverage, trials].
SEED_SUBSTEPS = {
    "edge_tracing_and_unfolding": [23, 60],
    "tracing_can_start": [58, 60],
    "edge_visible_after_tracing": [27, 58],
    "corner_keypoints_detected": [25, 27],
    "edge_grasped_for_lift": [23, 25],
    "alignment": [18, 23],
    "folding": [17, 18],
    "end_to_end_success": [17, 60],
}
SEED_COVERAGE = {
    "initial": [0.28, 60],
    "tracing_result": [0.62, 53],
    "lift_result": [0.97, 23],
    "first_fold": [0.51, 18],
    "second_fold": [0.27, 17],
}
#: How ``--edge-detector`` may find the corners of the edge the unfolding exposed.
EDGE_DETECTORS = ("net", "true-corners")
SEED_FAILURES = {"grip_lost": 9, "failed_release": 6, "edge_not_exposed": 16}
#: Default of ``--hang-height`` [m]: :data:`clothlab.pipeline.towel_scene.HANG_HEIGHT`
#: (not imported here, which would load the simulator to parse a command line).
DEFAULT_HANG_HEIGHT = 1.4


@dataclass
class TowelPipelineBench(CommandConfig):
    """Seed 003's towel pipeline, crumpled to folded twice, on the 12 towels (Tables 1-2)."""

    trials: int = 60
    """Trials; trial i takes towel i mod 12 (60: five per towel, as the seed)."""
    seed: int = 0
    """Seed of the crumpled starts."""
    edge_detector: str = "net"
    """How the unfolding finds the corners of the edge it exposed (stage detect_edge): `net`,
    the keypoint network; `true-corners`, an ablation: the towel corners the top camera sees,
    read from the simulator's state, as a perfect detector would find them. Alignment and
    folding use the network either way."""
    weights: Path | None = None
    """A `clothlab train keypoints` file to use instead of the shipped detector."""
    hang_height: float = DEFAULT_HANG_HEIGHT
    """Height at which the grippers hold the towel up [m], 0.5-2: 1.4, the largest towel's
    diagonal and 15 cm to spare; floating grippers reach it, but the seed's two arms reach
    about 1.0 m above the table's centre (benchmarks/towel_reach.py), where the long towels
    touch the table while they hang."""
    fold_arms: bool = False
    """Hand the aligned towel to the robot layer's two UR5 arms (seed 003's rig, dual_ur5)
    for the two folds: grasps planned and arcs tracked with IK, the arms' fingers colliding
    with the cloth. The stages before run on floating grippers as without the flag."""
    carry_on: bool = False
    """The stages judged from the simulator's state (an edge exposed after tracing, the
    chosen corners one edge's) log their verdict instead of ending the trial, and the robot
    carries on, as it would not knowing: end_to_end_success then counts the towels that end
    folded twice, end_to_end_flawless those with every stage judged right (the seed's
    count), and a failed trial's mode is its first judged failure."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        require_flag("trials", self.trials >= 1, "must be >= 1", self.trials)
        require_flag("seed", self.seed >= 0, "must be >= 0", self.seed)
        require_flag(
            "edge-detector",
            self.edge_detector in EDGE_DETECTORS,
            f"choose from {', '.join(EDGE_DETECTORS)}",
            self.edge_detector,
        )
        if self.weights is not None:
            require_flag(
                "weights",
                Path(self.weights).is_file(),
                "must be a file written by `clothlab train keypoints`",
                self.weights,
            )
        require_flag(
            "hang-height",
            isinstance(self.hang_height, int | float) and 0.5 <= self.hang_height <= 2.0,
            "must lie in [0.5, 2] m",
            self.hang_height,
        )
        require_writable("json", self.json)


def run_towel_pipeline_bench(args: TowelPipelineBench) -> dict:
    """Runs the trials and tabulates them."""
    from clothlab.bench.fling import bootstrap_ci
    from clothlab.perception.keypoints import DEFAULT_WEIGHTS, KeypointDetector
    from clothlab.pipeline.towel import coverage_table, failure_counts, substep_table
    from clothlab.pipeline.towel_configs import UnfoldConfig
    from clothlab.pipeline.towel_trial import run_trial, trial_starts
    from clothlab.pipeline.towel_views import TrueCorners
    from clothlab.progress import progress_bar

    revision = git_revision()
    detector = KeypointDetector.load(args.weights or DEFAULT_WEIGHTS)
    edge_detector = TrueCorners() if args.edge_detector == "true-corners" else None
    unfold = UnfoldConfig(stop_on_judged=not args.carry_on)
    plan = trial_starts(args.trials, args.seed)
    trials, logs = [], []
    began = time.perf_counter()
    with progress_bar(args.progress, "towel pipeline", len(plan)) as advance:
        for n, (towel, index, start) in enumerate(plan):
            trial, cell = run_trial(
                towel,
                start,
                detector,
                edge_detector=edge_detector,
                unfold=unfold,
                hang_height=args.hang_height,
                fold_arms=args.fold_arms,
            )
            trials.append(trial)
            logs.append({"trial": n, "start": index, **trial.to_json()})
            advance(1)
    quality: dict[str, list] = {}
    for log in logs:
        last = log["outcomes"][-1]
        if log["states"][-1] == "fold_2" and "rectangularity" in last:
            quality.setdefault(log["towel"], []).append(
                {
                    "rectangularity": last["rectangularity"],
                    "corner_spread": last["corner_spread"],
                    "success": log["success"],
                }
            )
    substeps = substep_table(trials)
    successes = np.array([trial.success for trial in trials], dtype=float)
    return {
        "by_visible_corners": visibility_table(logs),
        "end_to_end_success": substeps.pop("end_to_end_success"),
        "end_to_end_ci95": bootstrap_ci(successes, np.mean),
        "end_to_end_flawless": substeps.pop("end_to_end_flawless"),
        "substeps": substeps,
        "coverage": coverage_table(trials),
        "failures": failure_counts(trials),
        "fold_quality": quality,
        "seed_tables": {
            "substeps": SEED_SUBSTEPS,
            "coverage": SEED_COVERAGE,
            "failures": SEED_FAILURES,
        },
        "trials": logs,
        "seconds": time.perf_counter() - began,
        "config": jsonable(asdict(args)),
        "git_revision": revision,
        "machine": machine(),
    }


def visibility_table(logs: list[dict]) -> dict[str, dict[str, int]]:
    """Trials by the corners the top camera saw at the start (0-4, the competition's way of
    telling crumpled states apart), each with the edges exposed by tracing and the
    end-to-end successes among them."""
    table = {str(k): {"trials": 0, "edge_exposed": 0, "end_to_end": 0} for k in range(5)}
    for log in logs:
        row = table[str(log["visible_corners_initially"])]
        row["trials"] += 1
        row["edge_exposed"] += any(
            o["stage"] == "lay_down_traced" and o["ok"] and "judged" not in o
            for o in log["outcomes"]
        )
        row["end_to_end"] += bool(log["success"])
    return table


def towel_pipeline_table(args: TowelPipelineBench, results: dict) -> Any:
    """Table 1 beside the seed's, then the end-to-end row."""
    from rich.table import Table

    table = Table(title=f"towel pipeline: {args.trials} trials (seed 003 Table 1 beside)")
    for column in ("substep", "clothlab", "seed 003"):
        table.add_column(column)
    rows = {**results["substeps"], "end_to_end_success": results["end_to_end_success"]}
    for name, (done, counted) in rows.items():
        seed = SEED_SUBSTEPS[name]
        share = f" ({done / counted:.0%})" if counted else ""
        table.add_row(name, f"{done}/{counted}{share}", f"{seed[0]}/{seed[1]}")
    if args.carry_on:
        done, counted = results["end_to_end_flawless"]
        table.add_row("end_to_end_flawless", f"{done}/{counted} ({done / counted:.0%})", "17/60")
    for name, row in results["coverage"].items():
        mean = "-" if row["mean"] is None else f"{row['mean']:.0%}"
        seed = SEED_COVERAGE[name]
        table.add_row(
            f"coverage: {name}", f"{mean} ({row['trials']})", f"{seed[0]:.0%} ({seed[1]})"
        )
    return table


SUITE = Suite(TowelPipelineBench, run_towel_pipeline_bench, towel_pipeline_table, ())
