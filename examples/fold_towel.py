"""Drop a towel, fold it in half twice with two grippers, and measure every stage.

    python examples/fold_towel.py --out runs/fold

Writes a GIF, the final RGB / depth / mask / layer images and metrics.json.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from clothlab.cloth import Rectangle, build_mesh, make_cloth
from clothlab.metrics import coverage, layer_statistics, rectangularity, save_depth, save_mask
from clothlab.primitives import follow, lift_and_place
from clothlab.progress import progress_bar
from clothlab.reference.scenarios import tilted_drop
from clothlab.render import Appearance, Camera, Renderer
from clothlab.sim import ClothSim


@dataclass
class FoldConfig:
    """Drop a towel on the table, fold it in half twice with two grippers, and write a GIF,
    the final RGB / depth / mask / layer images and the metrics of every stage."""

    out: Path = Path("runs/fold")
    """Output directory."""
    cloth: str = "square-0.5"
    """A rectangular cloth from the registry (square-0.5, square-0.35, towel-0.5x0.7)."""
    seed: int = 0
    """Seed of the drop (tilt and yaw)."""
    resolution: int = 160
    """Image size [px]."""
    fps: int = 30
    """Frame rate of the GIF (the simulation runs at 60 Hz; every other frame is kept)."""
    progress: bool = True
    """Show a progress bar."""


class _Recorder:
    def __init__(self, sim: ClothSim, renderer: Renderer, every: int, bar) -> None:
        self.sim, self.renderer, self.every, self.bar = sim, renderer, every, bar
        self.frames: list[np.ndarray] = []
        self.count = 0

    def __call__(self) -> None:
        self.count += 1
        if self.count % self.every == 0:
            self.frames.append(self.renderer.render(self.sim.positions).rgb[0])
        self.bar(1)

    def wait(self, frames: int) -> None:
        for _ in range(frames):
            self.sim.step(1)
            self()


def _grid_index(nx: int, ix: int, iy: int) -> int:
    return iy * nx + ix


def _fold(sim: ClothSim, record: _Recorder, picks, places, whole_stack: bool) -> None:
    """Both grippers pick the particles ``picks`` and lay them on the particles ``places``."""
    x = sim.positions[0]
    tips = x[list(picks)][None].copy()
    tips[..., 2] = sim.surface_height(tips[..., :2], radius=0.01)
    sim.teleport_grippers(tips)
    sim.close_grippers(top_layer_only=not whole_stack)
    goal = x[list(places)][None].copy()
    goal[..., 2] = tips[..., 2] + 0.01
    path = lift_and_place(tips, goal, lift_height=0.12, num_frames=90)
    follow(sim, path, on_frame=record)
    sim.open_grippers()
    record.wait(45)


def run_fold(config: FoldConfig) -> dict:
    """Runs the demo and returns the metrics it printed (also written to ``metrics.json``)."""
    spec = make_cloth(config.cloth)
    if not isinstance(spec.shape, Rectangle):
        raise ValueError(f"the demo folds rectangles; {config.cloth!r} is not one")
    mesh = build_mesh(spec)
    nx, ny = mesh.grid_shape
    rng = np.random.default_rng(config.seed)
    sim = ClothSim(mesh, 1, grippers=2)
    yaw = rng.uniform(-0.3, 0.3)
    start = tilted_drop(mesh.rest_positions, angle_deg=rng.uniform(20, 50), height=0.5)
    rotation = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    sim.reset((start @ rotation.T)[None])
    extent = 1.5 * max(spec.shape.width, spec.shape.height)
    camera = Camera.top_down(resolution=config.resolution, extent=extent)
    renderer = Renderer(camera, mesh, Appearance(texture="checker", texture_contrast=0.15))
    config.out.mkdir(parents=True, exist_ok=True)

    stages: list[dict] = []

    def measure(name: str) -> None:
        images = renderer.render(sim.positions)
        stats = layer_statistics(images.layers[0])
        stages.append(
            {
                "stage": name,
                "coverage": round(float(coverage(images.mask, mesh.area, camera=camera)[0]), 4),
                "rectangularity": round(rectangularity(images.mask[0]), 4),
                "mean_layers": round(stats["mean_layers"], 3),
                "max_edge_strain": round(float(sim.edge_strain()[0]), 4),
                "grasped_particles": sim.grasped_counts[0].tolist(),
            }
        )

    total = 75 + 2 * (90 + 45)
    with progress_bar(
        config.progress, "simulating (the first run also compiles the kernels)", total
    ) as bar:
        record = _Recorder(sim, renderer, max(1, 60 // config.fps), bar)
        record.wait(75)
        measure("dropped")
        # Fold 1: the top edge onto the bottom edge (top layer only).
        _fold(
            sim,
            record,
            [_grid_index(nx, 0, ny - 1), _grid_index(nx, nx - 1, ny - 1)],
            [_grid_index(nx, 0, 0), _grid_index(nx, nx - 1, 0)],
            whole_stack=False,
        )
        measure("folded in half")
        # Fold 2: the right side of the two-layer stack onto its left side (whole stack).
        _fold(
            sim,
            record,
            [_grid_index(nx, nx - 1, 0), _grid_index(nx, nx - 1, ny // 2)],
            [_grid_index(nx, 0, 0), _grid_index(nx, 0, ny // 2)],
            whole_stack=True,
        )
        measure("folded in quarters")

    if np.any(sim.diverged):
        raise RuntimeError(f"the simulation diverged: {sim.divergence_reasons[0]}")
    final = renderer.render(sim.positions)
    iio.imwrite(
        config.out / "demo.gif", np.stack(record.frames), duration=1000 / config.fps, loop=0
    )
    iio.imwrite(config.out / "final_rgb.png", final.rgb[0])
    save_mask(config.out / "final_mask.png", final.mask[0])
    save_depth(config.out / "final_depth_mm.png", final.depth[0])
    layers_image = (np.minimum(final.layers[0], 4) * 63).astype(np.uint8)
    iio.imwrite(config.out / "final_layers.png", layers_image)
    summary = {"config": {k: str(v) for k, v in asdict(config).items()}, "stages": stages}
    (config.out / "metrics.json").write_text(json.dumps(summary, indent=2))
    return summary


def main(config: FoldConfig) -> None:
    summary = run_fold(config)
    for stage in summary["stages"]:
        print(
            f"{stage['stage']:20s} coverage {stage['coverage']:.3f}  "
            f"rectangularity {stage['rectangularity']:.3f}  layers {stage['mean_layers']:.2f}"
        )
    print(f"wrote {config.out}")


if __name__ == "__main__":
    import tyro

    main(tyro.cli(FoldConfig))
