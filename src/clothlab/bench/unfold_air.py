"""``clothlab bench unfold-air``: grasp selectors on the 8 items of ``clothlab/UnfoldAir-v0``
(seed 000's results table: coverage, grasp success, coverage with a successful grasp).

Trial ``t`` of ``--seed S`` is episode seed ``8 S + t`` and takes item ``t mod 8`` (4 towels,
then 4 T-shirts; half of each unseen in training): the competition's cycling. Every figure
comes with a 95 % bootstrap interval, for all trials and per split (``seen`` / ``unseen``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from clothlab.bench import Suite, git_revision
from clothlab.bench.fling import bootstrap_ci
from clothlab.checks import CommandConfig, require_flag, require_writable
from clothlab.policies import POLICIES
from clothlab.serialization import machine

NUM_ITEMS = 8


@dataclass
class UnfoldAirBench(CommandConfig):
    """Evaluate a grasp selector for unfolding in the air (seed 000)."""

    policy: str = "net"
    """net (the shipped grasp-point network), random (a random cloth pixel), fixed (the best
    single grasp pose), heuristic (a corner keypoint), oracle (the best of 16 grasps tried in
    simulation)."""
    weights: Path | None = None
    """For --policy net: a `clothlab train grasp-net` model file instead of the shipped one."""
    trials: int = 80
    """Trials, cycled over the 8 items (10 each for 80)."""
    seed: int = 0
    """Trial t uses episode seed 8 * seed + t."""
    num_envs: int = 20
    """Trials simulated at once per garment."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        names = sorted(POLICIES["unfold-air"])
        require_flag("policy", self.policy in names, f"must be one of {names}", self.policy)
        if self.weights is not None:
            require_flag(
                "policy", self.policy == "net", "--weights needs --policy net", self.policy
            )
        require_flag("trials", self.trials >= 1, "must be >= 1", self.trials)
        require_flag("seed", 0 <= self.seed < 2**27, "must lie in [0, 2**27)", self.seed)
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_writable("json", self.json)


def summarize(episodes: list[dict]) -> dict[str, Any]:
    """coverage / grasp success / coverage on successful grasps, each with a 95 % CI."""
    if not episodes:
        return {"trials": 0}
    coverage = np.array([e["coverage"] for e in episodes])
    success = np.array([bool(e["grasp_success"]) for e in episodes])
    out: dict[str, Any] = {
        "trials": len(episodes),
        "coverage_mean": float(coverage.mean()),
        "coverage_mean_ci95": bootstrap_ci(coverage, np.mean),
        "grasp_success_rate": float(success.mean()),
        "grasp_success_rate_ci95": bootstrap_ci(success, np.mean),
    }
    if success.any():
        out["coverage_success_mean"] = float(coverage[success].mean())
        out["coverage_success_mean_ci95"] = bootstrap_ci(coverage[success], np.mean)
    else:
        out["coverage_success_mean"] = None
        out["coverage_success_mean_ci95"] = None
    return out


def run_unfold_air_bench(args: UnfoldAirBench) -> dict:
    """Runs the trials of both garments and returns the JSON-ready results."""
    from clothlab.policies import make_policy
    from clothlab.tasks.rollout import run_episodes
    from clothlab.tasks.unfold_air import FAILURES, UnfoldAirTask
    from clothlab.tasks.unfold_air_config import ITEMS, UnfoldAirConfig

    revision = git_revision()
    if args.weights is not None and not Path(args.weights).is_file():
        raise FileNotFoundError(
            f"--weights {args.weights} does not exist; train one with `clothlab train grasp-net`"
        )
    trials = np.arange(args.trials)
    episodes: list[dict] = []
    wall = 0.0
    for garment in ("towel", "tshirt"):
        mine = [int(t) for t in trials if ITEMS[t % NUM_ITEMS].garment == garment]
        if not mine:
            continue
        task = UnfoldAirTask(UnfoldAirConfig(garment=garment), min(args.num_envs, len(mine)))
        kwargs = {"weights": args.weights} if args.weights is not None else {}
        policy = make_policy(task, args.policy, **kwargs)
        seeds = [NUM_ITEMS * args.seed + t for t in mine]
        result = run_episodes(
            task,
            policy,
            seeds,
            label=f"unfold-air {garment}: {args.policy}",
            progress=args.progress,
        )
        wall += result.wall_seconds
        for trial, episode in zip(mine, result.episodes, strict=True):
            episodes.append({"trial": trial, **episode})
    episodes.sort(key=lambda e: e["trial"])
    failures = [FAILURES[int(e["failure"])] for e in episodes]
    return {
        "policy": args.policy,
        **summarize(episodes),
        "seen": summarize([e for e in episodes if e["seen"]]),
        "unseen": summarize([e for e in episodes if not e["seen"]]),
        "failures": {name: failures.count(name) for name in FAILURES},
        "tension_stop_rate": float(np.mean([e["tension_stop"] for e in episodes])),
        "trials_per_second": len(episodes) / max(wall, 1e-9),
        "config": {k: str(v) for k, v in asdict(args).items()},
        "git_revision": revision,
        "machine": machine(),
        "episodes": [
            {
                "trial": e["trial"],
                "seed": e["seed"],
                "item": ITEMS[int(e["item"])].name,
                "seen": bool(e["seen"]),
                "coverage": float(e["coverage"]),
                "grasp_success": bool(e["grasp_success"]),
                "failure": FAILURES[int(e["failure"])],
            }
            for e in episodes
        ],
    }


def unfold_air_table(args: UnfoldAirBench, results: dict) -> Any:
    """The results as a rich table (all trials and per split)."""
    from rich.table import Table

    table = Table(title=f"unfold-air: {args.policy}, {args.trials} trials from seed {args.seed}")
    for column in ("split", "trials", "coverage", "grasp success", "coverage | success"):
        table.add_column(column)

    def cell(value, ci) -> str:
        return "-" if value is None else f"{value:.3f} ({ci[0]:.3f}-{ci[1]:.3f})"

    for split, row in (("all", results), ("seen", results["seen"]), ("unseen", results["unseen"])):
        if not row.get("trials"):
            continue
        table.add_row(
            split,
            str(row["trials"]),
            cell(row["coverage_mean"], row["coverage_mean_ci95"]),
            cell(row["grasp_success_rate"], row["grasp_success_rate_ci95"]),
            cell(row["coverage_success_mean"], row["coverage_success_mean_ci95"]),
        )
    return table


SUITE = Suite(UnfoldAirBench, run_unfold_air_bench, unfold_air_table, ("unfold-air",))
