"""The grid behind ``clothlab.policies.flatten_motion.FIXED_PICK_PLACE``: the best image-blind
motion for ``FlattenMotion-v0`` (one grab point and one drop point for every state).

    python benchmarks/flatten_motion_fixed_search.py --json \\
        benchmarks/results/flatten_motion_fixed_search.json

The cloth starts centred in the view in a random orientation, so by symmetry only the grab
point's distance from the centre and the drag's length and direction relative to it matter:
grab at (r, 0) for r in 0, 0.15, 0.3 (normalized pixels; 1 = 0.5 m), drop at (r + d, 0) for d
in 0.15, 0.3, 0.5, and a drag back through the centre, (0.3, 0) -> (-0.2, 0). Each candidate
runs 6 episodes of 6 actions (3 crumpled, 3 wrapped; seeds 900000 + i, not the benchmark's);
the score is the mean final coverage.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from clothlab.bench import git_revision, write_json
from clothlab.policies.flatten_motion import FixedMotionPolicy
from clothlab.serialization import machine
from clothlab.tasks.flatten import FlattenConfig
from clothlab.tasks.flatten_motion import FlattenMotionTask
from clothlab.tasks.rollout import run_episodes

EPISODES, ACTIONS = 3, 6


def candidates() -> list[tuple[float, ...]]:
    grid = [(r, 0.0, r + d, 0.0) for r in (0.0, 0.15, 0.3) for d in (0.15, 0.3, 0.5)]
    return [*grid, (0.3, 0.0, -0.2, 0.0)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    seeds = [900_000 + i for i in range(EPISODES)]
    tasks = {
        init: FlattenMotionTask(
            FlattenConfig(init=init, markers=True, start_pool=None, max_actions=ACTIONS),
            EPISODES,
        )
        for init in ("crumpled", "wrapped")
    }
    for task in tasks.values():
        task.prepare_starts(seeds)
    rows = []
    for pick_place in candidates():
        coverage = []
        for task in tasks.values():
            policy = FixedMotionPolicy(task.policy_context(), task.num_envs, pick_place)
            result = run_episodes(task, policy, seeds, progress=False)
            coverage += [float(e["coverage"]) for e in result.episodes]
        rows.append({"pick_place": list(pick_place), "coverage_mean": float(np.mean(coverage))})
        print(pick_place, rows[-1]["coverage_mean"], flush=True)
    best = max(rows, key=lambda r: r["coverage_mean"])
    results = {
        "grid": rows,
        "best": best,
        "episodes_per_start_kind": EPISODES,
        "actions": ACTIONS,
        "git_revision": git_revision(),
        "machine": machine(),
    }
    write_json(results, args.json)


if __name__ == "__main__":
    main()
