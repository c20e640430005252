"""How well can the seed's front camera place the lemon at all? The position error of an ideal
segmentation: the lemon's pixels found exactly by colour in the visual encoder's training views,
their centroid's ray cut at the lemon's true height.

    clothlab train pick-visual --views /tmp/views.npz      # writes the views cache once
    python benchmarks/pick_visual_limit.py --views /tmp/views.npz \
        --json benchmarks/results/pick_visual_limit.json

The camera (0.55 m in front of the workspace, 0.3 m above the lemon, 87 degrees over 224 px)
sees the table at a grazing 29 degrees, so one pixel of error along the image's vertical is
several millimetres on the table. Views where the lemon shows fewer than 100 pixels (hidden by
the hand) are left out; the first ``--count`` views are used; the error is also split into
views where the lemon shows whole and views where the hand hides part of it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from clothlab.bench import git_revision, write_json
from clothlab.policies.pick_visual import ray_at_height
from clothlab.tasks.pick_render import pick_camera


def lemon_mask(images: np.ndarray) -> np.ndarray:
    """The lemon's pixels (yellow: red, green at least half of red, blue under a third of it),
    shape (N, H, W, 3) uint8 -> (N, H, W) bool."""
    rgb = images.astype(np.float32) / 255.0
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 0.25) & (g > 0.5 * r) & (b < 0.35 * r)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=Path, required=True)
    parser.add_argument("--count", type=int, default=3000)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    with np.load(args.views) as data:
        images, positions = data["images"][: args.count], data["position"][: args.count]
    size = images.shape[1]
    camera = pick_camera(size)
    masks = lemon_mask(images)
    # Pixel centres at integer coordinates (the cameras' principal point is (size - 1) / 2).
    cols, rows = np.meshgrid(np.arange(size, dtype=float), np.arange(size, dtype=float))
    projected, _ = camera.project(positions)
    residuals, errors, areas = [], [], []
    for mask, position, pixel in zip(masks, positions, projected, strict=True):
        if mask.sum() < 100:
            continue
        areas.append(mask.sum())
        centroid = np.array([cols[mask].mean(), rows[mask].mean()])
        residuals.append(centroid - pixel)
        estimate = ray_at_height(camera, centroid[None], np.array([position[2]]))[0]
        errors.append(np.linalg.norm(estimate[:2] - position[:2]))
    residuals, errors, areas = np.array(residuals), 1000 * np.array(errors), np.array(areas)
    # Whole: the lemon shows at least 90 % of its usual full area (the hand hides none of it).
    whole = areas >= 0.9 * np.percentile(areas, 90)
    results = {
        "views": len(errors),
        "pixel_bias": residuals.mean(axis=0).tolist(),
        "pixel_std": residuals.std(axis=0).tolist(),
        "position_error_mean_mm": float(errors.mean()),
        "position_error_median_mm": float(np.median(errors)),
        "position_error_p95_mm": float(np.percentile(errors, 95)),
        "whole_views": int(whole.sum()),
        "whole_position_error_mean_mm": float(errors[whole].mean()),
        "whole_position_error_p95_mm": float(np.percentile(errors[whole], 95)),
        "part_hidden_position_error_mean_mm": float(errors[~whole].mean()),
        "git_revision": git_revision(),
    }
    print(
        f"ideal mask on {len(errors)} views: centroid {results['pixel_bias']} px off the "
        f"projected centre (std {results['pixel_std']} px); position error "
        f"{results['position_error_mean_mm']:.1f} mm mean, "
        f"{results['position_error_p95_mm']:.1f} mm 95th percentile; lemon wholly visible "
        f"({results['whole_views']} views): {results['whole_position_error_mean_mm']:.1f} mm mean, "
        f"partly hidden: {results['part_hidden_position_error_mean_mm']:.1f} mm",
        flush=True,
    )
    write_json(results, args.json)


if __name__ == "__main__":
    main()
