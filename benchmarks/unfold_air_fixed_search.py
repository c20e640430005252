"""The `fixed` baseline of UnfoldAir-v0: grid search of one grasp pose used in every trial.

Candidates are TCP points below the hang pose (x = 0; y, z on a grid) with three jaw
orientations (face-on from the camera side, from the +y side, from below), tried on training
seeds of the seen items (episode seeds from 2**30, as the dataset; the benchmark uses seeds
below 2**30); the best mean coverage wins and is what
:data:`clothlab.policies.unfold_air.FIXED_GRASP` holds::

    python benchmarks/unfold_air_fixed_search.py \
        --json benchmarks/results/unfold_air_fixed_search.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from clothlab.bench import git_revision
from clothlab.data.unfold_air import RECORD_SEED
from clothlab.policies.unfold_air import FIXED_ORIENTATIONS, fixed_action
from clothlab.progress import progress_bar
from clothlab.serialization import machine
from clothlab.tasks.unfold_air import UnfoldAirTask
from clothlab.tasks.unfold_air_config import UnfoldAirConfig

Y = (-0.15, 0.0, 0.15)
Z = (0.5, 0.65, 0.8)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="where the results go")
    parser.add_argument("--seeds", type=int, default=4, help="training seeds per garment")
    args = parser.parse_args()
    revision = git_revision()
    candidates = list(itertools.product(Y, Z, sorted(FIXED_ORIENTATIONS)))
    coverage: dict[tuple, list[float]] = {c: [] for c in candidates}
    seeds = RECORD_SEED + np.arange(args.seeds)
    with progress_bar(True, "fixed grasps", 2 * len(candidates)) as advance:
        for garment in ("towel", "tshirt"):
            task = UnfoldAirTask(UnfoldAirConfig(garment=garment, split="seen"), len(seeds))
            ids = np.arange(len(seeds))
            for candidate in candidates:
                task.reset(ids, seeds)
                action = fixed_action((0.0, candidate[0], candidate[1]), candidate[2])
                result = task.step(np.repeat(action[None], len(seeds), axis=0))
                coverage[candidate] += [float(c) for c in result.info["coverage"]]
                advance(1)
    rows = [
        {"point": [0.0, y, z], "orientation": o, "coverage_mean": float(np.mean(v))}
        for (y, z, o), v in coverage.items()
    ]
    rows.sort(key=lambda r: -r["coverage_mean"])
    out = {
        "best": rows[0],
        "rows": rows,
        "seeds_per_garment": args.seeds,
        "git_revision": revision,
        "machine": machine(),
    }
    args.json.write_text(json.dumps(out, indent=2))
    print(f"best: {rows[0]} -> {args.json}")


if __name__ == "__main__":
    main()
