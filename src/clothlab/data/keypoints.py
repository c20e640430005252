"""``clothlab record keypoints``: rendered towel images with their corner keypoints (seed
``003_6657a2c65b0f0622.txt``: a keypoint detector trained on synthetic images of towels).

Each towel of :data:`clothlab.cloth.towels.TOWELS` is shown in three kinds of state:

* ``flat``: lying flat at a random position and yaw (the detector's main use: alignment and
  folding);
* ``deformed``: a wrapped, folded or crumpled start of the engine (corners folded in or
  hidden);
* ``hanging``: held by one point 0.8 m up, seen from the side camera (unfolding);
* ``laid``: a crumpled towel taken through the towel pipeline's unfolding up to the lay-down
  after tracing (:func:`clothlab.pipeline.towel_trial.traced_lay_down`), on the pipeline's
  mesh: what the pipeline's corner detection sees before it grasps an edge to lift. These
  take a few seconds of simulation each, so they are made in parallel processes.

Every state is rendered ``renders`` times with domain randomization: random towel colours
and patterns (stripes, checks), table colour, ambient light, and camera pose noise (2 cm,
2 degrees). Labels are the four corner particles projected into the image, each marked
visible when nothing nearer the camera covers it (its depth within 1 cm of the rendered
depth at its pixel). The top-down camera hangs 1.2 m above the table as in the seed.

Files: ``<out>/<towel>_<kind>.npz`` with ``rgb`` (N, H, W, 3) uint8, ``corners`` (N, 4, 2)
[px], ``visible`` (N, 4) bool, ``mask`` (N, H, W) bool, ``seed`` (N,); ``meta.json`` holds
the settings.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.checks import CommandConfig, require_flag
from clothlab.serialization import jsonable

KINDS = ("flat", "deformed", "hanging", "laid")
#: The kinds the shipped detector was trained on (``laid`` is recorded on request).
DEFAULT_KINDS = ("flat", "deformed", "hanging")
#: Engine start kinds behind ``deformed``, drawn in turn.
DEFORMED_STARTS = ("wrapped", "folded", "crumpled")
#: Top-down camera height above the table [m] (seed 003: 120 cm above the robots).
TOP_CAMERA_HEIGHT = 1.2
#: Side of the table area the top-down camera sees [m].
TOP_VIEW_EXTENT = 1.3
#: A corner is hidden when something is this much nearer the camera at its pixel [m].
VISIBILITY_TOLERANCE = 0.01
#: First seed of recordings; ``clothlab bench keypoints`` draws from seeds below it.
RECORD_SEED = 1 << 20


@dataclass
class RecordKeypoints(CommandConfig):
    """Render towel images labelled with their corners (the keypoint detector's dataset)."""

    out: Path = Path("data/keypoints")
    """Dataset directory (created)."""
    states: int = 12
    """States per towel and kind."""
    renders: int = 4
    """Images per state, each with a new appearance, light and camera pose."""
    resolution: int = 256
    """Image side [px]."""
    kinds: tuple[str, ...] = DEFAULT_KINDS
    """State kinds to record: flat, deformed, hanging, laid (not by default)."""
    first_seed: int = RECORD_SEED
    """Seed of the first state."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        require_flag("states", self.states >= 1, "must be >= 1", self.states)
        require_flag("renders", self.renders >= 1, "must be >= 1", self.renders)
        require_flag(
            "resolution", 32 <= self.resolution <= 1024, "must lie in [32, 1024]", self.resolution
        )
        for kind in self.kinds:
            require_flag("kinds", kind in KINDS, f"must each be one of {KINDS}", kind)
        require_flag("first-seed", self.first_seed >= 0, "must be >= 0", self.first_seed)


def _rotation_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _jitter(rotation: np.ndarray, rng: np.random.Generator, degrees: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    turn = Rotation.from_rotvec(np.radians(degrees) * rng.uniform(-1.0, 1.0, 3)).as_matrix()
    return turn @ rotation


def top_camera(resolution: int, rng: np.random.Generator | None = None):
    """The top-down pinhole camera 1.2 m above the table, with pose noise when ``rng`` is
    given (2 cm, 2 degrees)."""
    from clothlab.render import Camera

    nominal = Camera.top_down(
        resolution=resolution,
        extent=TOP_VIEW_EXTENT,
        height=TOP_CAMERA_HEIGHT,
        projection="pinhole",
    )
    if rng is None:
        return nominal
    position = np.asarray(nominal.position) + rng.uniform(-0.02, 0.02, 3)
    rotation = _jitter(nominal.rotation_matrix, rng, 2.0)
    return Camera.pinhole(
        resolution, resolution, nominal.fx, tuple(position), tuple(rotation.ravel())
    )


def side_camera(resolution: int, rng: np.random.Generator | None = None):
    """A camera 1.6 m in front of a towel hanging at the origin, looking along +y at 0.45 m
    height (the hanging views), with the same pose noise as :func:`top_camera`."""
    from clothlab.render import Camera

    # Camera axes: x right (+x world), y down (-z world), z forward (+y world).
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    position = np.array([0.0, -1.6, 0.45])
    if rng is not None:
        position = position + rng.uniform(-0.02, 0.02, 3)
        rotation = _jitter(rotation, rng, 2.0)
    focal = resolution / 1.2 * 1.6  # about 1.2 m seen at the towel
    return Camera.pinhole(resolution, resolution, focal, tuple(position), tuple(rotation.ravel()))


def towel_states(spec, kind: str, count: int, seed: int) -> np.ndarray:
    """``count`` states of one towel [m], shape (count, P, 3); state ``i`` depends only on
    ``(seed, i)``. Flat and deformed states are turned by a random yaw and moved by up to
    0.15 m on the table; hanging ones hang from the origin's vertical."""
    from clothlab.cloth import build_mesh
    from clothlab.scenes import generate_starts

    if kind == "flat":
        mesh = build_mesh(spec)
        rest = np.concatenate(
            [mesh.rest_positions, np.full((mesh.num_particles, 1), 0.5 * spec.material.thickness)],
            axis=1,
        )
        states = np.repeat(rest[None], count, axis=0)
    elif kind == "deformed":
        parts = []
        for n, start in enumerate(DEFORMED_STARTS):
            indices = np.arange(n, count, len(DEFORMED_STARTS))
            if len(indices):
                parts.append((indices, generate_starts(spec, start, indices=indices, seed=seed)))
        states = np.zeros((count, *parts[0][1].positions.shape[1:]))
        for indices, starts in parts:
            states[indices] = starts.positions
    elif kind == "hanging":
        states = generate_starts(spec, "hanging", count, seed=seed).positions.copy()
        # Centre each hanging towel on the side camera's axis.
        states[:, :, :2] -= np.mean(states[:, :, :2], axis=1, keepdims=True)
        return states
    else:
        raise ValueError(f"unknown keypoint state kind {kind!r}; choose one of {KINDS}")
    out = np.empty_like(states)
    for i in range(count):
        rng = np.random.default_rng([seed, i, 1])
        centre = states[i].mean(axis=0) * [1.0, 1.0, 0.0]
        turned = (states[i] - centre) @ _rotation_z(rng.uniform(-math.pi, math.pi)).T
        out[i] = turned + np.append(rng.uniform(-0.15, 0.15, 2), 0.0)
    return out


def kind_states(towel, kind: str, count: int, seed: int, workers: int | None = None):
    """``(spec, states)``: the towel's cloth spec and ``count`` states of ``kind`` [m], shape
    (count, P, 3); state ``i`` depends only on ``(towel, kind, seed, i)``, not on ``workers``
    (processes for the ``laid`` states; default: one per CPU)."""
    if kind != "laid":
        spec = towel.spec()
        return spec, towel_states(spec, kind, count, seed)
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    from clothlab.pipeline.towel_trial import PIPELINE_SPACING, traced_lay_down

    workers = min(count, workers or os.cpu_count() or 1)
    if workers == 1:
        states = [traced_lay_down(towel, seed, i) for i in range(count)]
    else:
        # Spawned, not forked: the parent's numba threads must not be copied mid-flight.
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            states = list(pool.map(traced_lay_down, [towel] * count, [seed] * count, range(count)))
    return towel.spec(PIPELINE_SPACING), np.stack(states)


def render_views(spec, kind: str, states: np.ndarray, renders: int, resolution: int, seed: int):
    """Domain-randomized images of ``states`` with their corner labels: a dict of ``rgb``
    (N * renders, H, W, 3), ``mask`` (the cloth's pixels, for the engineered baseline),
    ``corners`` (N * renders, 4, 2) [px], ``visible``, ``seed``."""
    from clothlab.cloth import build_mesh
    from clothlab.metrics import corner_visibility
    from clothlab.render import Appearance, Renderer

    mesh = build_mesh(spec)
    images, masks, pixels, visible, seeds = [], [], [], [], []
    for i, positions in enumerate(states):
        for r in range(renders):
            rng = np.random.default_rng([seed, i, r, 2])
            camera = (side_camera if kind == "hanging" else top_camera)(resolution, rng)
            renderer = Renderer(
                camera, mesh, Appearance.random(rng), ambient=float(rng.uniform(0.3, 0.7))
            )
            output = renderer.render(positions[None])
            found, seen = corner_visibility(
                positions[mesh.corner_indices], camera, output.depth[0], VISIBILITY_TOLERANCE
            )
            images.append(output.rgb[0])
            masks.append(output.mask[0])
            pixels.append(found)
            visible.append(seen)
            seeds.append(seed + i)
    return {
        "rgb": np.stack(images),
        "mask": np.stack(masks),
        "corners": np.stack(pixels).astype(np.float32),
        "visible": np.stack(visible),
        "seed": np.asarray(seeds, dtype=np.int64),
    }


def record_keypoints(config: RecordKeypoints) -> dict:
    """Records the dataset; returns a summary (images, visible corners, wall time)."""
    import time

    from clothlab.cloth.towels import TOWELS
    from clothlab.progress import progress_bar

    config.out.mkdir(parents=True, exist_ok=True)
    (config.out / "meta.json").write_text(json.dumps(jsonable(asdict(config)), indent=2))
    began = time.perf_counter()
    images = corners = 0
    total = len(TOWELS) * len(config.kinds)
    with progress_bar(config.progress, "record keypoints", total) as advance:
        for n, towel in enumerate(TOWELS):
            for kind in config.kinds:
                seed = config.first_seed + 1000 * n
                spec, states = kind_states(towel, kind, config.states, seed)
                views = render_views(spec, kind, states, config.renders, config.resolution, seed)
                np.savez_compressed(config.out / f"{towel.name}_{kind}.npz", **views)
                images += len(views["rgb"])
                corners += int(views["visible"].sum())
                advance(1)
    return {
        "images": images,
        "visible_corners": corners,
        "wall_seconds": time.perf_counter() - began,
        "out": str(config.out),
    }
