"""``clothlab bench tiago-fold``: TIAGo++ unfolds folded corners with a regressor's pick and
place points (seed 001, Section 4.2: rectangularity 97 ± 2 % over 10 real runs).

Runs ``clothlab/TiagoFolding-v0`` (needs ``clothlab[robots]``) and reports the rectangularity
after the routine (mean ± std, and before it), how often the IK needed seed 001's +-10 degree
relaxation, how often the pick and the place descents stopped on a force change, and the
typed failures (unreachable poses, nothing grasped).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from clothlab.bench import Suite, git_revision
from clothlab.checks import CommandConfig, require_flag, require_writable
from clothlab.policies import POLICIES
from clothlab.serialization import jsonable, machine


@dataclass
class TiagoFoldBench(CommandConfig):
    """TIAGo++ unfolding folded corners from its head camera (seed 001)."""

    model: str = "cnn"
    """cnn, aml, geometric (engineered), fixed (the best constant answer) or random."""
    runs: int = 20
    """Episodes; episode k uses seed ``seed + k``."""
    seed: int = 0
    """Seed of the first episode."""
    approach_height: float = 0.15
    """Height of the pre-pick and pre-place poses above the points [m] (seed 001: 0.15)."""
    num_envs: int = 4
    """Episodes simulated at once."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        names = sorted(POLICIES["tiago-folding"])
        require_flag("model", self.model in names, f"must be one of {names}", self.model)
        require_flag("runs", self.runs >= 1, "must be >= 1", self.runs)
        require_flag("seed", self.seed >= 0, "must be >= 0", self.seed)
        height = self.approach_height
        require_flag("approach-height", 0.02 <= height <= 0.3, "must lie in [0.02, 0.3] m", height)
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_writable("json", self.json)


def run_tiago_fold_bench(args: TiagoFoldBench) -> dict:
    """Runs the episodes and returns the JSON-ready results."""
    from clothlab.policies import make_policy
    from clothlab.tasks.rollout import run_episodes
    from clothlab.tasks.tiago_folding import TiagoFoldingConfig, TiagoFoldingTask

    revision = git_revision()
    config = TiagoFoldingConfig(approach_height=args.approach_height)
    task = TiagoFoldingTask(config, min(args.num_envs, args.runs))
    policy = make_policy(task, args.model)
    seeds = list(range(args.seed, args.seed + args.runs))
    result = run_episodes(
        task, policy, seeds, label=f"tiago-fold: {args.model}", progress=args.progress
    )
    episodes = result.episodes
    after = np.array([e["reward/rectangularity"] for e in episodes])
    before = np.array([e["rectangularity_before"] for e in episodes])
    failure = np.array([e["failure"] for e in episodes])
    return {
        "model": args.model,
        "runs": args.runs,
        "rectangularity_mean": float(after.mean()),
        "rectangularity_std": float(after.std()),
        "rectangularity_before_mean": float(before.mean()),
        "rectangularity_before_std": float(before.std()),
        "relaxation_rate": float(np.mean([e["relaxed"] for e in episodes])),
        "contact_by_force_rate": float(np.mean([e["contact_by_force"] for e in episodes])),
        "place_contact_by_force_rate": float(
            np.mean([e["place_contact_by_force"] for e in episodes])
        ),
        "unreachable": int(np.sum(failure == 1)),
        "nothing_grasped": int(np.sum(failure == 2)),
        "diverged": int(sum(e["diverged"] for e in episodes)),
        "seconds_per_episode": result.wall_seconds / args.runs,
        "episodes": [
            {
                "seed": e["seed"],
                "rectangularity_before": float(e["rectangularity_before"]),
                "rectangularity": float(e["reward/rectangularity"]),
                "failure": int(e["failure"]),
                "relaxed": bool(e["relaxed"]),
                "contact_by_force": bool(e["contact_by_force"]),
            }
            for e in episodes
        ],
        "config": {"bench": jsonable(asdict(args)), "env": jsonable(asdict(config))},
        "git_revision": revision,
        "machine": machine(),
    }


def tiago_fold_table(args: TiagoFoldBench, results: dict) -> Any:
    """The results as a rich table."""
    from rich.table import Table

    table = Table(title=f"tiago-fold: {args.model}, {args.runs} episodes from seed {args.seed}")
    columns = ("rectangularity", "before", "relaxed", "contact by force", "unreachable", "no grasp")
    for column in columns:
        table.add_column(column)
    table.add_row(
        f"{results['rectangularity_mean']:.1%} ± {results['rectangularity_std']:.1%}",
        f"{results['rectangularity_before_mean']:.1%}",
        f"{results['relaxation_rate']:.0%}",
        f"{results['contact_by_force_rate']:.0%}",
        str(results["unreachable"]),
        str(results["nothing_grasped"]),
    )
    return table


SUITE = Suite(TiagoFoldBench, run_tiago_fold_bench, tiago_fold_table, ("tiago-folding",))
