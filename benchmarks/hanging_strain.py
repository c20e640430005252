"""Peak edge strain of a towel hanging from one corner, at three mesh resolutions: why the
towel pipeline's meshes have 2.5 cm between vertices (``PIPELINE_SPACING``).

The 50 x 50 cm towel of seed 003's set hangs flat from one corner for 2 s; reported per
vertex spacing: particles, peak edge strain and the holding gripper's vertical force against
the towel's weight.

    python benchmarks/hanging_strain.py --json benchmarks/results/hanging_strain.json
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import tyro

from clothlab.cloth.towels import towel
from clothlab.sim import ClothSim


@dataclass
class Args:
    """Hang the 50 x 50 cm towel from a corner at several vertex spacings."""

    spacings: tuple[float, ...] = (0.035, 0.025, 0.015)
    """Vertex spacings [m]."""
    json: str | None = None
    """Also write the results as JSON to this file."""


def hang(spacing: float) -> dict:
    spec = towel("towel-50x50").spec(spacing)
    sim = ClothSim(spec, grippers=1)
    rest, corners = sim.mesh.rest_positions, sim.mesh.corner_indices
    offset = rest - rest[corners[0]]
    diagonal = (rest[corners[2]] - rest[corners[0]]) / np.linalg.norm(
        rest[corners[2]] - rest[corners[0]]
    )
    down = offset @ diagonal
    side = offset @ np.array([-diagonal[1], diagonal[0]])
    hanging = np.column_stack([side, 0.002 * np.sin(7 * down), 1.5 - down])
    sim.reset(hanging[None])
    grippers = sim.gripper_positions
    grippers[0, 0] = hanging[corners[0]]
    sim.teleport_grippers(grippers)
    sim.close_grippers([0])
    sim.step(120)
    weight = float(sim.flat_areas[0]) * spec.material.areal_density * 9.81
    return {
        "spacing": spacing,
        "particles": sim.num_particles,
        "peak_strain": float(sim.peak_strain[0]),
        "holding_force": float(-sim.gripper_forces[0, 0, 2]),
        "weight": weight,
    }


def main(args: Args) -> dict:
    from clothlab.serialization import git_revision, machine

    rows = []
    for spacing in args.spacings:
        rows.append(hang(spacing))
        row = rows[-1]
        print(
            f"spacing {100 * spacing:.1f} cm: {row['particles']} particles, peak strain "
            f"{100 * row['peak_strain']:.1f} %, holding {row['holding_force']:.3f} N "
            f"(weight {row['weight']:.3f} N)",
            flush=True,
        )
    report = {"rows": rows, "git_revision": git_revision(), "machine": machine()}
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(report, handle, indent=2)
    return report


if __name__ == "__main__":
    main(tyro.cli(Args))
