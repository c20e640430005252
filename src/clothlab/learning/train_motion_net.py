"""``clothlab train motion-net``: the image-to-motion ResNet-18 of seed
``000_d62a6d0bedc103ee.txt`` ("Autonomous flattening"), trained from scratch on simulated
images (no pretrained weights are reachable offline).

Data: a teacher acts on ``Flatten-v0`` (``square-0.5``, colour-marked as in the benchmark,
held-out start set 1) and labels every visited state with the hard-coded demo motion between
its pick and place points in the grab-drop DMP encoding (recorded here when the dataset is
missing). ``--teacher kp-far`` (the default and the shipped network): the farthest visible
marked corner to its place on the view-fixed template, ``clothlab record --policy kp-far
--labeler motion-kp``: a choice the image shows (each corner has its own colour). ``--teacher
oracle``: the aligned-shape expert, ``--policy oracle --labeler motion-demo``: the first
network, whose choice the image barely shows (the README's miss). ``--starts N`` keeps the
episodes of the first N starts of each start kind: the seed's study of datasets with high,
poor and no variability; the held-out episodes (the last tenth of the starts) are the same
for every N.

Loss: mean squared error over the encoding's parameters, as three equally weighted groups
(the four grab/drop coordinates, the duration, the 75 forcing weights), not over the rolled
out trajectory. Why: the demo's forcing weights are a smooth function of its grab and drop
points, so the trajectory loss of Pahič et al. buys little here, while a uniform mean over the
80 values would let the 75 weights outweigh the 4 values that decide where the cloth is
grasped and dropped. ``--head spatial`` (the default) reads the motion at the demonstrated
grab point's cell of its map and adds ``--grab-map-weight`` times the map's cross-entropy
against that cell (:mod:`clothlab.learning.spatial_motion_net`); ``--head pool`` is the seed's
global-pool regression.

Deviations from the seed, for a CPU: the ResNet-18 is a quarter as wide (16-32-64-128
channels, 0.71 M parameters: same depth and layout) and sees 96 x 96 px (the random resized
crop resizes to 96, not 256). Every augmentation of the seed is applied, to image and label
consistently (:mod:`clothlab.learning.motion_augment`) for the oracle's labels, which move with
the cloth; the kp-far labels put corners at places fixed in the view, so they get only the maps
that permute those places (flips and quarter turns, the marks repainted to follow them) and the
colour jitters (``MotionAugmentConfig.fixed_places``). ``--no-augment`` is the ablation.
Writes the network (numpy inference, :mod:`clothlab.policies.motion_net`) and
``<name>_history.json``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from clothlab.checks import CommandConfig, require_flag
from clothlab.dmp.grab_drop import ACTION_DIM
from clothlab.policies.motion_net import FORMAT, network_inputs, with_coordinates

#: The start kinds trained on and their recordings (``<data>/<kind>``).
START_KINDS = ("crumpled", "wrapped")
#: Slices of the encoding weighted as one group each in the loss.
LOSS_GROUPS = (slice(0, 4), slice(4, 5), slice(5, ACTION_DIM))
#: Each teacher's acting policy and the motion labeler that turns its points into the demo.
TEACHERS = {"kp-far": ("kp-far", "motion-kp"), "oracle": ("oracle", "motion-demo")}


@dataclass
class TrainMotionNet(CommandConfig):
    """Train the image-to-motion ResNet-18 of seed 000 (image -> grab-move-drop DMP)."""

    teacher: Literal["kp-far", "oracle"] = "kp-far"
    """Whose pick and place points the demo motions join (see the module)."""
    data: Path = Path("data/motion-demos")
    """Dataset root: one recording per teacher and start kind (<teacher>/crumpled/,
    <teacher>/wrapped/), recorded if missing."""
    record_episodes: int = 150
    """Episodes recorded per start kind when a recording is missing."""
    starts: int | None = None
    """Train on the episodes of the first N starts of each kind only (the variability study:
    high = all, poor = 6, no = 1); default: all training starts."""
    steps: int = 3000
    """Gradient steps."""
    batch_size: int = 32
    """Images per step."""
    learning_rate: float = 1e-3
    """Adam step size (cosine-annealed to zero)."""
    input_size: int = 96
    """Side of the network's input [px] (the seed: 256)."""
    width: int = 16
    """Channels of the ResNet's first stage (torchvision's ResNet-18: 64)."""
    head: Literal["spatial", "pool"] = "spatial"
    """``spatial``: a map of grab cells, each predicting the whole motion as if grabbed there,
    read at its best cell (:mod:`clothlab.learning.spatial_motion_net`); ``pool``: the seed's
    global average pool and linear layer (the first shipped network)."""
    grab_map_weight: float = 0.1
    """Weight of the spatial head's cross-entropies (grab map against the demonstrated grab
    point's cell, drop scores against the candidate nearest the demonstrated drop), beside the
    mean squared errors of the motion read at that cell (1.0 let the map's term starve the
    drop point: 9.3 cm off on the training views, 7.5 cm with 0.1)."""
    drop_modes: int = 4
    """Candidate drop points per cell of the spatial head (1: a regressed drop point)."""
    coordinates: bool = False
    """Feed the pixel coordinates as two extra input channels (CoordConv): the grab and drop
    points are positions, which a global average pool hides (measured: no gain here)."""
    shown_grabs_only: bool = False
    """Train only on the views whose demonstrated grab point shows a corner mark
    (:func:`~clothlab.learning.motion_augment.mark_at_grab`). Why: the teacher finds corners
    in the particle state, and about a fifth of kp-far's grabs are at corners its depth test
    calls visible but whose mark is hidden, a choice no image shows. Held-out errors are still
    over all views."""
    augment: bool = True
    """Apply the seed's augmentations (off: the ablation)."""
    seed: int = 0
    """Seed of initialization, batches and augmentations."""
    out: Path = Path("runs/motion_net/motion_net.npz")
    """The network file (the shipped one is src/clothlab/assets/motion_net.npz)."""
    progress: bool = True
    """Show progress bars."""

    def validate(self) -> None:
        require_flag("steps", self.steps >= 1, "must be >= 1", self.steps)
        require_flag("batch-size", self.batch_size >= 2, "must be >= 2", self.batch_size)
        require_flag("record-episodes", self.record_episodes >= 10, "must be >= 10",
                     self.record_episodes)  # fmt: skip
        require_flag("starts", self.starts is None or self.starts >= 1, "must be >= 1",
                     self.starts)  # fmt: skip
        ok = 1e-5 <= self.learning_rate <= 0.1
        require_flag("learning-rate", ok, "must be in [1e-5, 0.1]", self.learning_rate)
        ok = 32 <= self.input_size <= 256
        require_flag("input-size", ok, "must be in [32, 256] px", self.input_size)
        require_flag("width", 4 <= self.width <= 64, "must be in [4, 64]", self.width)
        ok = self.head == "pool" or self.input_size % 32 == 0
        require_flag("input-size", ok, "must be a multiple of 32 px for --head spatial",
                     self.input_size)  # fmt: skip
        ok = 1 <= self.drop_modes <= 16
        require_flag("drop-modes", ok, "must be in [1, 16]", self.drop_modes)
        ok = 0.0 < self.grab_map_weight <= 10.0
        require_flag("grab-map-weight", ok, "must be in (0, 10]", self.grab_map_weight)


