"""``clothlab bench fling``: fling policies on unseen cloth sizes (seed 000, Tables I and II)."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.bench.flatten import git_revision
from clothlab.progress import progress_bar

TERMS = ("reward/area", "reward/height", "reward/corner_x", "reward/direction", "reward/action")


@dataclass
class FlingBench:
    """Evaluate a fling policy on cloths of unseen sizes in 0.45-0.7 m."""

    policy: str = "demonstrated"
    """demonstrated (the scripted fling), or a PPO checkpoint given with --checkpoint."""
    checkpoint: Path | None = None
    """A `clothlab train fling` checkpoint (its regime decides the observations)."""
    regime: str = "full"
    """Regime of the checkpoint: full, static-start or single-length (static-start policies
    see zero observations). Evaluation cloths always span 0.45-0.7 m."""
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
    config = FlingConfig(probing=args.regime != "static-start")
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
    if args.checkpoint is None:
        if args.policy != "demonstrated":
            raise ValueError(f"policy {args.policy!r} needs --checkpoint (a PPO checkpoint)")
        action = demonstrated_action()
        return lambda obs: np.tile(action, (len(obs), 1))
    from clothlab.learning.ppo import PPO
    from clothlab.learning.train_fling import make_envs

    ppo = PPO.policy_from_checkpoint(make_envs(args.regime, 1), args.checkpoint)
    return lambda obs: np.clip(ppo.act(obs), -1.0, 1.0)
