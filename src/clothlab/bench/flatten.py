"""``clothlab bench flatten``: policies on ``clothlab/Flatten-v0`` (seed 002, Table II)."""

from __future__ import annotations

import subprocess
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from clothlab.policies import POLICIES, make_policy
from clothlab.serialization import jsonable
from clothlab.tasks.episodes import run_episodes
from clothlab.tasks.flatten import FlattenConfig, FlattenTask


@dataclass
class FlattenBench:
    """Run a flattening policy for a number of seeded episodes and report Table II figures."""

    policy: str = "oracle"
    """random, kp, oracle, demonstrator, bc, bc-single or bc-straight."""
    episodes: int = 20
    """Number of episodes; episode k uses seed ``seed + k`` (and start ``seed + k``)."""
    init: str = "wrapped"
    """Start kind: wrapped, crumpled, folded or flat."""
    cloth: str = "square-0.5"
    """Registered cloth."""
    seed: int = 0
    """Seed of the first episode."""
    num_envs: int = 1
    """Episodes simulated at once (one batched solver call); results do not depend on it."""
    max_actions: int = 20
    """Actions before an episode is truncated."""
    color: str | None = None
    """Fabric colour of seed 002's Table I (white, purple, yellow); default: white."""
    cloth_scale: float = 1.0
    """Size factor of the cloth (seed 002's small / normal / big); the camera keeps the view
    of the unscaled cloth."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""


def run_flatten_bench(args: FlattenBench, env_config: FlattenConfig | None = None) -> dict:
    """Runs the benchmark and returns the JSON-ready results.

    Args:
        args: What to run.
        env_config: Overrides the environment settings derived from ``args`` (cloth, init and
            max_actions then come from it); for quick checks with a small cloth.
    """
    if args.policy not in POLICIES:
        raise ValueError(f"unknown policy {args.policy!r}; choose one of {sorted(POLICIES)}")
    if args.episodes < 1 or args.num_envs < 1:
        raise ValueError("episodes and num_envs must be >= 1")
    policy_type = POLICIES[args.policy]
    obs_mode = "rgbd+state" if policy_type.needs_state else "rgbd"
    if env_config is None:
        config = FlattenConfig(
            cloth=args.cloth,
            init=args.init,
            max_actions=args.max_actions,
            start_pool=max(32, args.seed + args.episodes),
            cloth_scale=args.cloth_scale,
            color=args.color,
            view_extent=_unscaled_view(args.cloth) if args.cloth_scale != 1.0 else None,
        )
    else:
        config = replace(
            env_config, start_pool=max(env_config.start_pool, args.seed + args.episodes)
        )
    # Every policy sees the colour-marked fabric of seed 002 (only the BC policies use the
    # marks); the carry motion is the policy's.
    config = replace(config, obs_mode=obs_mode, markers=True, motion=policy_type.motion)
    num_envs = min(args.num_envs, args.episodes)
    task = FlattenTask(config, num_envs)
    task.starts()  # generate or load the starts before timing
    policy = make_policy(args.policy, task.policy_context())
    seeds = list(range(args.seed, args.seed + args.episodes))
    results, steps, wall = run_episodes(
        task,
        policy,
        seeds,
        label=f"{args.policy} on {args.init} {args.cloth}",
        progress=args.progress,
    )
    return _summary(args, config, results, steps, wall)


def _unscaled_view(cloth: str) -> float:
    """The default view extent of the unscaled cloth [m] (twice its largest extent)."""
    from clothlab.cloth import build_mesh, make_cloth

    rest = build_mesh(make_cloth(cloth)).rest_positions
    return 2.0 * float(np.max(rest.max(axis=0) - rest.min(axis=0)))


def _summary(args, config, results, steps, wall) -> dict:
    coverage = np.array([r["coverage"] for r in results])
    actions = np.array([r["actions"] for r in results])
    initial = np.array([r["initial_coverage"] for r in results])
    return {
        "policy": args.policy,
        "coverage_mean": float(coverage.mean()),
        "coverage_std": float(coverage.std()),
        "actions_mean": float(actions.mean()),
        "actions_std": float(actions.std()),
        "success_rate": float(np.mean([r["success"] for r in results])),
        "strategy_success_rate": float(
            np.mean([r["success"] and r["wrong_steps"] == 0 for r in results])
        ),
        "initial_coverage_mean": float(initial.mean()),
        "initial_coverage_std": float(initial.std()),
        "diverged": int(sum(r["diverged"] for r in results)),
        "wall_seconds": wall,
        "env_steps_per_second": steps / wall,
        "episodes": results,
        "config": {"bench": asdict(args), "env": jsonable(asdict(config))},
        "git_revision": git_revision(),
    }


def git_revision() -> str:
    """The current commit (with ``-dirty`` for uncommitted changes), or ``unknown``."""
    root = Path(__file__).resolve().parents[3]
    try:
        revision = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
            timeout=5,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return revision + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
