"""Training loop, augmentations and export of the grasp-point network
(:mod:`clothlab.learning.grasp_net`); ``clothlab train grasp-net``."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from clothlab.checks import CommandConfig, require_flag
from clothlab.learning.grasp_net import (
    ASSETS,
    GraspNet,
    angle_targets,
    canonical,
    grasp_labels,
    make_targets,
)
from clothlab.perception.grasp_points import GraspNetSpec, network_input

MIRROR = np.diag([-1.0, 1.0, 1.0])


@dataclass
class TrainGraspNet(CommandConfig):
    """Train the grasp-point network on a `clothlab record unfold-air` dataset."""

    data: Path = Path("data/unfold-air")
    """Dataset directory (searched recursively for .npz files)."""
    out: Path = ASSETS / "grasp_net.npz"
    """Model file to write (the shipped full model by default)."""
    dof: int = 6
    """6: three Euler angles; 3: in-plane angle only (the seed's 3-DoF row)."""
    depth: bool = True
    """RGB-D input (else RGB; depth is still used for the grasp's 3-D point)."""
    segmentation: bool = True
    """The cloth mask from depth as an input channel."""
    crop: bool = True
    """Crop the image around the holding gripper."""
    random_background: bool = False
    """Random-background augmentation."""
    epochs: int = 16
    """Passes over the training images."""
    batch_size: int = 8
    """Images per step."""
    learning_rate: float = 1e-3
    """Adam's initial step size (poly decay, power 0.9)."""
    width: int = 16
    """Channels of the first level (then x2, x4, x4)."""
    validation_fraction: float = 0.1
    """States held out for validation (by seed, all renders of a state together)."""
    seed: int = 0
    """Seed of initialization, shuffling and augmentation."""
    threads: int = 2
    """CPU threads of torch (1 to train two models side by side)."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        require_flag("dof", self.dof in (3, 6), "must be 3 or 6", self.dof)
        require_flag("epochs", self.epochs >= 1, "must be >= 1", self.epochs)
        require_flag("batch-size", self.batch_size >= 1, "must be >= 1", self.batch_size)
        require_flag("learning-rate", self.learning_rate > 0, "must be > 0", self.learning_rate)
        require_flag("width", self.width >= 4, "must be >= 4", self.width)
        require_flag("threads", self.threads >= 1, "must be >= 1", self.threads)
        fraction = self.validation_fraction
        require_flag("validation-fraction", 0 <= fraction < 1, "must lie in [0, 1)", fraction)

    @property
    def spec(self) -> GraspNetSpec:
        return GraspNetSpec(self.dof, self.depth, self.segmentation, self.crop, self.width)


@dataclass
class Sample:
    """One training image: input (C, H, W), true cloth mask, grasp points in the window."""

    x: np.ndarray
    mask: np.ndarray
    points: np.ndarray
    rotations: np.ndarray
    seed: int


def load_samples(spec: GraspNetSpec, directory: Path) -> list[Sample]:
    """Every render of every state with at least one grasp point."""
    files = sorted(Path(directory).rglob("*.npz"))
    if not files:
        raise FileNotFoundError(
            f"no .npz files under {directory}; record them with `clothlab record unfold-air`"
        )
    samples = []
    for path in files:
        try:
            data = dict(np.load(path))
        except (OSError, ValueError) as error:
            raise ValueError(f"{path} is not a readable unfold-air dataset file: {error}") from None
        for i in range(len(data["seed"])):
            state = {k: v[i] for k, v in data.items()}
            pixels, rotations = grasp_labels(state)
            if not len(pixels):
                continue
            for r in range(state["rgb"].shape[0]):
                observation = {**state, "rgb": state["rgb"][r]}
                x, window = network_input(spec, observation)
                inside = window.contains(pixels)
                if not inside.any():
                    continue
                local = window.to_input(pixels[inside])
                mask = window.extract(state["mask"].astype(np.float32), pool="max")
                samples.append(
                    Sample(x.astype(np.float16), mask, local, rotations[inside], int(state["seed"]))
                )
    return samples


def augment(spec: GraspNetSpec, sample: Sample, rng: np.random.Generator, background: bool):
    """A randomly augmented copy: ``(x, mask, points, rotations)``."""
    x = sample.x.astype(np.float32)
    mask, points, rotations = sample.mask.copy(), sample.points.copy(), sample.rotations.copy()
    _, h, w = x.shape
    if rng.random() < 0.5:  # mirror image and grasps
        x, mask = x[:, :, ::-1].copy(), mask[:, ::-1].copy()
        points[:, 0] = w - 1 - points[:, 0]
        rotations = np.array([canonical(MIRROR @ r @ MIRROR) for r in rotations])
    if background:
        coarse = rng.uniform(-0.5, 0.5, (3, 4, 6)).astype(np.float32)
        field = np.kron(coarse, np.ones((int(np.ceil(h / 4)), int(np.ceil(w / 6)))))[:, :h, :w]
        field += rng.normal(0.0, 0.08, (3, h, w)).astype(np.float32)
        x[:3] = np.where(mask[None] > 0.5, x[:3], np.clip(field, -0.5, 0.5))
    gain = rng.uniform(0.8, 1.2, (3, 1, 1)).astype(np.float32)
    x[:3] = np.clip((x[:3] + 0.5) * gain + rng.uniform(-0.1, 0.1, (3, 1, 1)) - 0.5, -0.5, 0.5)
    if spec.depth:
        valid = x[3] != 0
        x[3] += np.where(valid, rng.normal(0.0, 0.01, (h, w)), 0.0).astype(np.float32)
    du, dv = rng.integers(-3, 4, 2)
    x = np.roll(x, (int(dv), int(du)), axis=(1, 2))
    mask = np.roll(mask, (int(dv), int(du)), axis=(0, 1))
    points = points + np.array([du, dv], dtype=float)
    return x, mask, points, rotations


def _losses(net: GraspNet, spec: GraspNetSpec, output, targets, weights) -> torch.Tensor:
    a = spec.angle_channels
    direction = (weights[:, 0:1] * (output[:, 0:2] - targets[:, 0:2]).abs()).sum((1, 2, 3))
    distance = (weights[:, 1] * (output[:, 2] - targets[:, 2]).abs()).sum((1, 2))
    angle = (weights[:, 2:3] * (output[:, 3 : 3 + a] - targets[:, 3 : 3 + a]).abs()).sum((1, 2, 3))
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        output[:, -1], targets[:, -1], reduction="none"
    )
    segmentation = (weights[:, 3] * bce).sum((1, 2))
    terms = torch.stack([direction, distance, angle, segmentation], dim=1).mean(0)
    s = net.log_vars
    return (0.5 * (torch.exp(-s) * terms + s)).sum(), terms.detach()


def train_grasp_net(config: TrainGraspNet) -> dict:
    """Trains, validates and writes the model; returns a summary."""
    from clothlab.policies.grasp_net import GraspNetModel, validation_errors
    from clothlab.progress import progress_bar
    from clothlab.serialization import git_revision, machine

    revision = git_revision()
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    rng = np.random.default_rng(config.seed)
    spec = config.spec
    samples = load_samples(spec, config.data)
    seeds = np.unique([s.seed for s in samples])
    held_out = set(rng.permutation(seeds)[: int(round(config.validation_fraction * len(seeds)))])
    train = [s for s in samples if s.seed not in held_out]
    validation = [s for s in samples if s.seed in held_out]
    if not train:
        raise ValueError(f"no training images with grasp points under {config.data}")
    net = GraspNet(spec)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    steps_per_epoch = int(np.ceil(len(train) / config.batch_size))
    total = config.epochs * steps_per_epoch
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: (1.0 - min(step, total - 1) / total) ** 0.9
    )
    history = []
    began = time.perf_counter()
    with progress_bar(config.progress, "train grasp-net", config.epochs) as advance:
        for epoch in range(config.epochs):
            order = rng.permutation(len(train))
            sums = np.zeros(4)
            for start in range(0, len(order), config.batch_size):
                batch = [train[i] for i in order[start : start + config.batch_size]]
                xs, ts, ws = [], [], []
                for sample in batch:
                    x, mask, points, rotations = augment(
                        spec, sample, rng, config.random_background
                    )
                    t, w = make_targets(
                        spec, x.shape[1:], points, angle_targets(spec, rotations), mask
                    )
                    xs.append(x), ts.append(t), ws.append(w)
                output = net(torch.from_numpy(np.stack(xs)))
                loss, terms = _losses(
                    net,
                    spec,
                    output,
                    torch.from_numpy(np.stack(ts)),
                    torch.from_numpy(np.stack(ws)),
                )
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                schedule.step()
                sums += terms.numpy() * len(batch)
            history.append({"epoch": epoch + 1, "losses": (sums / len(train)).tolist()})
            advance(1)
    seconds = time.perf_counter() - began
    model = GraspNetModel.from_torch(net, spec)
    errors = validation_errors(model, validation) if validation else {}
    summary = {
        "spec": asdict(spec),
        "train_images": len(train),
        "validation_images": len(validation),
        "validation": errors,
        "seconds": seconds,
        "history": history,
        "config": {k: str(v) for k, v in asdict(config).items()},
        "git_revision": revision,
        "machine": machine(),
    }
    model.save(config.out, summary)
    history = Path(config.out).with_name(Path(config.out).stem + "_training.json")
    history.write_text(summary_json(summary))
    summary["path"] = str(config.out)
    summary["history_path"] = str(history)
    return summary


def summary_json(summary: dict) -> str:
    """The summary as JSON text."""
    return json.dumps(summary, indent=2)
