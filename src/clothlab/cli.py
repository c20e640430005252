"""The ``clothlab`` command line."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import tyro

from clothlab.checks import CommandConfig


@dataclass
class Starts(CommandConfig):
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

    def validate(self) -> None:
        from clothlab.checks import require_flag
        from clothlab.scenes.generators import START_KINDS

        require_flag("kind", self.kind in START_KINDS, f"must be one of {START_KINDS}", self.kind)
        require_flag("count", self.count >= 1, "must be >= 1", self.count)
        require_flag("seed", self.seed >= 0, "must be >= 0", self.seed)


@dataclass
class Envs:
    """List the registered environments with their observation and action spaces."""


def _parse(commands: dict[str, type], argv: list[str], prog: str, description: str):
    """The config of the subcommand ``argv[0]``, parsed from the rest of ``argv``.

    The config is validated after parsing, outside the parser, so that a ``ValueError`` from
    a bad flag reaches :func:`main` and ends in one line.
    """
    from clothlab.checks import deferred_validation

    with deferred_validation():
        config = tyro.extras.subcommand_cli_from_dict(
            commands, prog=prog, description=description, args=argv
        )
    if hasattr(config, "validate"):
        config.validate()
    return config


def _demo(config) -> None:
    from clothlab.demo import print_summary, run_demo

    print_summary(config, run_demo(config))


def _envs(_: Envs) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from clothlab.tasks.registry import ENVS, make

    table = Table(title="clothlab environments")
    for column in ("id", "observation", "action", "description"):
        table.add_column(column)
    for entry in ENVS.values():
        try:
            env = make(entry.env_id)  # default settings; building an env simulates nothing
        except ImportError as error:  # an environment of an extra, e.g. [robots]
            needs = escape(str(error).split("; ")[-1])  # "install it with `pip ...`"
            table.add_row(entry.env_id, "-", "-", f"{escape(entry.description)} ({needs})")
            continue
        space = env.observation_space
        parts = space.spaces.items() if hasattr(space, "spaces") else [("vector", space)]
        observation = ", ".join(f"{k} {v.shape} {v.dtype}" for k, v in parts)
        table.add_row(entry.env_id, observation, str(env.action_space), entry.description)
        env.close()
    Console().print(table)


def _bench(args: list[str]) -> None:

    from rich.console import Console

    from clothlab.bench import load_suites
    from clothlab.serialization import write_results

    suites = load_suites()
    config = _parse(
        {name: suite.config for name, suite in suites.items()},
        args,
        "clothlab bench",
        "Benchmarks that reproduce the seed documents' tables in simulation.",
    )
    suite = next(s for s in suites.values() if isinstance(config, s.config))
    console = Console(stderr=config.json == "-")
    results = suite.run(config)
    console.print(suite.table(config, results))
    write_results(results, config.json, console)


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


def _train_keypoints(config) -> None:
    from rich.console import Console

    from clothlab.learning.train_keypoints import train_keypoints

    summary = train_keypoints(config)
    last = summary["history"][-1]
    Console().print(
        f"keypoints: {summary['train_images']} training images, validation BCE "
        f"{last.get('validation_loss', float('nan')):.4f} ({summary['seconds']:.0f} s) "
        f"-> {summary['path']}"
    )


def _train_motion(config) -> None:
    from rich.console import Console

    from clothlab.dmp.motion import train_motion

    motion = train_motion(config)
    Console().print(
        f"learned {len(motion.tp.dmps)} unfolding DMPs at distances "
        f"{motion.tp.task_parameters.tolist()} m -> {config.out}"
    )


def _train_fling(config) -> None:
    from rich.console import Console

    from clothlab.learning.train_fling import train_fling

    summary = train_fling(config)
    Console().print(
        f"{summary['regime']}: {summary['episodes']} episodes, return {summary['return']:.3f}, "
        f"coverage {summary['coverage']:.3f} in {summary['seconds']:.0f} s "
        f"-> {summary['checkpoint']}"
    )


def _train_bc(config) -> None:
    from rich.console import Console

    from clothlab.learning.train_bc import train_bc

    summary = train_bc(config)
    for m, entry in summary["models"].items():
        where = f" -> {entry['weights']}" if "weights" in entry else ""
        Console().print(
            f"M={m}: {entry['parameters']} parameters, validation NLL "
            f"{entry['validation_nll']:.3f} ({entry['seconds']:.0f} s){where}"
        )


def _train_fold(config) -> None:
    from rich.console import Console

    from clothlab.learning.train_fold import train_fold

    summary = train_fold(config)
    errors = " / ".join(f"{e:.2f}" for e in summary["validation_errors"])
    Console().print(
        f"{summary['model']}: validation error pick x / y, place x / y {errors} px "
        f"({summary['seconds']:.0f} s) -> {summary['path']}"
    )


def _train_grasp_net(config) -> None:
    from rich.console import Console

    from clothlab.learning.train_grasp_net import train_grasp_net

    summary = train_grasp_net(config)
    errors = summary["validation"]
    detail = (
        f"validation top peak within 5 px {errors['hit5']:.1%}, 10 px {errors['hit10']:.1%} "
        f"(median {errors['median_px']} px)"
        if errors
        else "no validation images"
    )
    Console().print(
        f"grasp-net: {summary['train_images']} training images, {detail} "
        f"({summary['seconds']:.0f} s) -> {summary['path']}"
    )


def _train(args: list[str]) -> None:
    from clothlab.dmp.motion import TrainMotion

    try:
        from clothlab.learning.train_bc import TrainBC
        from clothlab.learning.train_fling import TrainFling
        from clothlab.learning.train_fold import TrainFold
        from clothlab.learning.train_grasp_net import TrainGraspNet
        from clothlab.learning.train_keypoints import TrainKeypoints
        from clothlab.learning.train_motion_net import TrainMotionNet
        from clothlab.learning.train_motion_net import report as report_motion_net
        from clothlab.learning.train_pick import TrainPick, report
        from clothlab.learning.train_pick_visual import TrainPickVisual
        from clothlab.learning.train_pick_visual import report as report_visual
    except ImportError as error:  # torch is in the [learn] extra
        raise ImportError(
            f"`clothlab train` needs the learning extra ({error}); install it with "
            "`pip install -e '.[learn]'`"
        ) from error
    commands = {
        "bc": (TrainBC, _train_bc),
        "motion": (TrainMotion, _train_motion),
        "motion-net": (TrainMotionNet, report_motion_net),
        "fling": (TrainFling, _train_fling),
        "fold": (TrainFold, _train_fold),
        "grasp-net": (TrainGraspNet, _train_grasp_net),
        "keypoints": (TrainKeypoints, _train_keypoints),
        "pick": (TrainPick, report),
        "pick-visual": (TrainPickVisual, report_visual),
    }
    config = _parse(
        {name: command for name, (command, _) in commands.items()},
        args,
        "clothlab train",
        "Train the learned parts of the policies (needs the [learn] extra).",
    )
    for command, handler in commands.values():
        if type(config) is command:
            handler(config)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``clothlab``: bad input ends in one line, ``clothlab: error: ...``, and
    exit status 2 (``--debug`` shows the traceback instead)."""
    import sys

    argv = sys.argv[1:] if args is None else list(args)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        _dispatch(argv)
    except (ValueError, FileNotFoundError, ImportError, PermissionError, IsADirectoryError) as e:
        if debug:
            raise
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"clothlab: error: {message}", file=sys.stderr)
        raise SystemExit(2) from None


