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


def _demo(config) -> None:
    from rich.console import Console
    from rich.table import Table

    from clothlab.demo import run_demo

    console = Console()
    summary = run_demo(config)
    table = Table(title="clothlab demo: drop and two folds")
    for column in ("stage", "coverage", "rectangularity", "mean layers", "max edge strain"):
        table.add_column(column)
    for stage in summary["stages"]:
        table.add_row(
            stage["stage"],
            f"{stage['coverage']:.3f}",
            f"{stage['rectangularity']:.3f}",
            f"{stage['mean_layers']:.2f}",
            f"{100 * stage['max_edge_strain']:.2f} %",
        )
    console.print(table)
    console.print(f"wrote {config.out}/demo.gif, final_*.png and metrics.json")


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


def main(args: list[str] | None = None) -> None:
    """Entry point of ``clothlab``."""
    from clothlab.demo import DemoConfig

    config = tyro.extras.subcommand_cli_from_dict(
        {"demo": DemoConfig, "starts": Starts},
        prog="clothlab",
        description="clothlab: batched cloth simulation for robotic textile handling.",
        args=args,
    )
    if isinstance(config, DemoConfig):
        _demo(config)
    else:
        _starts(config)


if __name__ == "__main__":
    main()