def ensure_recordings(args: TrainMotionNet) -> list[Path]:
    """The recording of each start kind, recorded first where missing."""
    from clothlab.data.record import RecordConfig, record

    policy, labeler = TEACHERS[args.teacher]
    roots = []
    for kind in START_KINDS:
        root = args.data / args.teacher / kind
        if not (root / "meta.json").is_file():
            record(
                RecordConfig(
                    out=root, policy=policy, labeler=labeler, cloth="square-0.5",
                    init=kind, episodes=args.record_episodes, start_seed=1,
                    num_envs=10, progress=args.progress,
                )
            )  # fmt: skip
        roots.append(root)
    return roots


def load_samples(
    roots: list[Path], starts: int | None, labeler: str = "motion-demo"
) -> dict[str, np.ndarray]:
    """Images (N, H, W, 3) uint8, labels (N, ACTION_DIM), the episode's start kind and seed,
    and whether it is held out (the last tenth of each recording's starts)."""
    from clothlab.data import Dataset

    images, labels, kinds, seeds, held = [], [], [], [], []
    for kind, root in enumerate(roots):
        dataset = Dataset(root)
        if dataset.meta.get("labeler") != labeler:
            raise ValueError(f"{root} is not labelled by {labeler}; delete it to re-record")
        episodes = sorted(
            (dataset.episode_meta(i)["seed"], i) for i in range(len(dataset))
        )  # fmt: skip
        if len(episodes) < 2:
            raise ValueError(f"{root} holds {len(episodes)} episodes; it needs at least 2")
        validation = max(1, len(episodes) // 10)
        training = episodes[: len(episodes) - validation]
        if starts is not None:
            training = training[:starts]
        for seed, index in training + episodes[len(episodes) - validation :]:
            episode = dataset.episode(index)
            images.append(episode["observation.rgb"])
            labels.append(episode["label"])
            count = len(episode["label"])
            kinds.append(np.full(count, kind))
            seeds.append(np.full(count, seed))
            held.append(np.full(count, (seed, index) not in training))
    return {
        "images": np.concatenate(images),
        "labels": np.concatenate(labels).astype(np.float32),
        "kind": np.concatenate(kinds),
        "seed": np.concatenate(seeds),
        "held_out": np.concatenate(held),
    }


def grab_drop_errors_cm(context, predicted: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Grab and drop errors on the table [cm], (N, 2), of encodings (N, ACTION_DIM)."""
    errors = np.zeros((len(target), 2))
    for k, (p, t) in enumerate(zip(predicted, target, strict=True)):
        for j, part in enumerate((slice(0, 2), slice(2, 4))):
            gap = context.action_to_table(p[part], 0) - context.action_to_table(t[part], 0)
            errors[k, j] = 100.0 * np.linalg.norm(gap)
    return errors


def image_world_axes(context) -> tuple[int, int]:
    """Signs of the world x and y axes along the image's u and v."""
    origin = context.action_to_table(np.zeros(2), 0)
    du = context.action_to_table(np.array([0.5, 0.0]), 0) - origin
    dv = context.action_to_table(np.array([0.0, 0.5]), 0) - origin
    return int(np.sign(du[0])), int(np.sign(dv[1]))


def template_corner_places(context) -> np.ndarray:
    """Normalized image points (K, 2) of the corners of env 0's view-fixed flat template."""
    rest = context.rest_positions[0][context.corner_indices]
    table = np.full(len(rest), context.table_heights[0])
    pixels = context.world_to_pixels(np.c_[rest, table])
    return np.stack([context.pixels_to_action(p) for p in pixels])


def train_motion_net(args: TrainMotionNet) -> dict:
    """Records the demonstrations if needed, trains, writes the network; returns a summary."""
    import torch

    from clothlab.learning.motion_augment import (
        MotionAugmentConfig,
        augment_motion,
        imagenet_normalize,
        mark_at_grab,
    )
    from clothlab.learning.motion_net_export import export_arrays
    from clothlab.learning.resnet import ResNet18
    from clothlab.learning.spatial_motion_net import SpatialMotionNet, spatial_loss
    from clothlab.policies.motion_net import MotionNet
    from clothlab.progress import progress_bar
    from clothlab.serialization import git_revision
    from clothlab.tasks.flatten import FlattenConfig
    from clothlab.tasks.flatten_motion import FlattenMotionTask

    revision = git_revision()
    torch.manual_seed(args.seed)
    torch.set_num_threads(2)
    start = time.perf_counter()
    samples = load_samples(ensure_recordings(args), args.starts, TEACHERS[args.teacher][1])
    task = FlattenMotionTask(FlattenConfig(cloth="square-0.5", markers=True, start_pool=None), 1)
    context = task.policy_context()
    axes = image_world_axes(context)
    corner_places = None
    augment = MotionAugmentConfig(output_size=args.input_size)
    if args.teacher == "kp-far":
        corner_places = template_corner_places(context)
        augment = MotionAugmentConfig.fixed_places(output_size=args.input_size)
    train_mask = ~samples["held_out"]
    if args.shown_grabs_only:
        train_mask &= mark_at_grab(samples["images"], samples["labels"])
        if not train_mask.any():
            raise ValueError(
                "--shown-grabs-only: no training view shows a corner mark at its grab point; "
                "delete the recording to let train motion-net re-record it marked, or drop the flag"
            )
    train = np.flatnonzero(train_mask)
    held = np.flatnonzero(samples["held_out"])
    images, labels = samples["images"], samples["labels"]
    held_inputs = torch.from_numpy(network_inputs(images[held], args.input_size, args.coordinates))
    rng = np.random.default_rng(args.seed)
    channels = 5 if args.coordinates else 3
    if args.head == "spatial":
        network = SpatialMotionNet(ACTION_DIM, channels, args.width, drop_modes=args.drop_modes)
    else:
        network = ResNet18(ACTION_DIM, channels, args.width)
    optimizer = torch.optim.Adam(network.parameters(), lr=args.learning_rate)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, args.steps)

    def batch(index: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        if args.augment:
            pairs = [
                augment_motion(images[i], labels[i], rng, axes, augment, corner_places)
                for i in index
            ]
            x = imagenet_normalize(np.stack([p[0] for p in pairs]))
            x = with_coordinates(x) if args.coordinates else x
            y = np.stack([p[1] for p in pairs])
        else:
            x = network_inputs(images[index], args.input_size, args.coordinates)
            y = labels[index]
        return torch.from_numpy(np.ascontiguousarray(x)), torch.from_numpy(y.astype(np.float32))

    def loss_of(out: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return sum(torch.mean((out[:, g] - goal[:, g]) ** 2) for g in LOSS_GROUPS)

    def training_loss(x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        if args.head == "pool":
            return loss_of(network(x), goal)
        return spatial_loss(network, x, goal, LOSS_GROUPS, args.grab_map_weight)

    def validate() -> dict:
        network.eval()
        with torch.no_grad():
            out = torch.cat([network(x) for x in torch.split(held_inputs, 64)])
        network.train()
        goal = torch.from_numpy(labels[held])
        errors = grab_drop_errors_cm(context, out.clamp(-1, 1).numpy(), labels[held])
        return {
            "loss": float(loss_of(out, goal)),
            "grab_error_cm": float(errors[:, 0].mean()),
            "drop_error_cm": float(errors[:, 1].mean()),
        }

    history, losses = [], []
    every = max(1, args.steps // 10)
    with progress_bar(args.progress, "motion-net steps", args.steps) as advance:
        for step in range(1, args.steps + 1):
            x, y = batch(rng.choice(train, args.batch_size))
            loss = training_loss(x, y)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            scheduler.step()
            losses.append(float(loss.detach()))
            if step % every == 0 or step == args.steps:
                history.append({"step": step, "train_loss": float(np.mean(losses)), **validate()})
                losses = []
            advance(1)
    network.eval()
    summary = {
        "format": FORMAT,
        "teacher": args.teacher,
        "input_size": args.input_size,
        "width": args.width,
        "head": args.head,
        "grab_map_weight": args.grab_map_weight,
        "drop_modes": args.drop_modes if args.head == "spatial" else None,
        "augment": args.augment,
        "shown_grabs_only": args.shown_grabs_only,
        "coordinates": args.coordinates,
        "starts": args.starts,
        "train_starts": int(len(np.unique(samples["seed"][train] * 2 + samples["kind"][train]))),
        "train_samples": int(len(train)),
        "held_out_samples": int(len(held)),
        "steps": args.steps,
        "batch_size": args.batch_size,
        "seed": args.seed,
        "training_seconds": time.perf_counter() - start,
        "git_revision": revision,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(args.out, meta=json.dumps(summary), **export_arrays(network))
    shipped = MotionNet(args.out)  # the numpy network, as the policy will run it
    predicted = shipped(images[held])
    errors = grab_drop_errors_cm(context, predicted, labels[held])
    with torch.no_grad():
        reference = torch.cat([network(x) for x in torch.split(held_inputs, 64)]).numpy()
    summary["validation"] = {
        "grab_error_cm_mean": float(errors[:, 0].mean()),
        "grab_error_cm_median": float(np.median(errors[:, 0])),
        "drop_error_cm_mean": float(errors[:, 1].mean()),
        "drop_error_cm_median": float(np.median(errors[:, 1])),
        "numpy_vs_torch_max": float(np.abs(predicted - np.clip(reference, -1, 1)).max()),
    }
    history_path = args.out.with_name(args.out.stem + "_history.json")
    history_path.write_text(json.dumps({**summary, "history": history}, indent=1))
    summary["path"] = str(args.out)
    return summary


def report(args: TrainMotionNet) -> None:
    """``clothlab train motion-net``: trains and prints the summary."""
    from rich.console import Console

    summary = train_motion_net(args)
    check = summary["validation"]
    Console().print(
        f"motion-net: {summary['train_samples']:,} images of {summary['train_starts']} starts, "
        f"{summary['training_seconds'] / 60:.1f} min; held-out grab error "
        f"{check['grab_error_cm_mean']:.1f} cm, drop error {check['drop_error_cm_mean']:.1f} cm "
        f"-> {summary['path']}"
    )