def _dispatch(argv: list[str]) -> None:
    from clothlab.data.record import RecordConfig
    from clothlab.demo import DemoConfig
    from clothlab.measure import Measure, run_measure

    if argv[:1] == ["bench"]:
        _bench(argv[1:])
        return
    if argv[:1] == ["train"]:
        _train(argv[1:])
        return
    if argv[:1] == ["sweep"]:
        from clothlab.sweep import sweep_cli

        sweep_cli(argv[1:])
        return
    if argv[:2] in (["record", "unfold-air"], ["record", "keypoints"]):
        from clothlab.cli_record import RECORDERS

        RECORDERS[argv[1]](argv[2:])
        return
    if argv[:1] == ["export"]:
        _export(argv[1:])
        return
    commands = {
        "demo": (DemoConfig, _demo),
        "envs": (Envs, _envs),
        "bench": (_BenchHelp, None),
        "starts": (Starts, _starts),
        "record": (RecordConfig, _record),
        "measure": (Measure, run_measure),
        "train": (_TrainHelp, None),
        "export": (_ExportHelp, None),
        "sweep": (_SweepHelp, None),
    }
    config = _parse(
        {name: command for name, (command, _) in commands.items()},
        argv,
        "clothlab",
        "clothlab: batched cloth simulation for robotic textile handling "
        "(add --debug to any command for a traceback instead of a one-line error).",
    )
    for command, handler in commands.values():
        if type(config) is command and handler is not None:
            handler(config)


def _export(args: list[str]) -> None:
    from rich.console import Console

    from clothlab.data.lerobot import ExportLeRobot, export_lerobot

    config = _parse(
        {"lerobot": ExportLeRobot},
        args,
        "clothlab export",
        "Export a clothlab dataset to another project's layout.",
    )
    summary = export_lerobot(config)
    Console().print(
        f"exported {summary['episodes']} episodes, {summary['frames']} frames "
        f"({', '.join(summary['features'])}) -> {config.out}"
    )


@dataclass
class _ExportHelp:
    """Export a dataset: `clothlab export lerobot DATASET OUT` (LeRobot v3.0 layout)."""


@dataclass
class _TrainHelp:
    """Train a learned policy: `clothlab train bc --help` lists its options."""


@dataclass
class _SweepHelp:
    """Parameter sweeps with Optuna + Ray Tune: `clothlab sweep pick --help`."""


@dataclass
class _BenchHelp:
    """Run a benchmark suite: `clothlab bench flatten --help` lists its options."""


if __name__ == "__main__":
    main()
