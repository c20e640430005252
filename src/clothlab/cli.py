"""The ``clothlab`` command line."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import tyro


@dataclass
class Starts:
    """Generate (or load from the cache) a set of initial states and print their coverage."""

    kind: str = "wrapped"
    """flat, crumpled, wrapped, folded or hanging."""
    cloth: str = "square-0.5"
    """A cloth from the registry: square-0.5, square-0.35, towel-0.5x0.7, pentagon-0.35, tshirt."""
    count: int = 20
    """Number of starts."""
    seed: int = 0
    """Seed of the set; start i depends only on (seed, i)."""
    cache: Path | None = None
    """Cache directory (default: $CLOTHLAB_CACHE or ~/.cache/clothlab)."""


@dataclass
class Envs:
    """List the registered environments with their observation and action spaces."""


def _demo(config) -> None:
    from rich.console import Console

    from clothlab.demo import run_demo

    summary = run_demo(config)
    console = Console()
    console.print(
        f"{summary['policy']} flattened a {summary['init']} {summary['cloth']}: coverage "
        f"{summary['initial_coverage']:.3f} -> [bold]{summary['final_coverage']:.3f}[/bold] in "
        f"{summary['actions']} actions"
    )
    if "fling" in summary:
        console.print(
            f"the fling policy spread a {summary['fling']['cloth_length']:.2f} m cloth to coverage "
            f"[bold]{summary['fling']['coverage']:.3f}[/bold]"
        )
    names = ["demo.gif", "steps.png", "coverage.png", "report.html", "metrics.json"]
    for name in names + (["fling.gif"] if "fling" in summary else []):
        console.print(f"  wrote {config.out / name}")


def _envs(_: Envs) -> None:
    from rich.console import Console
    from rich.table import Table

    from clothlab.tasks.registry import ENVS, make

    table = Table(title="clothlab environments")
    for column in ("id", "observation", "action", "description"):
        table.add_column(column)
    for entry in ENVS.values():
        env = make(entry.env_id)  # default settings; building an env simulates nothing
        space = env.observation_space
        parts = space.spaces.items() if hasattr(space, "spaces") else [("vector", space)]
        observation = ", ".join(f"{k} {v.shape} {v.dtype}" for k, v in parts)
        table.add_row(entry.env_id, observation, str(env.action_space), entry.description)
        env.close()
    Console().print(table)


def _bench(args: list[str]) -> None:
    import json
    import sys

    from rich.console import Console
    from rich.table import Table

    from clothlab.bench.flatten import FlattenBench, run_flatten_bench
    from clothlab.bench.fling import FlingBench, run_fling_bench

    config = tyro.extras.subcommand_cli_from_dict(
        {"flatten": FlattenBench, "fling": FlingBench},
        prog="clothlab bench",
        description="Benchmarks that reproduce the seed documents' tables in simulation.",
        args=args,
    )
    console = Console(stderr=config.json == "-")
    if isinstance(config, FlingBench):
        results = run_fling_bench(config)
        table = Table(
            title=f"fling: {config.policy} on {config.episodes} cloths of 0.45-0.7 m from seed "
            f"{config.seed}"
        )
        columns = ("coverage", "> 80 %", "r_area", "r_height", "r_corner-x", "r_direction")
        for column in columns:
            table.add_column(column)
        table.add_row(
            f"{results['coverage_mean']:.3f} ± {results['coverage_std']:.3f}",
            f"{results['frac_over_80']:.1%}",
            *(
                f"{results[f'{k}_mean']:.2f} ± {results[f'{k}_std']:.2f}"
                for k in ("area", "height", "corner_x", "direction")
            ),
        )
    else:
        results = run_flatten_bench(config)
        table = Table(
            title=f"flatten: {config.policy} on {config.init} {config.cloth}, "
            f"{config.episodes} episodes from seed {config.seed}"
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
    console.print(table)
    if config.json == "-":
        json.dump(results, sys.stdout, indent=2)
        sys.stdout.write("\n")
    elif config.json:
        Path(config.json).write_text(json.dumps(results, indent=2))
        console.print(f"wrote {config.json}")


def _starts(args: Starts) -> None:
    import numpy as np
    from rich.console import Console

    from clothlab.cloth import build_mesh, make_cloth
    from clothlab.metrics import coverage
    from clothlab.render import Camera, Renderer
    from clothlab.scenes import load_starts

    spec = make_cloth(args.cloth)
    starts = load_starts(spec, args.kind, args.count, args.seed, directory=args.cache)
    mesh = build_mesh(spec)
    camera = Camera.top_down(resolution=128, extent=2.0 * np.sqrt(mesh.area) + 0.3)
    values = coverage(
        Renderer(camera, mesh).render(starts.positions).mask, mesh.area, camera=camera
    )
    Console().print(
        f"{len(starts)} {args.kind} starts of {args.cloth}: coverage "
        f"{values.mean():.3f} ± {values.std():.3f} (min {values.min():.3f}, "
        f"max {values.max():.3f})"
    )


def _record(config) -> None:
    from rich.console import Console

    from clothlab.data.record import record

    summary = record(config)
    Console().print(
        f"recorded {summary['episodes']} episodes, {summary['states']} labelled states "
        f"(final coverage {summary['coverage_mean']:.3f}) in {summary['wall_seconds']:.0f} s "
        f"-> {summary['out']}"
    )


def _train(args: list[str]) -> None:
    from rich.console import Console

    from clothlab.dmp.motion import TrainMotion, train_motion

    try:
        from clothlab.learning.train_bc import TrainBC, train_bc
        from clothlab.learning.train_fling import TrainFling, train_fling
    except ImportError as error:  # torch is in the [learn] extra
        raise SystemExit(
            f"`clothlab train` needs the learning extra ({error}); install it with "
            "`pip install -e '.[learn]'`"
        ) from error
    config = tyro.extras.subcommand_cli_from_dict(
        {"bc": TrainBC, "motion": TrainMotion, "fling": TrainFling},
        prog="clothlab train",
        description="Train the learned parts of the policies (needs the [learn] extra).",
        args=args,
    )
    console = Console()
    if isinstance(config, TrainMotion):
        motion = train_motion(config)
        console.print(
            f"learned {len(motion.tp.dmps)} unfolding DMPs at distances "
            f"{motion.tp.task_parameters.tolist()} m -> {config.out}"
        )
        return
    if isinstance(config, TrainFling):
        summary = train_fling(config)
        console.print(
            f"{summary['regime']}: {summary['episodes']} episodes, return {summary['return']:.3f}, "
            f"coverage {summary['coverage']:.3f} in {summary['seconds']:.0f} s "
            f"-> {summary['checkpoint']}"
        )
        return
    summary = train_bc(config)
    for m, entry in summary["models"].items():
        where = f" -> {entry['weights']}" if "weights" in entry else ""
        console.print(
            f"M={m}: {entry['parameters']} parameters, validation NLL "
            f"{entry['validation_nll']:.3f} ({entry['seconds']:.0f} s){where}"
        )


def main(args: list[str] | None = None) -> None:
    """Entry point of ``clothlab``."""
    import sys

    from clothlab.data.record import RecordConfig
    from clothlab.demo import DemoConfig

    argv = sys.argv[1:] if args is None else list(args)
    if argv[:1] == ["bench"]:
        _bench(argv[1:])
        return
    if argv[:1] == ["train"]:
        _train(argv[1:])
        return
    config = tyro.extras.subcommand_cli_from_dict(
        {
            "demo": DemoConfig,
            "envs": Envs,
            "bench": _BenchHelp,
            "starts": Starts,
            "record": RecordConfig,
            "train": _TrainHelp,
        },
        prog="clothlab",
        description="clothlab: batched cloth simulation for robotic textile handling.",
        args=argv,
    )
    if isinstance(config, DemoConfig):
        _demo(config)
    elif isinstance(config, Envs):
        _envs(config)
    elif isinstance(config, Starts):
        _starts(config)
    elif isinstance(config, RecordConfig):
        _record(config)


@dataclass
class _TrainHelp:
    """Train a learned policy: `clothlab train bc --help` lists its options."""


@dataclass
class _BenchHelp:
    """Run a benchmark suite: `clothlab bench flatten --help` lists its options."""


if __name__ == "__main__":
    main()
