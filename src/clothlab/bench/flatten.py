"""``clothlab bench flatten``: policies on ``clothlab/Flatten-v0`` (seed 002, Table II)."""

from __future__ import annotations

import subprocess
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from clothlab.policies import POLICIES, make_policy
from clothlab.progress import progress_bar
from clothlab.serialization import jsonable
from clothlab.tasks.flatten import FlattenConfig, FlattenTask


@dataclass
class FlattenBench:
    """Run a flattening policy for a number of seeded episodes and report Table II figures."""

    policy: str = "oracle"
    """random, kp or oracle."""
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
            obs_mode=obs_mode,
        )
    else:
        config = replace(
            env_config,
            obs_mode=obs_mode,
            start_pool=max(env_config.start_pool, args.seed + args.episodes),
        )
    num_envs = min(args.num_envs, args.episodes)
    task = FlattenTask(config, num_envs)
    task.starts()  # generate or load the starts before timing
    policy = make_policy(args.policy, task.policy_context())
    seeds = list(range(args.seed, args.seed + args.episodes))
    slot_episode = np.full(num_envs, -1)
    results: list[dict | None] = [None] * args.episodes
    next_episode = 0

    def start(slot: int) -> None:
        nonlocal next_episode
        slot_episode[slot] = next_episode
        task.reset(np.array([slot]), np.array([seeds[next_episode]]))
        policy.reset(np.array([slot]), np.array([seeds[next_episode]]))
        next_episode += 1

    for slot in range(num_envs):
        start(slot)
    steps = 0
    wall = time.perf_counter()
    with progress_bar(
        args.progress, f"{args.policy} on {args.init} {args.cloth}", args.episodes
    ) as advance:
        while np.any(slot_episode >= 0):
            active = slot_episode >= 0
            ids = np.nonzero(active)[0]
            actions = np.zeros((num_envs, 4))
            actions[ids] = policy.act(task.observation(), ids)
            out = task.step(actions, active=active)
            steps += int(active.sum())
            for slot in np.nonzero(active & (out["terminated"] | out["truncated"]))[0]:
                episode = int(slot_episode[slot])
                results[episode] = {
                    "seed": seeds[episode],
                    "initial_coverage": float(out["initial_coverage"][slot]),
                    "coverage": float(out["coverage"][slot]),
                    "actions": int(out["actions"][slot]),
                    "success": bool(out["coverage"][slot] > config.success_coverage),
                    "diverged": bool(out["diverged"][slot]),
                }
                slot_episode[slot] = -1
                advance(1)
                if next_episode < args.episodes:
                    start(int(slot))
    wall = time.perf_counter() - wall
    return _summary(args, config, results, steps, wall)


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
