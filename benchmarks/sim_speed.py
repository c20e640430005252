"""Cloth simulation speed: clothlab against MuJoCo flex in scenes with and without self-contact.

Scenes (a 0.5 m square cloth of 0.1 kg, the same start in both engines, air off because
MuJoCo's flex has no aerodynamics, materials matched with ``flex_material``):

* ``drop``: tilted 40 degrees, centre 0.6 m up, released, 1 s (lands flat: no self-contact);
* ``crumple``: held by one point 0.35 m up (clothlab's hanging start), released, 2 s;
* ``fold``: folded corner onto corner by a gripper in clothlab, released 1 cm up, 2 s settle.

Each JSON line reports ``scene``, ``grid``, ``engine``, sim-s per CPU-s (all threads) and per
wall-s, ``self_contacts_mean`` (active self-contact pairs per frame), ``max_strain`` (peak
edge strain, sampled every 1/60 s) and, for MuJoCo, ``mujoco_config``: ``project`` (the
reference settings of :class:`FlexClothConfig`) or ``tuned``: the cheapest solver setting
(time step, CG iterations, tolerance) of a sweep whose mean crumple coverage over three
starts lies within 0.05 of the project setting's with a peak edge strain of at most 10 %; the
sweep is printed and written too. Each row is the fastest of ``--repeats`` runs (3), the rows
of a scene taking turns.

    python benchmarks/sim_speed.py --json --out benchmarks/results/sim_speed.json
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import tyro

from clothlab.cloth import build_mesh, square
from clothlab.metrics import coverage
from clothlab.primitives import follow, lift_and_place
from clothlab.reference.mujoco_flex import FlexCloth, FlexClothConfig, flex_material
from clothlab.reference.scenarios import edge_strain, tilted_drop
from clothlab.render import Camera, Renderer
from clothlab.scenes import StartConfig, generate_starts
from clothlab.sim import ClothSim

SCENES = ("drop", "crumple", "fold")
SECONDS = {"drop": 1.0, "crumple": 2.0, "fold": 2.0}
#: Solver settings the tuning sweep tries, cheapest first: (timestep [s], iterations, tolerance).
SWEEP = [
    (0.004, 5, 1e-5),
    (0.004, 10, 1e-5),
    (0.002, 5, 1e-5),
    (0.004, 20, 1e-5),
    (0.002, 10, 1e-5),
    (0.002, 20, 1e-5),
    (0.002, 50, 1e-6),
]


@dataclass
class Args:
    """Compare clothlab and MuJoCo flex on the drop, crumple and fold scenes."""

    json: bool = False
    """Print one JSON object per line instead of a table."""
    grids: tuple[int, ...] = (20, 32)
    """Vertices per side of the cloths to simulate."""
    scenes: tuple[str, ...] = SCENES
    """Scenes to run."""
    env_counts: tuple[int, ...] = (1, 64)
    """Batch sizes for clothlab (MuJoCo runs one cloth)."""
    mujoco: bool = True
    """Also run MuJoCo 4.0.1 (needs the mujoco extra)."""
    tune_starts: int = 3
    """Crumple starts the MuJoCo tuning sweep compares coverage on."""
    repeats: int = 3
    """Runs of each row, the rows of a scene taking turns; the fastest counts (CPU and wall
    clock separately), as timings on a shared machine only ever get slower than the code is."""
    out: str | None = None
    """Also write all results as JSON to this file."""


def _flex(grid: int) -> FlexClothConfig:
    return FlexClothConfig(resolution=grid)


def _spec(grid: int):
    return square(0.5, grid, flex_material(_flex(grid)))


def scene_start(scene: str, grid: int, index: int = 0) -> np.ndarray:
    """The start positions of a scene [m], shape (P, 3)."""
    spec = _spec(grid)
    if scene == "drop":
        return tilted_drop(build_mesh(spec).rest_positions)
    if scene == "crumple":
        starts = generate_starts(
            spec, "hanging", indices=[index], config=StartConfig(hang_height=0.35)
        )
        return starts.positions[0]
    if scene == "fold":
        sim = ClothSim(spec, 1, grippers=1)
        corners = sim.mesh.corner_indices
        x = sim.positions
        tips = x[:, corners[[2]]]
        sim.teleport_grippers(tips)
        sim.close_grippers()
        goal = x[:, corners[[0]]].copy()
        goal[..., 2] += 0.01
        follow(sim, lift_and_place(tips, goal, 0.15, 60))
        return sim.positions[0]
    raise ValueError(f"unknown scene {scene!r}; choose from {SCENES}")


def run_clothlab(scene: str, grid: int, num_envs: int, start: np.ndarray) -> dict:
    sim = ClothSim(_spec(grid), num_envs, grippers=0)
    starts = np.repeat(start[None], num_envs, axis=0)
    sim.reset(starts)
    sim.step(1)  # compile outside the timing
    sim.reset(starts)
    frames = int(round(SECONDS[scene] / sim.config.frame_dt))
    peak, contacts = 0.0, []
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(frames):
        sim.step(1)
        peak = max(peak, float(sim.peak_strain.max()))
        contacts.append(float(sim.self_contacts.mean()))
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    simulated = frames * sim.config.frame_dt * num_envs
    return {
        "scene": scene,
        "engine": "clothlab",
        "grid": grid,
        "num_envs": num_envs,
        "sim_s_per_cpu_s": simulated / cpu,
        "sim_s_per_wall_s": simulated / wall,
        "self_contacts_mean": float(np.mean(contacts)),
        "max_strain": peak,
        "diverged": int(sim.diverged.sum()),
    }


def interleaved_best(repeats: int, runs: list) -> list[dict]:
    """Each of ``runs`` (functions that time one row) ``repeats`` times, taking turns, so that
    a slow spell of a shared machine slows every engine alike: per run the last row, with the
    highest throughputs of all its repeats."""
    best: list[dict | None] = [None] * len(runs)
    for _ in range(max(1, repeats)):
        for index, run in enumerate(runs):
            row = run()
            if best[index] is not None:
                for key in ("sim_s_per_cpu_s", "sim_s_per_wall_s"):
                    row[key] = max(row[key], best[index][key])
            best[index] = row
    return best


def run_mujoco(scene: str, grid: int, start: np.ndarray, config: FlexClothConfig) -> dict:
    mesh = build_mesh(square(0.5, grid))
    edges = mesh.edges()
    rest = np.linalg.norm(
        mesh.rest_positions[edges[:, 0]] - mesh.rest_positions[edges[:, 1]], axis=1
    )
    cloth = FlexCloth(config)
    cloth.set_positions(start)
    frames = int(round(SECONDS[scene] * 60))
    peak, cpu_total, wall_total, contacts = 0.0, 0.0, 0.0, []
    for _ in range(frames):
        cpu, wall = time.process_time(), time.perf_counter()
        cloth.step(1.0 / 60.0)
        cpu_total += time.process_time() - cpu
        wall_total += time.perf_counter() - wall
        peak = max(peak, edge_strain(cloth.positions, edges, rest))
        contacts.append(cloth.self_contacts)
    simulated = frames / 60.0
    return {
        "scene": scene,
        "engine": "mujoco",
        "grid": grid,
        "num_envs": 1,
        "sim_s_per_cpu_s": simulated / cpu_total,
        "sim_s_per_wall_s": simulated / wall_total,
        "self_contacts_mean": float(np.mean(contacts)),
        "max_strain": peak,
        "timestep": config.timestep,
        "iterations": config.iterations,
        "tolerance": config.tolerance,
    }


def crumple_coverage(
    grid: int, config: FlexClothConfig, starts: list[np.ndarray]
) -> tuple[float, float]:
    """Mean final coverage of MuJoCo crumples from ``starts`` and their peak edge strain."""
    mesh = build_mesh(square(0.5, grid))
    edges = mesh.edges()
    rest = np.linalg.norm(
        mesh.rest_positions[edges[:, 0]] - mesh.rest_positions[edges[:, 1]], axis=1
    )
    camera = Camera.top_down(resolution=256, extent=1.0)
    renderer = Renderer(camera, mesh)
    values, peak = [], 0.0
    for start in starts:
        cloth = FlexCloth(config)
        cloth.set_positions(start)
        for _ in range(int(round(SECONDS["crumple"] * 60))):
            cloth.step(1.0 / 60.0)
            peak = max(peak, edge_strain(cloth.positions, edges, rest))
        mask = renderer.render(cloth.positions[None]).mask
        values.append(float(coverage(mask, mesh.area, camera=camera)[0]))
    return float(np.mean(values)), peak


def _setting(config: FlexClothConfig) -> str:
    return (
        f"timestep {config.timestep}, {config.iterations} iterations, "
        f"tolerance {config.tolerance:g}"
    )


def tune_mujoco(grid: int, num_starts: int, report) -> tuple[FlexClothConfig, list[dict]]:
    """The cheapest setting of ``SWEEP`` whose crumple coverage is within 0.05 of the project
    setting's and whose crumples stay physical (peak edge strain at most 10 %, the level
    clothlab flags; a setting that is cheap because it lets the cloth blow up is no match);
    the project setting if none is."""
    starts = [scene_start("crumple", grid, k) for k in range(num_starts)]
    project = _flex(grid)
    reference, reference_strain = crumple_coverage(grid, project, starts)
    rows = [
        {"grid": grid, "setting": "project", "coverage": reference, "max_strain": reference_strain}
    ]
    report(rows[-1])
    for timestep, iterations, tolerance in SWEEP:
        config = replace(project, timestep=timestep, iterations=iterations, tolerance=tolerance)
        try:
            value, strain = crumple_coverage(grid, config, starts)
        except Exception as error:  # mujoco.FatalError: an unstable or overflowing setting
            row = {"grid": grid, "setting": _setting(config), "failed": str(error)}
            rows.append(row)
            report({**row, "coverage": float("nan")})
            continue
        row = {
            "grid": grid,
            "setting": _setting(config),
            "coverage": value,
            "max_strain": strain,
            "match": abs(value - reference) <= 0.05 and strain <= 0.10,
        }
        rows.append(row)
        report(row)
        if row["match"]:
            return config, rows
    return project, rows


def main(args: Args) -> dict:
    import numba

    from clothlab.serialization import git_revision
    from clothlab.serialization import machine as machine_info

    revision = git_revision()  # the code that runs, before anything can change under it
    machine = f"{numba.config.NUMBA_NUM_THREADS} threads"
    results: list[dict] = []
    sweep: list[dict] = []

    def emit(row: dict) -> None:
        row = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}
        results.append(row)
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            extra = f" ({row['mujoco_config']})" if "mujoco_config" in row else ""
            print(
                f"  {row['scene']:8s} {row['engine']:9s}{extra:10s} grid {row['grid']:3d}  "
                f"envs {row['num_envs']:3d}  {row['sim_s_per_cpu_s']:8.2f} sim-s/CPU-s  "
                f"{row['sim_s_per_wall_s']:8.2f} sim-s/wall-s  contacts "
                f"{row['self_contacts_mean']:7.1f}  peak strain {100 * row['max_strain']:.2f} %",
                flush=True,
            )

    def report(row: dict) -> None:
        sweep.append(row)
        if not args.json:
            print(
                f"  tuning grid {row['grid']}: {row['setting']}: coverage "
                f"{row['coverage']:.3f}, peak strain {100 * row.get('max_strain', 0.0):.1f} %",
                flush=True,
            )

    for grid in args.grids:
        tuned = tune_mujoco(grid, args.tune_starts, report)[0] if args.mujoco else None
        for scene in args.scenes:
            start = scene_start(scene, grid)
            # (label, batch size, run): every row of the scene, in table order
            runs = []
            if args.mujoco:
                for label, config in (("project", _flex(grid)), ("tuned", tuned)):
                    runs.append((label, 1, partial(run_mujoco, scene, grid, start, config)))
            for num_envs in args.env_counts:
                runs.append((None, num_envs, partial(run_clothlab, scene, grid, num_envs, start)))
            rows = interleaved_best(args.repeats, [run for _, _, run in runs])
            references, one_core = {}, None
            for (label, num_envs, _), row in zip(runs, rows, strict=True):
                if label is not None:
                    row["mujoco_config"] = label
                    references[label] = row["sim_s_per_cpu_s"]
                elif num_envs == 1:
                    one_core = row["sim_s_per_cpu_s"]
                    for name, value in references.items():
                        row[f"speedup_vs_mujoco_{name}"] = row["sim_s_per_cpu_s"] / value
                elif one_core:
                    row["wall_throughput_vs_one_core"] = row["sim_s_per_wall_s"] / one_core
                if label is None:
                    row["machine"] = machine
                emit(row)
    report_json = {"rows": results, "mujoco_tuning": sweep}
    if args.out:
        with open(args.out, "w") as handle:
            report_json.update(git_revision=revision, machine=machine_info())
            json.dump(report_json, handle, indent=2)
    return report_json


if __name__ == "__main__":
    main(tyro.cli(Args))
    sys.exit(0)
