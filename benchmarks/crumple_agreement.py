"""Cross-engine check: final coverage of crumpled drops in clothlab and MuJoCo flex.

Each start is a 20x20, 0.5 m, 0.1 kg cloth held by one random point 0.35 m above the table,
taken from clothlab's "hanging" generator; both engines release it from exactly the same
vertex positions and let it settle for 2 s. Coverage is measured by the same top-down camera.
Air drag is off (MuJoCo's flex has none).

    python benchmarks/crumple_agreement.py --json
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import tyro

from clothlab.cloth import build_mesh, square
from clothlab.metrics import coverage
from clothlab.reference.mujoco_flex import FlexCloth, FlexClothConfig, flex_material
from clothlab.render import Camera, Renderer
from clothlab.scenes import StartConfig, generate_starts
from clothlab.sim import ClothSim


@dataclass
class Args:
    """Compare final coverage of crumpled drops between the engines."""

    starts: int = 8
    """Number of different starts."""
    seed: int = 0
    """Seed of the start set."""
    settle_seconds: float = 2.0
    """Time after release [s]."""
    json: bool = False
    """Print one JSON object per line."""


def compare(args: Args) -> list[dict]:
    spec = square(0.5, 20, flex_material(FlexClothConfig(resolution=20)))
    mesh = build_mesh(spec)
    starts = generate_starts(
        spec,
        "hanging",
        args.starts,
        args.seed,
        config=StartConfig(hang_height=0.35, settle_seconds=1.0),
    )
    camera = Camera.top_down(resolution=128, extent=1.0)
    renderer = Renderer(camera, mesh)
    sim = ClothSim(spec, args.starts, grippers=0)
    sim.reset(starts.positions)
    sim.step(int(round(args.settle_seconds * 60)))
    ours = coverage(renderer.render(sim.positions).mask, mesh.area, camera=camera)
    rows = []
    for k in range(args.starts):
        flex = FlexCloth(FlexClothConfig(resolution=20))
        flex.set_positions(starts.positions[k])
        flex.step(args.settle_seconds)
        theirs = float(
            coverage(renderer.render(flex.positions[None]).mask, mesh.area, camera=camera)[0]
        )
        rows.append(
            {
                "start": k,
                "coverage_clothlab": round(float(ours[k]), 4),
                "coverage_mujoco": round(theirs, 4),
                "difference": round(abs(float(ours[k]) - theirs), 4),
            }
        )
    return rows


def summarize(rows: list[dict]) -> dict:
    ours = np.array([row["coverage_clothlab"] for row in rows])
    theirs = np.array([row["coverage_mujoco"] for row in rows])
    return {
        "mean_clothlab": round(float(ours.mean()), 4),
        "mean_mujoco": round(float(theirs.mean()), 4),
        "mean_abs_difference": round(float(np.abs(ours - theirs).mean()), 4),
        "within_0.1": int(np.sum(np.abs(ours - theirs) <= 0.1)),
    }


if __name__ == "__main__":
    args = tyro.cli(Args)
    rows = compare(args)
    for row in rows:
        print(
            json.dumps(row)
            if args.json
            else f"start {row['start']}: clothlab {row['coverage_clothlab']:.3f}  "
            f"mujoco {row['coverage_mujoco']:.3f}  |diff| {row['difference']:.3f}"
        )
    summary = summarize(rows)
    print(
        json.dumps(summary)
        if args.json
        else f"mean coverage: clothlab {summary['mean_clothlab']:.3f}, mujoco "
        f"{summary['mean_mujoco']:.3f}; mean |diff| {summary['mean_abs_difference']:.3f}; "
        f"{summary['within_0.1']} of {len(rows)} starts within 0.1"
    )
