"""One fold arc on each of seed 003's 12 towels: how cleanly the simulator folds them in half.

Each towel lies flat; two grippers take the corners of its far short edge, carry them over the
middle with :func:`clothlab.primitives.fold_arc` (the seed's arc: rotation about the fold line,
ending 4 cm up) at a mean speed of ``--speed`` (0.2 m/s: 3.9 s for a towel 0.5 m long), lower
them 3.5 cm onto the stack (:func:`clothlab.primitives.fold_retreat` with no horizontal move)
and let go; 1 s to settle. Reported per towel: exact coverage (0.5 for a perfect fold),
``drag`` (how far the lower layer's corners moved) and
``alignment`` (distance between each folded corner and the corner below it), both [m].

    python benchmarks/towel_fold_arcs.py --json benchmarks/results/towel_fold_arcs.json
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import tyro

from clothlab.cloth.towels import TOWELS
from clothlab.metrics import exact_coverage
from clothlab.primitives import arc_duration, fold_arc, fold_retreat, follow
from clothlab.sim import ClothSim


@dataclass
class Args:
    """Fold each towel of the set in half with one arc and measure the fold."""

    speed: float = 0.2
    """Mean speed of the grippers along the arc [m/s]."""
    json: str | None = None
    """Also write the results as JSON to this file."""


def fold_once(spec, speed: float) -> dict:
    sim = ClothSim(spec, grippers=2)
    corners = sim.mesh.corner_indices
    x = sim.positions[0]
    far, near = x[corners[[3, 2]]], x[corners[[0, 1]], :2].copy()
    sim.teleport_grippers(far[None])
    held = sim.close_grippers()[0]
    line = (np.array([0.0, 0.0, far[0, 2]]), np.array([1.0, 0.0, 0.0]))
    seconds = arc_duration(far, *line, speed=speed)
    path = fold_arc(far, *line, num_frames=max(1, round(seconds / sim.config.frame_dt)))
    follow(sim, path[:, None])
    follow(sim, fold_retreat(path[-1], *line, 0.0, 30, lower=0.035)[:, None])
    sim.open_grippers()
    sim.step(60)
    x = sim.positions[0]
    return {
        "arc_seconds": seconds,
        "coverage": float(exact_coverage(x, sim.mesh.triangles, sim.mesh.area)),
        "drag": float(np.linalg.norm(x[corners[[0, 1]], :2] - near, axis=1).max()),
        "alignment": float(
            np.linalg.norm(x[corners[[3, 2]], :2] - x[corners[[0, 1]], :2], axis=1).max()
        ),
        "grasped": held.tolist(),
        "diverged": bool(sim.diverged[0]),
    }


def main(args: Args) -> dict:
    from clothlab.serialization import git_revision, machine

    rows = []
    for towel in TOWELS:
        row = {"towel": towel.name, **fold_once(towel.spec(), args.speed)}
        rows.append(row)
        print(
            f"{towel.name:22s} coverage {row['coverage']:.3f}  drag {100 * row['drag']:5.1f} cm"
            f"  alignment {100 * row['alignment']:5.1f} cm",
            flush=True,
        )
    report = {
        "rows": rows,
        "speed": args.speed,
        "git_revision": git_revision(),
        "machine": machine(),
    }
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(report, handle, indent=2)
    return report


if __name__ == "__main__":
    main(tyro.cli(Args))
