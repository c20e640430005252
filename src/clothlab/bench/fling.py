"""``clothlab bench fling``: fling policies on unseen cloth sizes (seed 000, Tables I and II)."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.bench.flatten import git_revision
from clothlab.progress import progress_bar

ASSETS = Path(__file__).resolve().parents[1] / "assets"
REGIMES = ("full", "static-start", "single-length")
TERMS = ("reward/area", "reward/height", "reward/corner_x", "reward/direction", "reward/action")


@dataclass
class FlingBench:
    """Evaluate a fling policy on cloths of unseen sizes in 0.45-0.7 m."""

    policy: str = "full"
    """full, static-start or single-length (the shipped PPO policies of those regimes), or
    demonstrated (the scripted fling they start from)."""
    checkpoint: Path | None = None
    """Evaluate this `clothlab train fling` checkpoint instead of the shipped one of --policy
    (static-start policies see zero observations). Evaluation cloths always span 0.45-0.7 m."""
    episodes: int = 500
    """Episodes; episode k uses seed ``seed + k``."""
    seed: int = 1000
    """Seed of the first episode (training uses other seeds)."""
    num_envs: int = 50
    """Flings simulated at once."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""


def run_fling_bench(args: FlingBench) -> dict:
    """Runs the evaluation and returns the JSON-ready results."""
    from clothlab.tasks.fling import FlingConfig, FlingTask, demonstrated_action

    if args.episodes < 1 or args.num_envs < 1:
        raise ValueError("episodes and num_envs must be >= 1")
    act = _policy(args, demonstrated_action)
    config = FlingConfig(probing=args.policy != "static-start")
    num_envs = min(args.num_envs, args.episodes)
    task = FlingTask(config, num_envs)
    rows: dict[str, list[np.ndarray]] = {k: [] for k in (*TERMS, "reward", "coverage")}
    lengths = []
    wall = time.perf_counter()
    with progress_bar(args.progress, f"fling: {args.policy}", args.episodes) as advance:
        for first in range(0, args.episodes, num_envs):
            count = min(num_envs, args.episodes - first)
            active = np.arange(num_envs) < count
            seeds = args.seed + first + np.arange(num_envs)
            task.reset(np.arange(num_envs), seeds)
            out = task.step(act(task.observation()), active=active)
            for key in rows:
                rows[key].append(out[key][:count])
            lengths.append(task.lengths[:count].copy())
            advance(count)
    wall = time.perf_counter() - wall
    values = {k: np.concatenate(v) for k, v in rows.items()}
    cover = values["coverage"]
    result = {
        "policy": args.policy,
        "coverage_mean": float(cover.mean()),
        "coverage_std": float(cover.std()),
        "frac_over_80": float(np.mean(cover > 0.8)),
        "episodes_per_second": args.episodes / wall,
        "config": {k: str(v) for k, v in asdict(args).items()},
        "git_revision": git_revision(),
        "episodes": [
            {"seed": args.seed + i, "length": float(length), "coverage": float(c)}
            for i, (length, c) in enumerate(zip(np.concatenate(lengths), cover, strict=True))
        ],
    }
    for key in (*TERMS, "reward"):
        name = key.split("/")[-1] if key != "reward" else "total"
        result[f"{name}_mean"] = float(values[key].mean())
        result[f"{name}_std"] = float(values[key].std())
    return result


def _policy(args: FlingBench, demonstrated_action):
    if args.policy == "demonstrated":
        action = demonstrated_action()
        return lambda obs: np.tile(action, (len(obs), 1))
    if args.policy not in REGIMES:
        raise ValueError(
            f"unknown fling policy {args.policy!r}; choose demonstrated or one of {sorted(REGIMES)}"
        )
    if args.checkpoint is None:  # the shipped policy, in numpy
        from clothlab.policies.fling import FlingPolicy

        return FlingPolicy(ASSETS / f"fling_{args.policy}.npz")
    from clothlab.learning.ppo import PPO
    from clothlab.learning.train_fling import make_envs

    ppo = PPO.policy_from_checkpoint(make_envs(args.policy, 1), args.checkpoint)
    return lambda obs: np.clip(ppo.act(obs), -1.0, 1.0)
