"""Cloth simulation speed: clothlab against MuJoCo flex on the same drop.

The drop: a 0.5 m square cloth of 0.1 kg, tilted 40 degrees, centre 0.6 m above the table,
simulated for 1 s with self-collision on, at 20x20 and 32x32 vertices. Air drag is off in
clothlab for this comparison because MuJoCo's flex has no aerodynamics: both engines simulate
the same physics. Speeds are simulated seconds per CPU second (all threads) and per wall
second; ``max_strain`` is the peak edge strain over the drop, sampled every 1/60 s.

    python benchmarks/sim_speed.py            # table
    python benchmarks/sim_speed.py --json     # one JSON object per line
"""

from __future__ import annotations

import json
import platform
import sys
import time
from dataclasses import dataclass

import numpy as np
import tyro

from clothlab.cloth import Material, build_mesh, square
from clothlab.reference.scenarios import edge_strain, tilted_drop
from clothlab.sim import ClothSim, SimConfig


@dataclass
class Args:
    """Compare clothlab and MuJoCo on the tilted drop."""

    json: bool = False
    """Print one JSON object per line instead of a table."""
    grids: tuple[int, ...] = (20, 32)
    """Vertices per side of the cloths to simulate."""
    env_counts: tuple[int, ...] = (1, 16, 64)
    """Batch sizes for clothlab (MuJoCo runs one cloth)."""
    seconds: float = 1.0
    """Simulated duration of the drop [s]."""
    mujoco: bool = True
    """Also run MuJoCo 4.0.1 (needs the mujoco extra)."""
    out: str | None = None
    """Also write all results as a JSON list to this file."""


def run_clothlab(grid: int, num_envs: int, seconds: float) -> dict:
    spec = square(0.5, grid, Material(total_mass=0.1, normal_coefficient=0.0, skin_friction=0.0))
    config = SimConfig(self_collision=True)
    sim = ClothSim(spec, num_envs, config=config, grippers=0)
    start = np.repeat(tilted_drop(sim.mesh.rest_positions)[None], num_envs, axis=0)
    sim.reset(start)
    sim.step(1)  # compile outside the timing
    sim.reset(start)
    frames = int(round(seconds / config.frame_dt))
    peak = 0.0
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(frames):
        sim.step(1)
        peak = max(peak, float(sim.peak_strain.max()))
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    simulated = frames * config.frame_dt * num_envs
    return {
        "engine": "clothlab",
        "grid": grid,
        "num_envs": num_envs,
        "self_collision": True,
        "sim_s_per_cpu_s": simulated / cpu,
        "sim_s_per_wall_s": simulated / wall,
        "max_strain": peak,
        "diverged": int(sim.diverged.sum()),
    }


def run_mujoco(grid: int, seconds: float) -> dict:
    from clothlab.reference.mujoco_flex import FlexCloth, FlexClothConfig

    mesh = build_mesh(square(0.5, grid))
    edges = mesh.edges()
    rest = np.linalg.norm(
        mesh.rest_positions[edges[:, 0]] - mesh.rest_positions[edges[:, 1]], axis=1
    )
    cloth = FlexCloth(FlexClothConfig(resolution=grid, self_collision=True))
    cloth.set_positions(tilted_drop(mesh.rest_positions))
    frames = int(round(seconds * 60))
    peak, cpu_total, wall_total = 0.0, 0.0, 0.0
    for _ in range(frames):
        cpu, wall = time.process_time(), time.perf_counter()
        cloth.step(1.0 / 60.0)
        cpu_total += time.process_time() - cpu
        wall_total += time.perf_counter() - wall
        peak = max(peak, edge_strain(cloth.positions, edges, rest))
    simulated = frames / 60.0
    return {
        "engine": "mujoco",
        "grid": grid,
        "num_envs": 1,
        "self_collision": True,
        "sim_s_per_cpu_s": simulated / cpu_total,
        "sim_s_per_wall_s": simulated / wall_total,
        "max_strain": peak,
    }


def main(args: Args) -> list[dict]:
    import numba

    machine = f"{platform.machine()} {platform.system()}, {numba.config.NUMBA_NUM_THREADS} threads"
    results: list[dict] = []

    def emit(row: dict) -> None:
        row = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}
        results.append(row)
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            print(
                f"  {row['engine']:9s} grid {row['grid']:3d}  envs {row['num_envs']:3d}  "
                f"{row['sim_s_per_cpu_s']:8.2f} sim-s/CPU-s  {row['sim_s_per_wall_s']:8.2f} "
                f"sim-s/wall-s  peak strain {100 * row['max_strain']:.2f} %",
                flush=True,
            )

    for grid in args.grids:
        reference = run_mujoco(grid, args.seconds) if args.mujoco else None
        if reference:
            emit(reference)
        one_core = None
        for num_envs in args.env_counts:
            row = run_clothlab(grid, num_envs, args.seconds)
            if num_envs == 1:
                one_core = row["sim_s_per_cpu_s"]
                if reference:
                    row["speedup_vs_mujoco"] = row["sim_s_per_cpu_s"] / reference["sim_s_per_cpu_s"]
            elif one_core:
                row["wall_throughput_vs_one_core"] = row["sim_s_per_wall_s"] / one_core
            row["machine"] = machine
            emit(row)
    if args.out:
        from clothlab.serialization import git_revision, machine

        with open(args.out, "w") as handle:
            report = {"rows": results, "git_revision": git_revision(), "machine": machine()}
            json.dump(report, handle, indent=2)
    return results


if __name__ == "__main__":
    main(tyro.cli(Args))
    sys.exit(0)
