"""The engine's physics checks in physical units, each next to what physics predicts.

* thin layers: the gap of a towel folded in half, the height of a towel folded twice;
* presses: a box pressed onto a flat cloth to 1 mm and onto a fold to 2 mm above the table
  (particles below the table, inside the box, layer crossings);
* bending: the textile cantilever test (ASTM D1388, Peirce's bending length) for two presets
  at two resolutions;
* air: the terminal velocity of a sheet falling flat, the glide ratio of a sheet launched on
  its steady glide path;
* at rest: the particle speeds of a crumpled pile and of a drape on a sphere after they have
  settled (a cloth at rest must not vibrate), and the CPU time of the drape over that of a
  cloth at rest on the table.

Tests (``tests/test_thin_layers.py``) assert the same quantities; this prints and writes them.

    python benchmarks/physics_checks.py --out benchmarks/results/physics_checks.json
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from clothlab.cloth import MATERIALS, square  # noqa: E402
from clothlab.reference.physics import cantilever, glide, terminal_velocity  # noqa: E402
from clothlab.sim import Box, ClothSim, Sphere  # noqa: E402
from test_physics import fold_in_half, layer_gap  # noqa: E402
from test_thin_layers import _fold_stack_twice  # noqa: E402


@dataclass
class Args:
    """Run the physics checks."""

    out: str | None = None
    """Also write the results as JSON to this file."""


def fold_checks() -> list[dict]:
    sim = ClothSim(square(0.4, 15), grippers=2)
    fold_in_half(sim)
    rest, x = sim.mesh.rest_positions, sim.positions[0]
    gap = layer_gap(x, rest[:, 1] > 0.08, rest[:, 1] < -0.08)
    rows = [
        {
            "check": "two-layer fold: gap between the layers",
            "measured": float(np.median(gap)),
            "max": float(gap.max()),
            "expected": "thickness 3 mm (target <= 5 mm)",
            "unit": "m",
        }
    ]
    sim = ClothSim(square(0.4, 15), grippers=2)
    _fold_stack_twice(sim)
    x = sim.positions[0]
    cells: dict[tuple[int, int], float] = {}
    for key, z in zip(map(tuple, np.floor(x[:, :2] / 0.025).astype(int)), x[:, 2], strict=True):
        cells[key] = max(cells.get(key, -1.0), z)
    rows.append(
        {
            "check": "four-layer stack (folded twice): height",
            "measured": float(np.median(list(cells.values()))) + 0.5 * sim.thickness[0],
            "max": float(x[:, 2].max()) + 0.5 * sim.thickness[0],
            "expected": "4 x 3 mm = 12 mm (target <= 15 mm); max: crease loops",
            "unit": "m",
        }
    )
    return rows


def press_checks() -> list[dict]:
    rows = []
    for layers, bottom in ((1, 0.001), (2, 0.002)):
        box = Box(half_extents=(0.08, 0.08, 0.02), position=(0.0, 0.0, 0.2))
        sim = ClothSim(square(0.4, 15), grippers=2, colliders=[box])
        if layers == 2:
            fold_in_half(sim)
        centre = sim.positions[0].mean(axis=0)
        start, end = np.array([*centre[:2], 0.1]), np.array([*centre[:2], bottom + 0.02])
        crossings = 0
        for k in range(60):
            sim.set_collider_targets((start + (end - start) * (k + 1) / 60)[None, None])
            sim.step(1)
            crossings = max(crossings, int(sim.layer_crossings[0]))
        sim.step(20)
        x = sim.positions[0]
        rows.append(
            {
                "check": f"box pressed onto {layers} layer(s) to {1000 * bottom:.0f} mm",
                "below_table": int(np.sum(x[:, 2] < sim.table_heights[0])),
                "max_penetration": float(sim.max_penetration[0]),
                "layer_crossings": crossings,
                "diverged": bool(sim.diverged[0]),
                "expected": "0 below the table, 0 inside the box, 0 crossings",
            }
        )
    return rows


def material_checks() -> list[dict]:
    rows = []
    for preset in ("cotton-towel", "denim"):
        for resolution in (20, 40):
            result = cantilever(MATERIALS[preset], resolution)
            rows.append(
                {
                    "check": f"cantilever, {preset}, {resolution}x{resolution}",
                    "measured": result.measured,
                    "expected": result.expected,
                    "relative_error": result.relative_error,
                    "unit": "m",
                }
            )
    for result in (terminal_velocity(MATERIALS["cotton-towel"]), glide(MATERIALS["cotton-towel"])):
        rows.append(
            {
                "check": result.name,
                "measured": float(result.measured),
                "expected": result.expected,
                "relative_error": float(result.relative_error),
                "unit": result.unit,
            }
        )
    return rows


def resting_speeds() -> list[dict]:
    """Mean and 99th-percentile particle speed over 1 s after 2 s of settling, and the net
    drift over that second: speed without drift is vibration."""
    from sim_speed import _spec, scene_start

    crumple = ClothSim(_spec(20), grippers=0)
    crumple.reset(scene_start("crumple", 20)[None])
    drape = ClothSim(square(0.4, 15), grippers=0, colliders=[Sphere(0.1, (0.0, 0.0, 0.1))])
    drape.reset(drape.flat_positions(height=0.3))
    rows = []
    for label, sim in (("crumpled pile (20x20)", crumple), ("drape on a sphere", drape)):
        sim.step(120)
        start, speeds = sim.positions[0].copy(), []
        for _ in range(60):
            sim.step(1)
            speeds.append(np.linalg.norm(sim.velocities[0], axis=1))
        speeds = np.concatenate(speeds)
        rows.append(
            {
                "check": f"speed at rest: {label}",
                "measured": float(speeds.mean()),
                "p99": float(np.percentile(speeds, 99)),
                "drift": float(np.linalg.norm(sim.positions[0] - start, axis=1).mean()),
                "expected": "0 at rest (mean particle speed over 1 s after 2 s of settling)",
                "unit": "m/s at rest",
            }
        )
    return rows


def rest_cost() -> dict:
    """CPU seconds per simulated second of a draped cloth over a cloth at rest on the table,
    and the strain limiter's sweeps and edge corrections per substep in the last frame."""
    spec = square(0.4, 15)
    costs, work = {}, {}
    for label, colliders in (("table", []), ("sphere", [Sphere(0.1, (0.0, 0.0, 0.1))])):
        sim = ClothSim(spec, grippers=0, colliders=colliders)
        sim.reset(sim.flat_positions(height=0.3 if colliders else None))
        sim.step(120)  # settle
        start = time.process_time()
        sim.step(120)
        costs[label] = (time.process_time() - start) / 2.0
        sweeps, corrections = sim.limiter_work[0]
        work[label] = {"sweeps": float(sweeps), "corrections": float(corrections)}
    return {
        "check": "CPU cost of a cloth at rest: draped on a sphere / on the table",
        "measured": costs["sphere"] / costs["table"],
        "expected": "target <= 1.5",
        "unit": "",
        "limiter_per_substep": work,
    }


def main(args: Args) -> dict:
    from clothlab.serialization import git_revision, machine

    revision = git_revision()
    rows = fold_checks() + press_checks() + material_checks() + resting_speeds() + [rest_cost()]
    for row in rows:
        print(json.dumps(row), flush=True)
    report = {"rows": rows, "git_revision": revision, "machine": machine()}
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(report, handle, indent=2)
    return report


if __name__ == "__main__":
    main(tyro.cli(Args))
