"""Trace a cloth edge with the simulated IR fingertips until the corner (seed 003's tracing).

    python examples/tactile_tracing.py --out runs/tactile

A flat sheet stands in the x-z plane, its top edge tilted by ``tilt`` degrees. The fingertips
start on that edge and slide along it while the servo keeps the dark cluster at its reference
height; tracing stops when the edge turns by a corner. Writes ``tactile_tracing.png``: the
sensor's path over the sheet and three readings (start, half-way, corner), cell by cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import tyro  # noqa: E402

from clothlab.cloth import build_mesh, square  # noqa: E402
from clothlab.pipeline.tracing import TRACING, tracing_step  # noqa: E402
from clothlab.render.tactile import cell_centres, tactile_reading  # noqa: E402


@dataclass
class TracingExample:
    """Trace a tilted sheet's edge to its corner and plot the sensor's readings."""

    out: Path = Path("runs/tactile")
    """Output directory."""
    tilt: float = 10.0
    """Tilt of the sheet's edge [deg]."""
    side: float = 0.3
    """Side of the square sheet [m]."""


def main(args: TracingExample) -> None:
    mesh = build_mesh(square(args.side, 31))
    tilt = math.radians(args.tilt)
    turn = np.array([[math.cos(tilt), -math.sin(tilt)], [math.sin(tilt), math.cos(tilt)]])
    flat = mesh.rest_positions @ turn.T
    positions = np.stack([flat[:, 0], np.zeros(len(flat)), flat[:, 1]], axis=1)
    half = args.side / 2
    left, right = np.array([-half, half]) @ turn.T, np.array([half, half]) @ turn.T
    # Sensor frame: u along +x (the sliding direction), v up (+z), n the closing axis (-y).
    frame = np.stack([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]], axis=1)
    start = left + 0.2 * (right - left)
    sensor = np.array([start[0], 0.0, start[1] + 0.004])
    centres = cell_centres()
    path, readings, status = [], [], TRACING
    for _ in range(2000):
        values = tactile_reading(positions, mesh.triangles, sensor, frame)
        command = tracing_step(values, centres)
        path.append(sensor[[0, 2]].copy())
        readings.append(values)
        status = command.status
        if status != TRACING:
            break
        sensor += np.array([command.velocity[0], 0.0, command.velocity[1]]) / 55.0  # 55 Hz
    path = np.array(path)
    print(
        f"tracing ended: {status} after {len(path)} readings, "
        f"{np.linalg.norm(path[-1] - right) * 100:.1f} cm from the corner"
    )
    figure, axes = plt.subplots(1, 4, figsize=(15, 3.6), gridspec_kw={"wspace": 0.4})
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]]) @ turn.T
    axes[0].fill(corners[:, 0], corners[:, 1], color="#d9a441", alpha=0.6, label="sheet")
    axes[0].plot(path[:, 0], path[:, 1], "k-", label="pad centre")
    axes[0].set(aspect="equal", title=f"tracing: {status}", xlabel="x [m]", ylabel="z [m]")
    axes[0].legend(loc="lower right", fontsize=8)
    for axis, k, name in zip(
        axes[1:],
        (0, len(readings) // 2, len(readings) - 1),
        ("start", "half-way", "end"),
        strict=True,
    ):
        scatter = axis.scatter(
            1000 * centres[:, 0],
            1000 * centres[:, 1],
            c=readings[k],
            cmap="gray",
            vmin=0,
            vmax=255,
            s=420,
            marker="h",
            edgecolors="tab:blue",
        )
        axis.set(aspect="equal", title=f"reading: {name}", xlabel="u [mm]", ylabel="v [mm]")
    figure.colorbar(scatter, ax=axes[1:], label="8-bit reading", shrink=0.8)
    args.out.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.out / "tactile_tracing.png", dpi=90, bbox_inches="tight")
    print(f"wrote {args.out / 'tactile_tracing.png'}")


if __name__ == "__main__":
    main(tyro.cli(TracingExample))
