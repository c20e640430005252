"""``clothlab sweep pick``: the seed's parameter sweep (``004_4cf5b7ae640a24f4.txt``, Table
2.3) with Optuna choosing the trials and Ray Tune running them in parallel.

Each trial trains a picking policy (``clothlab train pick`` with the sampled reward weights,
heights, learning rate and episode length; one thread), evaluates its deterministic policy
on held-out episode seeds and reports the success rate. The ranges are Table 2.3's: its
``log-uniform`` rows give natural-log bounds (Weights & Biases' convention: -5 to 2 is
e^-5 to e^2, which holds the fixed values 0.05 and 0.25; 4 to 9 holds the bonus 1000; -9 to -6
the learning rate 5e-4). Ray is the distributed engine: the same command runs its trials on
this machine's cores or, with ``--ray-address``, on a cluster.

Writes ``<out-dir>/sweep.json`` (every trial: parameters, success, training time),
``sweep.csv`` and ``parallel_coordinates.png``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.checks import CommandConfig, require_flag

#: Table 2.3: name -> (distribution, low, high); log-uniform bounds are natural logs.
SEARCH_SPACE = {
    "action_penalty": ("log", -5.0, 2.0),
    "fingertips_reward": ("log", -5.0, 2.0),
    "lift_off_reward": ("log", -5.0, 2.0),
    "success_bonus": ("log", 4.0, 9.0),
    "lift_off_height": ("uniform", 0.025, 0.1),
    "target_height": ("uniform", 0.075, 0.25),
    "learning_rate": ("log", -9.0, -6.0),
    "max_episode_steps": ("uniform", 300, 700),
}


@dataclass
class SweepPick(CommandConfig):
    """Sweep reward weights and heights of the picking task (seed 004, Table 2.3)."""

    trials: int = 8
    """Trials (policies trained)."""
    env: str = "static"
    """static or conveyor."""
    objects: str = "lemon"
    """Object set: lemon, shapes or bottles."""
    steps_per_trial: int = 200_000
    """Environment steps of PPO per trial."""
    minutes_per_trial: float = 10.0
    """Wall-clock cap of one trial's training."""
    num_envs: int = 32
    """Environments per trial."""
    demo_episodes: int = 200
    """Scripted episodes cloned before PPO (0: from scratch, as the seed)."""
    eval_episodes: int = 50
    """Evaluation episodes per trial (seeds 100000 * 7 + i)."""
    concurrency: int = 2
    """Trials running at once (this machine: one per core)."""
    ray_address: str | None = None
    """Address of a Ray cluster (ray start --head ...); default: a local Ray on this machine."""
    seed: int = 0
    """Seed of Optuna's sampler and of the trials."""
    out_dir: Path = Path("runs/sweep_pick")
    """Where the results, the plot and the trials' runs go."""

    def validate(self) -> None:
        require_flag("trials", self.trials >= 1, "must be >= 1", self.trials)
        require_flag("env", self.env in ("static", "conveyor"), "static or conveyor", self.env)
        require_flag(
            "steps-per-trial", self.steps_per_trial >= 1, "must be >= 1", self.steps_per_trial
        )
        require_flag(
            "minutes-per-trial", self.minutes_per_trial > 0, "must be > 0", self.minutes_per_trial
        )
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_flag("demo-episodes", self.demo_episodes >= 0, "must be >= 0", self.demo_episodes)
        require_flag("eval-episodes", self.eval_episodes >= 1, "must be >= 1", self.eval_episodes)
        require_flag("concurrency", self.concurrency >= 1, "must be >= 1", self.concurrency)


def tune_space() -> dict:
    """:data:`SEARCH_SPACE` as Ray Tune distributions (Optuna samples them)."""
    from ray import tune

    space = {}
    for name, (kind, low, high) in SEARCH_SPACE.items():
        if kind == "log":
            space[name] = tune.loguniform(math.exp(low), math.exp(high))
        else:
            space[name] = tune.uniform(low, high)
    return space


def run_trial(params: dict, settings: dict) -> dict:
    """Trains and evaluates one policy with the sampled ``params``."""
    from clothlab.bench.pick import PickBench, run_pick_bench
    from clothlab.learning.train_pick import TrainPick, train_pick

    overrides = {k: float(v) for k, v in params.items() if k != "learning_rate"}
    overrides["max_episode_steps"] = int(round(overrides["max_episode_steps"]))
    out = Path(settings["trial_dir"])
    args = TrainPick(
        env=settings["env"],
        objects=settings["objects"],
        num_envs=settings["num_envs"],
        total_steps=settings["steps_per_trial"],
        max_minutes=settings["minutes_per_trial"],
        seed=settings["seed"],
        learning_rate=float(params["learning_rate"]),
        overrides=overrides,
        imitation=settings["demo_episodes"] > 0,
        demo_episodes=max(1, settings["demo_episodes"]),
        threads=1,
        out_dir=out,
        name="trial",
        progress=False,
    )
    summary = train_pick(args)
    bench = run_pick_bench(
        PickBench(
            env=settings["env"],
            objects=settings["objects"],
            policy="ppo",
            weights=Path(summary["policy"]),
            episodes=settings["eval_episodes"],
            seed=7,
            num_envs=min(settings["eval_episodes"], 25),
            progress=False,
        )
    )
    return {
        "success_rate": bench["success_rate"],
        "training_seconds": summary["training_seconds"],
        "steps": summary["steps"],
    }


