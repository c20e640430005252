"""Rendering speed: milliseconds per 128x128 RGB-D + mask + layer image of a 32x32 cloth.

One environment measures one core; a batch of 64 measures throughput on all cores. The cloth
is crumpled (generated once) so triangles overlap as they do in practice.

    python benchmarks/render_speed.py --json
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import tyro

from clothlab.cloth import build_mesh, square
from clothlab.render import Camera, Renderer
from clothlab.scenes import generate_starts


@dataclass
class Args:
    """Time the rasterizer."""

    resolution: int = 128
    """Image side [px]."""
    grid: int = 32
    """Cloth vertices per side."""
    repeats: int = 200
    """Timed renders per batch size."""
    json: bool = False
    """Print one JSON object per line."""


def main(args: Args) -> list[dict]:
    spec = square(0.5, args.grid)
    starts = generate_starts(spec, "crumpled", 64, seed=0)
    camera = Camera.top_down(resolution=args.resolution, extent=0.8)
    rows = []
    for num_envs in (1, 64):
        renderer = Renderer(camera, build_mesh(spec))
        positions = starts.positions[:num_envs]
        renderer.render(positions)  # compile
        repeats = max(1, args.repeats // num_envs)
        cpu, wall = time.process_time(), time.perf_counter()
        for _ in range(repeats):
            renderer.render(positions)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        images = repeats * num_envs
        rows.append(
            {
                "resolution": args.resolution,
                "grid": args.grid,
                "num_envs": num_envs,
                "ms_per_image_cpu": round(1e3 * cpu / images, 3),
                "ms_per_image_wall": round(1e3 * wall / images, 3),
            }
        )
    for row in rows:
        print(
            json.dumps(row)
            if args.json
            else f"{row['num_envs']:3d} envs: {row['ms_per_image_cpu']:.3f} ms/image (CPU), "
            f"{row['ms_per_image_wall']:.3f} ms/image (wall)"
        )
    return rows


if __name__ == "__main__":
    main(tyro.cli(Args))
