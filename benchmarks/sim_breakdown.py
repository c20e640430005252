"""Where the solver's time goes: the cost per substep of each scene with one part switched off.

Each scene of ``sim_speed.py`` (20x20 and 32x32, one environment) runs with everything on,
then without bending, without self-contact and without strain limiting (the scenes have air
off, as MuJoCo's flex has no aerodynamics); the
difference to the full run is what that part costs (parts interact: switching one off changes
how hard the others work, so the differences need not add up). Each figure is the best of
``--repeats`` runs (CPU time per substep). ``limiter_per_substep`` says how hard the strain
limiter works with everything on: sweeps over all edges and edges corrected per substep, over
the scene and over its last half second (a cloth at rest on a table: one sweep, none).

    python benchmarks/sim_breakdown.py --repeats 10 --out benchmarks/results/sim_breakdown.json
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace

import numpy as np
import tyro

from clothlab.sim import ClothSim, SimConfig
from sim_speed import SECONDS, _spec, scene_start

VARIANTS = ("all", "no bending", "no self-contact", "no strain limiting")


@dataclass
class Args:
    """Time each scene with one solver part switched off."""

    grids: tuple[int, ...] = (20, 32)
    """Vertices per side."""
    scenes: tuple[str, ...] = ("drop", "crumple", "fold")
    """Scenes of sim_speed.py."""
    repeats: int = 3
    """Runs per variant; the fastest counts."""
    out: str | None = None
    """Also write the results as JSON to this file."""
    compression_ratio: float = 1.0
    """The cloth's ``Material.compression_ratio`` (1: the shipped spring; 0: buckles freely)."""


def _with_compression(spec, ratio: float):
    return replace(spec, material=replace(spec.material, compression_ratio=ratio))


def _variant(name: str, grid: int, ratio: float) -> tuple:
    spec, config = _with_compression(_spec(grid), ratio), SimConfig()
    if name == "no bending":
        spec = replace(spec, material=replace(spec.material, bending_stiffness=0.0))
    elif name == "no self-contact":
        config = replace(config, self_collision=False)
    elif name == "no strain limiting":
        config = replace(config, strain_limiting=0)
    return spec, config


def time_variant(scene: str, grid: int, name: str, start, ratio: float) -> float:
    """CPU seconds per substep of ``scene`` with variant ``name``."""
    spec, config = _variant(name, grid, ratio)
    sim = ClothSim(spec, 1, grippers=0, config=config)
    sim.reset(start[None])
    sim.step(1)  # compile outside the timing
    sim.reset(start[None])
    frames = int(round(SECONDS[scene] / config.frame_dt))
    began = time.process_time()
    sim.step(frames)
    return (time.process_time() - began) / (frames * config.substeps)


def limiter_work(scene: str, grid: int, start, ratio: float) -> dict:
    """The strain limiter's sweeps and edge corrections per substep (``ClothSim.limiter_work``)
    with everything on: the mean over the scene and over its last half second, and the mean
    particle speed in that half second [m/s] (0 at rest)."""
    sim = ClothSim(_with_compression(_spec(grid), ratio), 1, grippers=0)
    sim.reset(start[None])
    frames = int(round(SECONDS[scene] / sim.config.frame_dt))
    work, speeds = [], []
    for _ in range(frames):
        sim.step(1)
        work.append(sim.limiter_work[0])
        speeds.append(float(np.linalg.norm(sim.velocities[0], axis=1).mean()))
    work = np.array(work)
    half_second = int(round(0.5 / sim.config.frame_dt))
    last = work[-half_second:]
    return {
        "sweeps": round(float(work[:, 0].mean()), 2),
        "corrections": round(float(work[:, 1].mean()), 1),
        "sweeps_last_half_second": round(float(last[:, 0].mean()), 2),
        "corrections_last_half_second": round(float(last[:, 1].mean()), 1),
        "speed_last_half_second": round(float(np.mean(speeds[-half_second:])), 4),
        "edges": int(sim.mesh.edges().shape[0]),
    }


def main(args: Args) -> dict:
    from clothlab.serialization import git_revision, machine

    revision = git_revision()
    rows = []
    for grid in args.grids:
        for scene in args.scenes:
            start = scene_start(scene, grid)
            best = {name: float("inf") for name in VARIANTS}
            for _ in range(args.repeats):
                for name in VARIANTS:
                    seconds = time_variant(scene, grid, name, start, args.compression_ratio)
                    best[name] = min(best[name], seconds)
            row = {"scene": scene, "grid": grid, "us_per_substep": {}, "part_us": {}}
            for name in VARIANTS:
                row["us_per_substep"][name] = round(1e6 * best[name], 1)
                if name != "all":
                    row["part_us"][name.removeprefix("no ")] = round(
                        1e6 * (best["all"] - best[name]), 1
                    )
            row["limiter_per_substep"] = limiter_work(scene, grid, start, args.compression_ratio)
            rows.append(row)
            print(json.dumps(row), flush=True)
    report = {
        "rows": rows,
        "compression_ratio": args.compression_ratio,
        "git_revision": revision,
        "machine": machine(),
    }
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(report, handle, indent=2)
    return report


if __name__ == "__main__":
    main(tyro.cli(Args))
