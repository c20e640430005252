"""``clothlab bench fling``: fling policies on unseen cloths (seed 000, Tables I and II).

``--version 0`` evaluates ``clothlab/Fling-v0`` (grippers only, place and release) on unseen
sizes; ``--version 1`` evaluates ``clothlab/Fling-v1`` (two UR5 arms, release from 0.3 m,
randomized sizes and materials) with 95 % bootstrap confidence intervals.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from clothlab.bench import Suite, git_revision
from clothlab.checks import CommandConfig, require_flag, require_writable
from clothlab.policies import POLICIES
from clothlab.serialization import machine

TERMS = ("reward/area", "reward/height", "reward/corner_x", "reward/direction", "reward/action")
REGIME_NAMES = ("full", "static-start", "single-length")


#: First evaluation seed of each version (Fling-v1's training seeds are 0-3231 for run seed 0
#: and from 1,000,003 on for others, so 500,000-500,499 are cloths training never drew).
DEFAULT_SEEDS = {0: 1000, 1: 500_000}
#: Bootstrap resamples of the confidence intervals.
BOOTSTRAP = 2000


@dataclass
class FlingBench(CommandConfig):
    """Evaluate a fling policy on cloths of unseen sizes (and, in version 1, materials)."""

    policy: str = "full"
    """full, static-start or single-length (the shipped PPO policies of those regimes);
    demonstrated (the scripted fling they start from), random; version 0 also zero, version 1
    also straight (the best fixed straight line)."""
    version: int = 0
    """0: clothlab/Fling-v0; 1: clothlab/Fling-v1 (needs the [robots] extra)."""
    checkpoint: Path | None = None
    """Evaluate this `clothlab train fling` checkpoint instead of the shipped policy; --policy
    then names its regime (static-start policies see zero observations). Evaluation cloths
    always span 0.45-0.7 m."""
    episodes: int = 500
    """Episodes; episode k uses seed ``seed + k``."""
    seed: int | None = None
    """Seed of the first episode (default 1000 for version 0, 500000 for version 1)."""
    num_envs: int = 50
    """Flings simulated at once."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""

    @property
    def task_name(self) -> str:
        return "fling" if self.version == 0 else "fling-v1"

    @property
    def first_seed(self) -> int:
        return DEFAULT_SEEDS[self.version] if self.seed is None else self.seed

    def validate(self) -> None:
        require_flag("version", self.version in (0, 1), "must be 0 or 1", self.version)
        names = sorted(set(POLICIES[self.task_name]) - {"checkpoint"})
        require_flag("policy", self.policy in names, f"must be one of {names}", self.policy)
        if self.checkpoint is not None:
            require_flag(
                "policy",
                self.policy in REGIME_NAMES,
                f"must name the checkpoint's regime ({', '.join(REGIME_NAMES)})",
                self.policy,
            )
        require_flag("episodes", self.episodes >= 1, "must be >= 1", self.episodes)
        require_flag("seed", self.first_seed >= 0, "must be >= 0", self.seed)
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_writable("json", self.json)


def run_fling_bench(args: FlingBench) -> dict:
    """Runs the evaluation and returns the JSON-ready results."""
    from clothlab.policies import make_policy, policy_class
    from clothlab.tasks.rollout import run_episodes

    revision = git_revision()  # the code that runs, before anything can change under it
    settings = policy_class(args.task_name, args.policy).env_settings()
    if args.checkpoint is not None and not Path(args.checkpoint).is_file():
        raise FileNotFoundError(
            f"--checkpoint {args.checkpoint} does not exist; train one with `clothlab train fling`"
        )
    if args.version == 0:
        from clothlab.tasks.fling import FlingConfig, FlingTask
    else:
        from clothlab.tasks.fling_v1 import FlingV1Config as FlingConfig
        from clothlab.tasks.fling_v1 import FlingV1Task as FlingTask
    task = FlingTask(FlingConfig(**settings), min(args.num_envs, args.episodes))
    if args.checkpoint is None:
        policy = make_policy(task, args.policy)
    else:
        policy = make_policy(task, "checkpoint", weights=args.checkpoint)
    seeds = list(range(args.first_seed, args.first_seed + args.episodes))
    result = run_episodes(
        task, policy, seeds, label=f"fling: {args.policy}", progress=args.progress
    )
    values = {k: np.array([r[k] for r in result.episodes]) for k in TERMS}
    values["reward"] = np.array([r["return"] for r in result.episodes])
    cover = np.array([r["coverage"] for r in result.episodes])
    summary = {
        "policy": args.policy,
        "version": args.version,
        "coverage_mean": float(cover.mean()),
        "coverage_std": float(cover.std()),
        "coverage_ci95": bootstrap_ci(cover, np.mean),
        "frac_over_80": float(np.mean(cover > 0.8)),
        "frac_over_80_ci95": bootstrap_ci(cover > 0.8, np.mean),
        "diverged": int(sum(r["diverged"] for r in result.episodes)),
        "episodes_per_second": args.episodes / result.wall_seconds,
        "config": {k: str(v) for k, v in asdict(args).items()},
        "git_revision": revision,
        "machine": machine(),
        "episodes": [
            {
                "seed": r["seed"],
                "length": float(r["cloth_length"]),
                "coverage": float(r["coverage"]),
            }
            for r in result.episodes
        ],
    }
    for key, array in values.items():
        name = key.split("/")[-1] if key != "reward" else "total"
        summary[f"{name}_mean"] = float(array.mean())
        summary[f"{name}_std"] = float(array.std())
        summary[f"{name}_ci95"] = bootstrap_ci(array, np.mean)
    return summary


def bootstrap_ci(values: np.ndarray, statistic, level: float = 0.95) -> list[float]:
    """Percentile bootstrap confidence interval ``[lo, hi]`` of ``statistic(values)``
    (:data:`BOOTSTRAP` resamples from a fixed generator, so the interval reproduces)."""
    values = np.asarray(values, dtype=float)
    rng = np.random.default_rng(0)
    draws = rng.integers(0, len(values), (BOOTSTRAP, len(values)))
    stats = np.array([statistic(values[d]) for d in draws])
    tail = 100.0 * (1.0 - level) / 2.0
    return [float(np.percentile(stats, tail)), float(np.percentile(stats, 100.0 - tail))]


def fling_table(args: FlingBench, results: dict) -> Any:
    """The results as a rich table."""
    from rich.table import Table

    table = Table(
        title=f"fling v{args.version}: {args.policy} on {args.episodes} unseen cloths "
        f"from seed {args.first_seed}"
    )
    for column in ("coverage", "95 % CI", "> 80 %", "r_area", "r_height", "r_corner-x"):
        table.add_column(column)
    table.add_column("r_direction")
    low, high = results["coverage_ci95"]
    table.add_row(
        f"{results['coverage_mean']:.3f} ± {results['coverage_std']:.3f}",
        f"{low:.3f}-{high:.3f}",
        f"{results['frac_over_80']:.1%}",
        *(
            f"{results[f'{k}_mean']:.2f} ± {results[f'{k}_std']:.2f}"
            for k in ("area", "height", "corner_x", "direction")
        ),
    )
    return table


SUITE = Suite(FlingBench, run_fling_bench, fling_table, ("fling", "fling-v1"))
