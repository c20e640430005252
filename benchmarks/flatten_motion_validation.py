"""The image-to-motion policies against ``kp`` on starts neither trained on nor benchmarked:
start set 2 (recordings use set 1, ``clothlab bench flatten`` set 0).

    python benchmarks/flatten_motion_validation.py --init crumpled \\
        --json benchmarks/results/flatten_motion_validation_crumpled.json

``motion-net-on-cloth`` and ``motion-net-retry`` are inference rules added after looking at
failed benchmark episodes (a grasp of the table beside a corner; a corner grabbed at its own
drop point, again and again), so their benchmark rows could flatter them; this checks them
on fresh starts. Same settings as the benchmark otherwise (square-0.5, at most 20 actions,
stop at 95 %), every policy on the same starts.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from clothlab.bench import git_revision, write_json
from clothlab.bench.flatten import FlattenBench, run_flatten_bench
from clothlab.serialization import machine
from clothlab.tasks.flatten import FlattenConfig

POLICIES = ("kp", "motion-net-on-cloth", "motion-net-retry")
START_SET = 2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--init", choices=("crumpled", "wrapped"), required=True)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--num-envs", type=int, default=10)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    if args.episodes < 1 or args.num_envs < 1:
        parser.error("--episodes and --num-envs must be >= 1")
    revision = git_revision()
    config = FlattenConfig(cloth="square-0.5", init=args.init, start_seed=START_SET)
    rows = {}
    for policy in POLICIES:
        bench = FlattenBench(
            policy=policy,
            cloth="square-0.5",
            init=args.init,
            episodes=args.episodes,
            num_envs=args.num_envs,
            progress=False,
        )
        result = run_flatten_bench(bench, env_config=config)
        coverage = [e["coverage"] for e in result["episodes"]]
        rows[policy] = {
            "coverage_mean": result["coverage_mean"],
            "coverage_ci95": result["coverage_ci95"],
            "actions_mean": result["actions_mean"],
            "successes": int(sum(e["success"] for e in result["episodes"])),
            "initial_coverage_mean": result["initial_coverage_mean"],
            "coverage": coverage,
        }
        print(
            f"{policy:>20}: coverage {100 * result['coverage_mean']:.1f} % "
            f"({100 * result['coverage_ci95'][0]:.1f}-{100 * result['coverage_ci95'][1]:.1f}), "
            f"{result['actions_mean']:.1f} actions, {rows[policy]['successes']}/{args.episodes}"
        )
    for policy in POLICIES[1:]:
        gain = np.subtract(rows[policy]["coverage"], rows["kp"]["coverage"])
        rows[policy]["paired_gain_over_kp"] = float(gain.mean())
        print(f"{policy:>20}: {100 * gain.mean():+.1f} points over kp on the same starts")
    write_json(
        {
            "init": args.init,
            "start_set": START_SET,
            "episodes": args.episodes,
            "policies": rows,
            "git_revision": revision,
            "machine": machine(),
        },
        args.json,
    )


if __name__ == "__main__":
    main()
