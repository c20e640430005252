"""Could seed 003's two arms go where the towel pipeline's floating grippers go?

The towel pipeline (:mod:`clothlab.pipeline`) runs on floating grippers. This runs trials of
``clothlab bench towel-pipeline`` (the same towels, start sets and stages), records where each
gripper is at every frame while it is in use (not parked), and solves inverse kinematics for
the arm that would carry it on the robot layer's ``dual_ur5`` rig: two UR5 arms 90 cm apart
behind the table with 15 cm two-finger grippers, seed 003's layout (gripper 1, the pipeline's
left, on the left arm; gripper 0 on the right). The IK is position-only and ignores collisions,
so it is optimistic: a position it cannot reach is out of the arm's reach whatever the wrist
does. Positions are pooled on a 2 cm grid per arm and stage.

Reported per stage: the grid cells visited, the share of them the arm reaches, the highest
point visited [m]; per trial, the stages that leave the arms' reach (and per stage, in how many
trials); and how high above the hang point (the table's centre) each arm reaches at all.

    python benchmarks/towel_reach.py --trials 12 --json benchmarks/results/towel_reach.json
    python benchmarks/towel_reach.py --trials 12 --hang-height 1.0 \
        --json benchmarks/results/towel_reach_hang_1.0.json
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import tyro

from clothlab.perception.keypoints import KeypointDetector
from clothlab.pipeline.towel import STAGES
from clothlab.pipeline.towel_arms import ARM_OF_GRIPPER
from clothlab.pipeline.towel_scene import HANG_HEIGHT, HANG_XY, PARKED, TowelCell
from clothlab.pipeline.towel_trial import run_trial, trial_starts
from clothlab.progress import progress_bar
from clothlab.robots.ik import IKConfig, IKSolver, PoseTarget
from clothlab.robots.scene import RobotScene

#: Grid on which visited positions are pooled [m].
GRID = 0.02


@dataclass
class Args:
    """Check the towel pipeline's gripper positions against two UR5 arms' reach."""

    trials: int = 12
    """Trials, the towels in turn (12: each towel once)."""
    seed: int = 0
    """Start set, as for ``clothlab bench towel-pipeline --seed``."""
    rig: str = "dual_ur5"
    """Robot rig of :data:`clothlab.robots.ROBOTS`."""
    hang_height: float = HANG_HEIGHT
    """Height at which the grippers hold the towel up [m], as ``clothlab bench towel-pipeline
    --hang-height``."""
    json: str | None = None
    """Also write the results as JSON to this file."""


class Reach:
    """Position-only reachability of grid cells by each arm, cached."""

    def __init__(self, rig: str) -> None:
        scene = RobotScene(rig)
        self.solvers = {
            arm: IKSolver(scene, [arm], IKConfig(restarts=8, seed=0)) for arm in scene.arms
        }
        self.cache: dict[tuple[str, tuple[int, int, int]], bool] = {}

    def _solves(self, arm: str, point: np.ndarray) -> bool:
        """Whether the arm's TCP reaches ``point`` [m] (the same restarts for every point)."""
        solver = self.solvers[arm]
        solver.reseed(0)
        return bool(solver.solve([PoseTarget(arm, point)]).success)

    def reaches(self, arm: str, cell: tuple[int, int, int]) -> bool:
        key = (arm, cell)
        if key not in self.cache:
            self.cache[key] = self._solves(arm, np.asarray(cell, dtype=float) * GRID)
        return self.cache[key]

    def highest_above(self, arm: str, xy, top: float = 2.0) -> float:
        """The highest point above ``xy`` [m] the arm reaches, to 1 cm [m]."""
        low, high = 0.0, top
        while high - low > 0.01:
            middle = 0.5 * (low + high)
            if self._solves(arm, np.array([xy[0], xy[1], middle])):
                low = middle
            else:
                high = middle
        return round(low, 3)


