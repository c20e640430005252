"""The `straight` baseline of Fling-v1: grid search of one fixed straight line.

Every candidate is a straight line (zero start offset, zero forcing-term weights) from the
probing end pose to an end point (x, z) in ``duration`` seconds, flung on the same training
seeds (0, 1, ...; evaluation uses seeds from 1,000,000); the best mean coverage wins and is
what :data:`clothlab.policies.fling_v1.STRAIGHT_LINE` holds::

    python benchmarks/fling_straight_search.py \
        --json benchmarks/results/fling_v1_straight_search.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from clothlab.bench import git_revision
from clothlab.policies.fling_v1 import straight_action
from clothlab.progress import progress_bar
from clothlab.serialization import machine
from clothlab.tasks.fling_v1 import FlingV1Config, FlingV1Task

END_X = (-0.3, -0.2, -0.1, 0.1, 0.4)
END_Z = (0.3, 0.4, 0.6)
DURATIONS = (0.5, 0.75, 1.0, 1.5, 2.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="where the results go")
    parser.add_argument("--seeds", type=int, default=16, help="training seeds per candidate")
    parser.add_argument("--num-envs", type=int, default=24)
    args = parser.parse_args()
    revision = git_revision()
    candidates = list(itertools.product(END_X, END_Z, DURATIONS))
    jobs = [(c, seed) for c in candidates for seed in range(args.seeds)]
    task = FlingV1Task(FlingV1Config(), args.num_envs)
    coverage: dict[tuple, list[float]] = {c: [] for c in candidates}
    with progress_bar(True, "straight lines", len(jobs)) as advance:
        for first in range(0, len(jobs), args.num_envs):
            chunk = jobs[first : first + args.num_envs]
            ids = np.arange(len(chunk))
            task.reset(ids, np.array([seed for _, seed in chunk]))
            actions = np.zeros((args.num_envs, 55))
            for k, ((x, z, duration), _) in enumerate(chunk):
                actions[k] = straight_action((x, z), duration)
            active = np.zeros(args.num_envs, bool)
            active[ids] = True
            result = task.step(actions, active=active)
            for k, (candidate, _) in enumerate(chunk):
                coverage[candidate].append(float(result.info["coverage"][k]))
            advance(len(chunk))
    rows = [
        {"end": [x, z], "duration": d, "coverage_mean": float(np.mean(v)), "coverage_min": min(v)}
        for (x, z, d), v in coverage.items()
    ]
    rows.sort(key=lambda r: -r["coverage_mean"])
    for row in rows[:10]:
        print(row)
    best = rows[0]
    print(
        f"best: end {best['end']} m, duration {best['duration']} s, "
        f"coverage {best['coverage_mean']:.3f} on {args.seeds} training seeds"
    )
    args.json.write_text(
        json.dumps(
            {
                "git_revision": revision,
                "machine": machine(),
                "seeds": args.seeds,
                "best": best,
                "candidates": rows,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
