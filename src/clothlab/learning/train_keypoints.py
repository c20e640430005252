"""``clothlab train keypoints``: the towel-corner detector of seed ``003_6657a2c65b0f0622.txt``.

As in the seed (after Lips et al.), the corners become Gaussian blobs on a target heatmap and
the network regresses the heatmap with pixel-wise binary cross-entropy. The seed's network is
a U-Net with a pretrained MaxViT encoder trained on 10,000 synthetic images; here it is the
U-Net-style :class:`clothlab.learning.grasp_net.EncoderDecoder` trained from scratch on the
rendered images of ``clothlab record keypoints`` (no pretrained weights: no downloads, and a
model that 2 CPU cores train in minutes), 128 px inputs.

Augmentations (training only): mirror flips and, for top-down views, quarter turns (labels
moved with the image), brightness, contrast and per-channel gain, pixel noise.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from clothlab.checks import CommandConfig, require_flag
from clothlab.learning.grasp_net import EncoderDecoder
from clothlab.perception.heatmaps import gaussian_heatmap
from clothlab.perception.keypoints import (
    DEFAULT_WEIGHTS,
    KeypointDetector,
    network_input,
    to_input_pixels,
)


@dataclass
class TrainKeypoints(CommandConfig):
    """Train the towel-corner keypoint detector on a `clothlab record keypoints` dataset."""

    data: Path = Path("data/keypoints")
    """Dataset directory (records it first with the default settings if missing)."""
    out: Path = DEFAULT_WEIGHTS
    """Detector file to write (the shipped detector by default)."""
    epochs: int = 24
    """Passes over the training images."""
    batch_size: int = 16
    """Images per step."""
    learning_rate: float = 2e-3
    """Adam's initial step size (cosine decay to zero)."""
    width: int = 16
    """Channels of the first level (then x2, x4, x4)."""
    input_size: int = 128
    """Side of the network's square input [px]."""
    sigma: float = 1.5
    """Blob standard deviation of the targets [input px]."""
    crop_margin: float | None = None
    """If set, the network sees the square around the towel's pixels, this fraction of the
    towel's extent wider on each side, not the whole image (the pipeline's laid-down towels
    then fill the input instead of a quarter of it)."""
    validation_fraction: float = 0.1
    """States held out for validation (all renders of a state together)."""
    seed: int = 0
    """Seed of initialization, shuffling and augmentation."""
    threads: int = 2
    """CPU threads of torch."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        require_flag("epochs", self.epochs >= 1, "must be >= 1", self.epochs)
        require_flag("batch-size", self.batch_size >= 1, "must be >= 1", self.batch_size)
        require_flag("learning-rate", self.learning_rate > 0, "must be > 0", self.learning_rate)
        require_flag("width", self.width >= 4, "must be >= 4", self.width)
        require_flag(
            "input-size", self.input_size % 8 == 0, "must be a multiple of 8", self.input_size
        )
        require_flag("sigma", self.sigma > 0, "must be > 0", self.sigma)
        margin = self.crop_margin
        require_flag(
            "crop-margin", margin is None or 0 <= margin <= 1, "must lie in [0, 1]", margin
        )
        require_flag("threads", self.threads >= 1, "must be >= 1", self.threads)
        fraction = self.validation_fraction
        require_flag("validation-fraction", 0 <= fraction < 1, "must lie in [0, 1)", fraction)


def load_dataset(directory: Path) -> dict:
    """All ``<towel>_<kind>.npz`` files of a recording, concatenated: ``rgb``, ``corners``,
    ``visible``, ``mask``, ``seed``, ``kind`` (N,) and ``towel`` (N,)."""
    files = sorted(Path(directory).glob("*.npz"))
    if not files:
        raise FileNotFoundError(
            f"no keypoint images in {directory}; record them with `clothlab record keypoints`"
        )
    keys = ("rgb", "corners", "visible", "mask", "seed", "kind", "towel")
    parts: dict[str, list] = {k: [] for k in keys}
    for path in files:
        towel, kind = path.stem.rsplit("_", 1)
        with np.load(path) as data:
            for key in ("rgb", "corners", "visible", "mask", "seed"):
                parts[key].append(data[key])
            parts["kind"].append(np.full(len(data["seed"]), kind))
            parts["towel"].append(np.full(len(data["seed"]), towel))
    return {k: np.concatenate(v) for k, v in parts.items()}


def targets(corners, visible, shape, input_size: int, sigma: float, boxes=None) -> np.ndarray:
    """Heatmap targets of a batch, shape (N, 1, S, S) float32 (``boxes``: each image's
    window the network sees, :class:`CropBox` or ``None``)."""
    out = np.zeros((len(corners), 1, input_size, input_size), dtype=np.float32)
    boxes = [None] * len(corners) if boxes is None else boxes
    for n, (points, seen, box) in enumerate(zip(corners, visible, boxes, strict=True)):
        inside = to_input_pixels(points[seen], input_size, shape, box)
        out[n, 0] = gaussian_heatmap(inside, (input_size, input_size), sigma)
    return out


def augment(x: np.ndarray, y: np.ndarray, top_down: bool, rng: np.random.Generator):
    """One random flip / quarter turn (same for input and target) and photometric noise of a
    sample: x (3, S, S), y (1, S, S)."""
    if rng.random() < 0.5:
        x, y = x[:, :, ::-1], y[:, :, ::-1]
    if top_down:
        if rng.random() < 0.5:
            x, y = x[:, ::-1], y[:, ::-1]
        turns = int(rng.integers(4))
        x, y = np.rot90(x, turns, axes=(1, 2)), np.rot90(y, turns, axes=(1, 2))
    gain = rng.uniform(0.8, 1.2) * rng.uniform(0.9, 1.1, (3, 1, 1))
    shift = rng.uniform(-0.4, 0.4)
    x = x * gain + shift + rng.normal(0.0, 0.08, x.shape)
    return np.ascontiguousarray(x, dtype=np.float32), np.ascontiguousarray(y)


def _split(seeds: np.ndarray, towels: np.ndarray, fraction: float, rng) -> np.ndarray:
    states = np.unique(np.char.add(towels.astype(str), seeds.astype(str)))
    held = set(rng.choice(states, int(round(fraction * len(states))), replace=False).tolist())
    return np.array([f"{t}{s}" in held for t, s in zip(towels, seeds, strict=True)])


def train_keypoints(config: TrainKeypoints) -> dict:
    """Trains and writes the detector; returns a summary with the validation loss."""
    from clothlab.progress import progress_bar

    if not Path(config.data).is_dir() or not any(Path(config.data).glob("*.npz")):
        from clothlab.data.keypoints import RecordKeypoints, record_keypoints

        record_keypoints(RecordKeypoints(out=Path(config.data), progress=config.progress))
    began = time.perf_counter()
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    data = load_dataset(config.data)
    shape = data["rgb"].shape[1:3]
    # Weights come after training; the detector's settings already give each image's window.
    detector = KeypointDetector(
        {}, config.width, config.input_size, config.sigma, crop_margin=config.crop_margin
    )
    boxes = [detector.window(mask, shape) for mask in data["mask"]]
    inputs = np.stack(
        [
            network_input(image, config.input_size, box)
            for image, box in zip(data["rgb"], boxes, strict=True)
        ]
    )
    labels = targets(
        data["corners"], data["visible"], shape, config.input_size, config.sigma, boxes
    )
    held = _split(data["seed"], data["towel"], config.validation_fraction, rng)
    train, valid = np.flatnonzero(~held), np.flatnonzero(held)
    top_down = data["kind"] != "hanging"
    net = EncoderDecoder(3, 1, config.width)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    steps_per_epoch = max(1, len(train) // config.batch_size)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(
        optimizer, config.epochs * steps_per_epoch
    )
    loss_fn = torch.nn.BCEWithLogitsLoss()
    history = []
    with progress_bar(config.progress, "train keypoints", config.epochs) as advance:
        for epoch in range(config.epochs):
            net.train()
            order = rng.permutation(train)
            losses = []
            for step in range(steps_per_epoch):
                batch = order[step * config.batch_size : (step + 1) * config.batch_size]
                pairs = [augment(inputs[i], labels[i], top_down[i], rng) for i in batch]
                x = torch.from_numpy(np.stack([p[0] for p in pairs]))
                y = torch.from_numpy(np.stack([p[1] for p in pairs]))
                loss = loss_fn(net(x), y)
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                schedule.step()
                losses.append(loss.item())
            entry = {"epoch": epoch + 1, "train_loss": float(np.mean(losses))}
            if len(valid):
                net.eval()
                with torch.no_grad():
                    logits = torch.cat(
                        [
                            net(torch.from_numpy(inputs[valid[i : i + 64]]))
                            for i in range(0, len(valid), 64)
                        ]
                    )
                    entry["validation_loss"] = float(
                        loss_fn(logits, torch.from_numpy(labels[valid]))
                    )
            history.append(entry)
            advance(1)
    params = {k: v.detach().numpy().copy() for k, v in net.state_dict().items()}
    from clothlab.serialization import git_revision, jsonable

    summary = {
        "git_revision": git_revision(),
        "command": "clothlab train keypoints",
        "train_images": int(len(train)),
        "validation_images": int(len(valid)),
        "history": history,
        "seconds": time.perf_counter() - began,
        "config": jsonable(asdict(config)),
    }
    detector.params = params
    detector.info = {k: v for k, v in summary.items() if k != "history"}
    detector.save(config.out)
    history_path = Path(config.out).with_name(Path(config.out).stem + "_training.json")
    history_path.write_text(json.dumps(summary, indent=2))
    summary["path"] = str(config.out)
    return summary