def visited_cells(towel, start, detector, hang_height: float) -> tuple[dict, list[str]]:
    """Runs one trial; the grid cells each gripper visited in each stage, and the stages."""
    cells: dict[tuple[str, int], set] = defaultdict(set)
    stage = {"name": STAGES[0]}

    def on_frame(cell: TowelCell) -> None:
        for gripper, position in enumerate(cell.sim.gripper_positions[0]):
            if np.linalg.norm(position - PARKED[gripper]) < 0.01:
                continue
            key = tuple(int(k) for k in np.round(position / GRID))
            cells[stage["name"], gripper].add(key)

    def on_stage(name: str) -> None:
        stage["name"] = name

    trial, _ = run_trial(
        towel, start, detector, on_stage=on_stage, on_frame=on_frame, hang_height=hang_height
    )
    return cells, [name for name, _ in trial.stages]


def _check_trial(towel, start, detector, reach: Reach, per_stage: dict, hang_height) -> dict:
    """One trial's positions against the arms' reach, added to ``per_stage``."""
    cells, stages = visited_cells(towel, start, detector, hang_height)
    out_of_reach: list[str] = []
    for name in STAGES:
        for gripper, arm in ARM_OF_GRIPPER.items():
            visited = cells.get((name, gripper), set())
            reached = [c for c in visited if reach.reaches(arm, c)]
            row = per_stage[name]
            row["cells"] += len(visited)
            row["reached"] += len(reached)
            if visited:
                row["top"] = max(row["top"], max(c[2] for c in visited) * GRID)
            if len(reached) < len(visited) and name not in out_of_reach:
                out_of_reach.append(name)
    return {"towel": towel.name, "stages": stages, "out_of_reach": out_of_reach}


def main(args: Args) -> dict:
    from clothlab.serialization import git_revision, machine

    revision = git_revision()
    reach, detector = Reach(args.rig), KeypointDetector.load()
    plan = trial_starts(args.trials, args.seed)
    per_stage: dict[str, dict] = defaultdict(lambda: {"cells": 0, "reached": 0, "top": 0.0})
    trials = []
    with progress_bar(True, "trials", len(plan)) as advance:
        for towel, _, start in plan:
            trials.append(_check_trial(towel, start, detector, reach, per_stage, args.hang_height))
            advance(1)
    stages_out = {
        name: {
            "cells": row["cells"],
            "reached": row["reached"],
            "share_reached": row["reached"] / row["cells"] if row["cells"] else None,
            "highest_visited": round(row["top"], 3),
        }
        for name, row in per_stage.items()
        if row["cells"]
    }
    report = {
        "config": {
            "trials": args.trials,
            "seed": args.seed,
            "rig": args.rig,
            "grid": GRID,
            "hang_height": args.hang_height,
        },
        "highest_reach_above_hang_point": {
            arm: reach.highest_above(arm, HANG_XY) for arm in reach.solvers
        },
        "stages": stages_out,
        "trials_within_reach": sum(not t["out_of_reach"] for t in trials),
        "trials_out_of_reach_in": {
            name: sum(name in t["out_of_reach"] for t in trials) for name in STAGES
        },
        "trials": trials,
        "git_revision": revision,
        "machine": machine(),
    }
    for name, row in stages_out.items():
        print(
            f"{name:16s} {row['cells']:5d} cells  {100 * row['share_reached']:5.1f} % reached  "
            f"highest {row['highest_visited']:.2f} m"
        )
    print(f"trials that leave the arms' reach in each stage: {report['trials_out_of_reach_in']}")
    print(
        f"trials whose every position both arms reach: {report['trials_within_reach']} of "
        f"{len(trials)}; highest reach above the hang point: "
        f"{report['highest_reach_above_hang_point']} m (the towel hangs at {args.hang_height} m)"
    )
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(report, handle, indent=2)
    return report


if __name__ == "__main__":
    main(tyro.cli(Args))
