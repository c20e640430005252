"""``clothlab record unfold-air``: the grasp-point network's dataset, rendered from simulation.

Each state is a trial of ``clothlab/UnfoldAir-v0`` on a *seen* item (the unseen half never
enters the dataset) after the scripted highest/lowest-point grasps and the swing-out. Its
labels are measured, not drawn: up to ``candidates`` edge grasps are tried in simulation
(:mod:`clothlab.tasks.unfold_air_grasps`), and each one's stretched coverage and grasp
success is stored with its TCP pose. The state is rendered ``renders`` times with random
cloth appearance (colours, patterns, table colour: domain randomization); training adds random
backgrounds and camera jitter on top (:mod:`clothlab.learning.grasp_net`).

Files: ``<out>/<garment>_<first seed>.npz``, one per batch, so a killed recording keeps what
it finished; ``meta.json`` holds the settings.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.checks import CommandConfig, require_flag
from clothlab.serialization import jsonable

#: First episode seed of recordings (benchmarks use seeds below 2**30; see bench.unfold_air).
RECORD_SEED = 1 << 30


@dataclass
class RecordUnfoldAir(CommandConfig):
    """Render the grasp-point dataset of unfolding in the air (labels tried in simulation)."""

    out: Path = Path("data/unfold-air")
    """Dataset directory (created)."""
    states: int = 200
    """Hanging states per garment (towel, T-shirt)."""
    renders: int = 2
    """Images per state, each with a random cloth appearance."""
    candidates: int = 16
    """Edge grasps tried per state."""
    first_seed: int = RECORD_SEED
    """Episode seed of the first state."""
    num_envs: int = 8
    """States simulated at once."""
    garments: tuple[str, ...] = ("towel", "tshirt")
    """Garments to record."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        require_flag("states", self.states >= 1, "must be >= 1", self.states)
        require_flag("renders", self.renders >= 1, "must be >= 1", self.renders)
        require_flag(
            "candidates", 1 <= self.candidates <= 64, "must lie in [1, 64]", self.candidates
        )
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_flag("first-seed", self.first_seed >= 0, "must be >= 0", self.first_seed)
        for garment in self.garments:
            require_flag("garments", garment in ("towel", "tshirt"), "towel or tshirt", garment)


def record_batch(task, evaluator, seeds: np.ndarray, renders: int, candidates: int) -> dict:
    """Resets ``task`` to ``seeds`` and returns the batch's images and tried grasps."""
    from clothlab.render import Appearance, Renderer
    from clothlab.tasks.unfold_air_grasps import candidate_grasps

    n = len(seeds)
    ids = np.arange(n)
    task.reset(ids, seeds)
    picked = [
        candidate_grasps(task, e, candidates, np.random.default_rng(int(s)))
        for e, s in zip(ids, seeds, strict=True)
    ]
    results = evaluator.evaluate_many(list(ids), [p[1] for p in picked], [p[2] for p in picked])
    observation = task.observation(ids)
    positions, scales = task.sim.positions[:n], task.sim.scales[:n]
    camera = task.camera
    rgb = np.empty((n, renders, camera.height, camera.width, 3), dtype=np.uint8)
    rgb[:, 0] = observation["rgb"]
    for r in range(1, renders):
        looks = [Appearance.random(np.random.default_rng([int(s), r])) for s in seeds]
        rgb[:, r] = Renderer(camera, task.mesh, looks).render(positions, scales=scales).rgb
    mask = Renderer(camera, task.mesh).render(positions).mask
    tcp = np.zeros((n, candidates, 3))
    rotation = np.tile(np.eye(3), (n, candidates, 1, 1))
    coverage = np.zeros((n, candidates))
    success = np.zeros((n, candidates), dtype=bool)
    valid = np.zeros((n, candidates), dtype=bool)
    for e, ((_, t, rot), res) in enumerate(zip(picked, results, strict=True)):
        k = len(t)
        tcp[e, :k], rotation[e, :k], valid[e, :k] = t, rot, True
        coverage[e, :k], success[e, :k] = res["coverage"], res["grasp_success"]
    keep = ~task.sim.diverged[:n]  # a start that diverged is reported and left out
    batch = {
        "seed": np.asarray(seeds, dtype=np.int64),
        "item": task.episode_info()["item"][:n],
        "rgb": rgb,
        "depth": observation["depth"],
        "mask": mask,
        "intrinsics": observation["intrinsics"],
        "extrinsics": observation["extrinsics"],
        "grippers": observation["grippers"],
        "held": observation["held"],
        "tcp": tcp,
        "rotation": rotation,
        "coverage": coverage,
        "success": success,
        "valid": valid,
        "positions": positions.astype(np.float32),  # to re-render at other resolutions
        "scale": scales,
    }
    return {k: v[keep] for k, v in batch.items()}


def record_unfold_air(config: RecordUnfoldAir) -> dict:
    """Records the dataset; returns a summary (states, wall time, label statistics)."""
    import time

    from clothlab.progress import progress_bar
    from clothlab.tasks.unfold_air import UnfoldAirTask
    from clothlab.tasks.unfold_air_config import UnfoldAirConfig
    from clothlab.tasks.unfold_air_grasps import GraspEvaluator

    config.out.mkdir(parents=True, exist_ok=True)
    (config.out / "meta.json").write_text(json.dumps(jsonable(asdict(config)), indent=2))
    began = time.perf_counter()
    best = []
    diverged = 0
    total = config.states * len(config.garments)
    with progress_bar(config.progress, "record unfold-air", total) as advance:
        for garment in config.garments:
            task = UnfoldAirTask(UnfoldAirConfig(garment=garment, split="seen"), config.num_envs)
            evaluator = GraspEvaluator(task, config.num_envs * config.candidates)
            for first in range(0, config.states, config.num_envs):
                count = min(config.num_envs, config.states - first)
                seeds = config.first_seed + first + np.arange(count)
                batch = record_batch(task, evaluator, seeds, config.renders, config.candidates)
                diverged += count - len(batch["seed"])
                np.savez_compressed(config.out / f"{garment}_{int(seeds[0])}.npz", **batch)
                best += list(np.where(batch["valid"], batch["coverage"], 0.0).max(axis=1))
                advance(count)
    return {
        "states": len(best),
        "diverged": diverged,
        "best_coverage_mean": float(np.mean(best)),
        "wall_seconds": time.perf_counter() - began,
        "out": str(config.out),
    }