def _trainable(config: dict) -> dict:
    from ray import tune

    settings = config.pop("_settings")
    settings = {**settings, "trial_dir": tune.get_context().get_trial_dir() or settings["out"]}
    return run_trial(config, settings)


def sweep_pick(args: SweepPick) -> dict:
    """Runs the sweep; returns the trials sorted by success rate."""
    try:
        import ray
        from ray import tune
        from ray.tune.search.optuna import OptunaSearch
    except ImportError as error:
        raise ImportError(
            f"`clothlab sweep` needs Ray Tune and Optuna ({error}); install them with "
            "`pip install -e '.[cluster]'`"
        ) from error
    out = args.out_dir.resolve()
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    ray.init(
        address=args.ray_address,
        num_cpus=None if args.ray_address else args.concurrency,
        include_dashboard=False,
        log_to_driver=False,
        ignore_reinit_error=True,
    )
    settings = {
        "env": args.env,
        "objects": args.objects,
        "num_envs": args.num_envs,
        "steps_per_trial": args.steps_per_trial,
        "minutes_per_trial": args.minutes_per_trial,
        "demo_episodes": args.demo_episodes,
        "eval_episodes": args.eval_episodes,
        "seed": args.seed,
        "out": str(out),
    }
    space = {**tune_space(), "_settings": settings}
    searcher = OptunaSearch(metric="success_rate", mode="max", seed=args.seed)
    tuner = tune.Tuner(
        tune.with_resources(_trainable, {"cpu": 1}),
        param_space=space,
        tune_config=tune.TuneConfig(
            search_alg=searcher, num_samples=args.trials, max_concurrent_trials=args.concurrency
        ),
        run_config=tune.RunConfig(storage_path=str(out / "ray"), name="pick", verbose=0),
    )
    grid = tuner.fit()
    trials = []
    for result in grid:
        if result.metrics is None or "success_rate" not in result.metrics:
            trials.append({"error": str(result.error)})
            continue
        params = {k: result.config[k] for k in SEARCH_SPACE}
        trials.append({**params, **{k: result.metrics[k] for k in ("success_rate", "steps")}})
        trials[-1]["training_seconds"] = result.metrics["training_seconds"]
    ray.shutdown()
    good = sorted((t for t in trials if "error" not in t), key=lambda t: -t["success_rate"])
    results = {
        "trials": good,
        "failed_trials": [t for t in trials if "error" in t],
        "seconds": time.perf_counter() - start,
        "config": {k: str(v) for k, v in asdict(args).items()},
        "search_space": {k: list(v) for k, v in SEARCH_SPACE.items()},
    }
    (out / "sweep.json").write_text(json.dumps(results, indent=1))
    _write_csv(good, out / "sweep.csv")
    if good:
        plot_parallel_coordinates(good, out / "parallel_coordinates.png")
    return results


def _write_csv(trials: list[dict], path: Path) -> None:
    columns = [*SEARCH_SPACE, "success_rate", "steps", "training_seconds"]
    lines = [",".join(columns)]
    lines += [",".join(f"{t[c]:.6g}" for c in columns) for t in trials]
    path.write_text("\n".join(lines) + "\n")


def plot_parallel_coordinates(trials: list[dict], path: Path) -> None:
    """One line per trial across the swept parameters (log axes as logs), coloured by its
    success rate (the seed's Figure 2.9)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [*SEARCH_SPACE, "success_rate"]
    values = np.array([[t[n] for n in names] for t in trials], dtype=float)
    for j, name in enumerate(names[:-1]):
        if SEARCH_SPACE[name][0] == "log":
            values[:, j] = np.log(values[:, j])
    bounds = [(SEARCH_SPACE[n][1], SEARCH_SPACE[n][2]) for n in names[:-1]] + [(0.0, 1.0)]
    low, high = np.array(bounds).T
    scaled = (values - low) / (high - low)
    fig, ax = plt.subplots(figsize=(11, 4))
    cmap = plt.get_cmap("viridis")
    for row, success in zip(scaled, values[:, -1], strict=True):
        ax.plot(range(len(names)), row, color=cmap(success), alpha=0.8)
    ax.set_xticks(range(len(names)))
    labels = [f"ln {n}" if n in SEARCH_SPACE and SEARCH_SPACE[n][0] == "log" else n for n in names]
    ax.set_xticklabels(labels, rotation=20, fontsize=7)
    ax.set_yticks([0, 1])
    ax.set_yticklabels(["low", "high"])
    ax.set_title(f"pick sweep: {len(trials)} trials, colour = success rate", fontsize=9)
    fig.colorbar(plt.cm.ScalarMappable(cmap=cmap), ax=ax, label="success rate")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sweep_cli(argv: list[str]) -> None:
    """``clothlab sweep pick ...``."""
    from rich.console import Console

    from clothlab.cli import _parse

    config = _parse({"pick": SweepPick}, argv, "clothlab sweep", "Parameter sweeps (seed 004).")
    results = sweep_pick(config)
    console = Console()
    for trial in results["trials"][:5]:
        shown = ", ".join(f"{k}={trial[k]:.3g}" for k in SEARCH_SPACE)
        console.print(f"success {trial['success_rate']:.3f}: {shown}")
    console.print(
        f"{len(results['trials'])} trials ({len(results['failed_trials'])} failed) in "
        f"{results['seconds']:.0f} s -> {config.out_dir}/sweep.json, parallel_coordinates.png"
    )
