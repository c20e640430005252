"""``clothlab bench flatten``: policies on ``clothlab/Flatten-v0`` (seed 002, Table II)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from clothlab.bench import Suite, git_revision
from clothlab.bench.fling import bootstrap_ci
from clothlab.checks import CommandConfig, require_flag, require_writable
from clothlab.policies import POLICIES
from clothlab.serialization import jsonable, machine

#: A step counts as a wrong strategy step (seed 002, Table I) when it loses this much coverage
#: (or misses the cloth).
WRONG_STEP_LOSS = 0.02


@dataclass
class FlattenBench(CommandConfig):
    """Run a flattening policy for a number of seeded episodes and report Table II figures."""

    policy: str = "oracle"
    """random, kp, kp-far, oracle, demonstrator, bc, bc-single or bc-straight (Flatten-v0's
    pick-and-place actions); motion-net, motion-kp, motion-demo, motion-fixed or motion-random
    (FlattenMotion-v0's grab-drop DMP motions)."""
    episodes: int = 20
    """Number of episodes; episode k uses seed ``seed + k`` (and start ``seed + k``)."""
    init: str = "wrapped"
    """Start kind: wrapped, crumpled, folded or flat."""
    cloth: str = "square-0.5"
    """Registered cloth."""
    seed: int = 0
    """Seed of the first episode; only the starts of the seeds used are generated."""
    num_envs: int = 1
    """Episodes simulated at once (one batched solver call); results do not depend on it."""
    max_actions: int = 20
    """Actions before an episode is truncated."""
    color: str | None = None
    """Fabric colour of seed 002's Table I (white, purple, yellow); default: white."""
    cloth_scale: float = 1.0
    """Size factor of the cloth (seed 002's small / normal / big); the camera keeps the view
    of the unscaled cloth."""
    material: str | None = None
    """Material preset replacing the cloth's own (cotton-towel, cotton-shirt, denim,
    polyester); default: the cloth's."""
    weights: str | None = None
    """Weights of a learned policy (bc: an MDN file; motion-net: a network file); default:
    the shipped ones."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        names = sorted(POLICIES["flatten"]) + sorted(POLICIES["flatten-motion"])
        require_flag("policy", self.policy in names, f"must be one of {names}", self.policy)
        require_flag("episodes", self.episodes >= 1, "must be >= 1", self.episodes)
        require_flag("seed", self.seed >= 0, "must be >= 0", self.seed)
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_flag("max-actions", self.max_actions >= 1, "must be >= 1", self.max_actions)
        require_flag("cloth-scale", self.cloth_scale > 0, "must be positive", self.cloth_scale)
        if self.material is not None:
            from clothlab.cloth import MATERIALS

            names = sorted(MATERIALS)
            require_flag(
                "material", self.material in MATERIALS, f"must be one of {names}", self.material
            )
        if self.weights is not None:
            from pathlib import Path

            from clothlab.policies import accepts_weights

            learned = tuple(
                name
                for task in ("flatten", "flatten-motion")
                for name in POLICIES[task]
                if accepts_weights(task, name)
            )
            ok = self.policy in learned
            require_flag("weights", ok, f"only for the learned policies {learned}", self.weights)
            require_flag("weights", Path(self.weights).is_file(), "no such file", self.weights)
        require_writable("json", self.json)


def run_flatten_bench(args: FlattenBench, env_config=None) -> dict:
    """Runs the benchmark and returns the JSON-ready results.

    Args:
        args: What to run.
        env_config: Overrides the environment settings derived from ``args`` (cloth, init and
            max_actions then come from it); for quick checks with a small cloth.
    """
    from clothlab.policies import make_policy, policy_class
    from clothlab.tasks.flatten import FlattenConfig, FlattenTask
    from clothlab.tasks.flatten_motion import FlattenMotionTask
    from clothlab.tasks.rollout import run_episodes

    revision = git_revision()  # the code that runs, before anything can change under it
    motion = args.policy in POLICIES["flatten-motion"]
    policy_type = policy_class("flatten-motion" if motion else "flatten", args.policy)
    if env_config is None:
        env_config = FlattenConfig(
            cloth=args.cloth,
            init=args.init,
            max_actions=args.max_actions,
            cloth_scale=args.cloth_scale,
            material=args.material,
            color=args.color,
            view_extent=_unscaled_view(args.cloth) if args.cloth_scale != 1.0 else None,
        )
    # Every policy sees the colour-marked fabric of seed 002 (only the BC policies use the
    # marks); the carry motion and the observation mode are the policy's. Episode k uses
    # start seed + k itself (no pool), and only those starts are generated.
    config = replace(env_config, start_pool=None, obs_mode="rgbd", markers=True)
    config = replace(config, **policy_type.env_settings())
    task = (FlattenMotionTask if motion else FlattenTask)(config, min(args.num_envs, args.episodes))
    seeds = list(range(args.seed, args.seed + args.episodes))
    task.prepare_starts(seeds)  # generate or load the starts before timing
    policy = make_policy(task, args.policy, **({"weights": args.weights} if args.weights else {}))
    wrong = np.zeros(len(seeds), dtype=np.int64)
    previous = np.zeros(len(seeds))

    def count_wrong_steps(step) -> None:
        before = step.info["initial_coverage"] if step.step == 0 else previous[step.episode]
        lost = before - step.info["coverage"] > WRONG_STEP_LOSS
        wrong[step.episode] += bool(lost or step.info["grasped_particles"] == 0)
        previous[step.episode] = step.info["coverage"]

    result = run_episodes(
        task,
        policy,
        seeds,
        label=f"{args.policy} on {args.init} {args.cloth}",
        progress=args.progress,
        on_step=count_wrong_steps,
    )
    episodes = [
        {
            "seed": r["seed"],
            "initial_coverage": float(r["initial_coverage"]),
            "coverage": float(r["coverage"]),
            "actions": int(r["actions"]),
            "success": bool(r["coverage"] >= config.success_coverage),
            "wrong_steps": int(wrong[k]),
            "diverged": bool(r["diverged"]),
        }
        for k, r in enumerate(result.episodes)
    ]
    return _summary(args, config, episodes, result.env_steps, result.wall_seconds, revision)


def _unscaled_view(cloth: str) -> float:
    """The default view extent of the unscaled cloth [m] (twice its largest extent)."""
    from clothlab.cloth import build_mesh, make_cloth

    rest = build_mesh(make_cloth(cloth)).rest_positions
    return 2.0 * float(np.max(rest.max(axis=0) - rest.min(axis=0)))


def _summary(args, config, results, steps, wall, revision) -> dict:
    coverage = np.array([r["coverage"] for r in results])
    actions = np.array([r["actions"] for r in results])
    initial = np.array([r["initial_coverage"] for r in results])
    return {
        "policy": args.policy,
        "coverage_mean": float(coverage.mean()),
        "coverage_std": float(coverage.std()),
        "coverage_ci95": bootstrap_ci(coverage, np.mean),
        "actions_mean": float(actions.mean()),
        "actions_std": float(actions.std()),
        "actions_ci95": bootstrap_ci(actions, np.mean),
        "success_rate": float(np.mean([r["success"] for r in results])),
        "success_ci95": bootstrap_ci(np.array([r["success"] for r in results]), np.mean),
        "strategy_success_rate": float(
            np.mean([r["success"] and r["wrong_steps"] == 0 for r in results])
        ),
        "initial_coverage_mean": float(initial.mean()),
        "initial_coverage_std": float(initial.std()),
        "diverged": int(sum(r["diverged"] for r in results)),
        "wall_seconds": wall,
        "env_steps_per_second": steps / wall,
        "episodes": results,
        "config": {"bench": jsonable(asdict(args)), "env": jsonable(asdict(config))},
        "git_revision": revision,
        "machine": machine(),
    }


def flatten_table(args: FlattenBench, results: dict) -> Any:
    """The results as a rich table."""
    from rich.table import Table

    table = Table(
        title=f"flatten: {args.policy} on {args.init} {args.cloth}, "
        f"{args.episodes} episodes from seed {args.seed}"
    )
    columns = ("coverage", "actions", "success", "initial coverage", "wall [s]", "env steps/s")
    for column in columns:
        table.add_column(column)
    table.add_row(
        f"{results['coverage_mean']:.3f} ± {results['coverage_std']:.3f}",
        f"{results['actions_mean']:.1f} ± {results['actions_std']:.1f}",
        f"{results['success_rate']:.0%}",
        f"{results['initial_coverage_mean']:.3f}",
        f"{results['wall_seconds']:.1f}",
        f"{results['env_steps_per_second']:.2f}",
    )
    return table


SUITE = Suite(FlattenBench, run_flatten_bench, flatten_table, ("flatten", "flatten-motion"))
