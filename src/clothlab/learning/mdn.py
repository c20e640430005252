"""Mixture density network behaviour cloning (seed ``002_6fc9697f4ebe333d.txt``, III.C).

A fully connected network ``h`` maps the fabric feature to M isotropic Gaussians over the
4-D pick-and-place vector p = (u_pick, v_pick, u_place, v_place): weights
``alpha = softmax(h_alpha)`` (eq. 7), means ``mu = h_mu`` (eq. 5) and standard deviations
``sigma = exp(h_sigma)`` (eq. 6). Training minimizes the mean negative log-likelihood of the
demonstrated p (eqs. 8-9). Hidden layers use He initialization.

Weights are saved as ``.npz`` (arrays only) with a JSON ``meta`` entry, and run without
torch in ``clothlab.policies.bc`` (a numpy forward pass), so the shipped policy needs only
the base install.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from clothlab.learning.augment import AugmentConfig, augment
from clothlab.perception import relative_to_edge

OUTPUT_DIM = 4  # (u_pick, v_pick, u_place, v_place)
LOG_SIGMA_RANGE = (-6.0, 1.0)


@dataclass(frozen=True)
class MDNConfig:
    """Architecture.

    Attributes:
        input_dim: Feature length (18 for the pentagon).
        num_components: Gaussians M (the seed's sweep found 7).
        hidden: Widths of the hidden layers (the default has ~45 k parameters at M = 7).
        relative: The network sees features and predicts pick and place relative to the edge
            region's centre (``clothlab.perception.relative_to_edge``); training and the
            policy convert.
    """

    input_dim: int = 18
    num_components: int = 7
    hidden: tuple[int, ...] = (136, 136, 136)
    relative: bool = True

    def __post_init__(self) -> None:
        if self.input_dim < 1 or self.num_components < 1 or not self.hidden:
            raise ValueError("input_dim, num_components and hidden must be positive")


class MDN(nn.Module):
    """The network; ``forward`` returns log-weights (B, M), means (B, M, 4), log-sigmas (B, M).

    With ``config.relative`` its inputs and means are in edge-relative coordinates
    (``to_network`` converts samples)."""

    def __init__(self, config: MDNConfig) -> None:
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        width = config.input_dim
        for hidden in config.hidden:
            linear = nn.Linear(width, hidden)
            nn.init.kaiming_normal_(linear.weight, nonlinearity="relu")  # He initialization
            nn.init.zeros_(linear.bias)
            layers += [linear, nn.ReLU()]
            width = hidden
        self.body = nn.Sequential(*layers)
        m = config.num_components
        self.head = nn.Linear(width, m * (2 + OUTPUT_DIM))
        nn.init.xavier_uniform_(self.head.weight, gain=0.5)
        nn.init.zeros_(self.head.bias)

    def forward(self, x: torch.Tensor):
        m = self.config.num_components
        out = self.head(self.body(x))
        log_alpha = torch.log_softmax(out[:, :m], dim=-1)
        mu = out[:, m : m * (1 + OUTPUT_DIM)].reshape(-1, m, OUTPUT_DIM)
        log_sigma = out[:, m * (1 + OUTPUT_DIM) :].clamp(*LOG_SIGMA_RANGE)
        return log_alpha, mu, log_sigma


def to_network(config: MDNConfig, features: np.ndarray, labels: np.ndarray):
    """Samples in the network's coordinates: edge-relative with ``config.relative``."""
    if not config.relative:
        return features, labels
    relative, centre = relative_to_edge(features)
    return relative, (labels - np.tile(centre, 2)).astype(np.float32)


def mdn_nll(log_alpha, mu, log_sigma, target) -> torch.Tensor:
    """Mean negative log-likelihood of ``target`` (B, 4) under the mixture (eq. 9)."""
    squared = ((target[:, None, :] - mu) ** 2).sum(-1)
    log_normal = (
        -0.5 * OUTPUT_DIM * math.log(2 * math.pi)
        - OUTPUT_DIM * log_sigma
        - 0.5 * squared * torch.exp(-2 * log_sigma)
    )
    return -torch.logsumexp(log_alpha + log_normal, dim=-1).mean()


@dataclass(frozen=True)
class TrainConfig:
    """Optimization.

    Attributes:
        epochs: Passes over the (freshly augmented) training set.
        batch_size: Samples per gradient step.
        learning_rate: Adam step size.
        weight_decay: L2 penalty.
        validation_fraction: Share of *episodes* held out for the validation loss.
        seed: Seed of initialization, split, shuffling and augmentation.
        augment: Augmentation ranges (``None``: no augmentation).
    """

    epochs: int = 300
    batch_size: int = 128
    learning_rate: float = 1e-3
    weight_decay: float = 1e-5
    validation_fraction: float = 0.15
    seed: int = 0
    augment: AugmentConfig | None = field(default_factory=AugmentConfig)


@dataclass
class TrainResult:
    """A trained model with its loss curves."""

    model: MDN
    train_loss: list[float]
    validation_loss: list[float]

    @property
    def final_validation_loss(self) -> float:
        """Mean of the last 10 % of the validation curve (less noisy than the last value)."""
        tail = self.validation_loss[-max(1, len(self.validation_loss) // 10) :]
        return float(np.mean(tail)) if tail else float("nan")


def train_mdn(
    features: np.ndarray,
    labels: np.ndarray,
    episode_ids: np.ndarray,
    model_config: MDNConfig,
    config: TrainConfig | None = None,
    progress=None,
) -> TrainResult:
    """Trains an MDN on (feature, pick-and-place) samples.

    Args:
        features: Inputs, shape (N, input_dim).
        labels: Targets, shape (N, 4).
        episode_ids: Episode of each sample, shape (N,) (the validation split is by episode).
        model_config: Architecture.
        config: Optimization.
        progress: Optional callback ``progress(epoch, train_loss, validation_loss)``.

    Returns:
        The model and its per-epoch losses.
    """
    config = config or TrainConfig()
    features = np.asarray(features, np.float32)
    labels = np.asarray(labels, np.float32)
    if features.ndim != 2 or features.shape[1] != model_config.input_dim:
        raise ValueError(
            f"features must have shape (N, {model_config.input_dim}), got {features.shape}"
        )
    if labels.shape != (len(features), OUTPUT_DIM):
        raise ValueError(f"labels must have shape ({len(features)}, 4), got {labels.shape}")
    if not (np.all(np.isfinite(features)) and np.all(np.isfinite(labels))):
        raise ValueError("features or labels contain NaN or infinite values")
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    episodes = np.unique(episode_ids)
    num_held_out = int(round(config.validation_fraction * len(episodes)))
    if config.validation_fraction > 0 and len(episodes) > 1:
        num_held_out = max(1, num_held_out)  # always some validation data
    held_out = rng.permutation(episodes)[:num_held_out]
    validation = np.isin(episode_ids, held_out)
    train_x, train_y = features[~validation], labels[~validation]
    val_x, val_y = map(
        torch.from_numpy, to_network(model_config, features[validation], labels[validation])
    )
    model = MDN(model_config)
    optimizer = torch.optim.Adam(
        model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
    )
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, max(1, config.epochs))
    train_curve, val_curve = [], []
    for epoch in range(config.epochs):
        x, y = train_x, train_y
        if config.augment is not None:
            x, y = augment(train_x, train_y, rng, config.augment)
        x, y = to_network(model_config, x, y)
        order = rng.permutation(len(x))
        model.train()
        total = 0.0
        for start in range(0, len(x), config.batch_size):
            batch = order[start : start + config.batch_size]
            loss = mdn_nll(*model(torch.from_numpy(x[batch])), torch.from_numpy(y[batch]))
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(batch)
        schedule.step()
        train_curve.append(total / len(x))
        model.eval()
        with torch.no_grad():
            val = float(mdn_nll(*model(val_x), val_y)) if len(val_x) else float("nan")
        val_curve.append(val)
        if progress is not None:
            progress(epoch, train_curve[-1], val)
    return TrainResult(model, train_curve, val_curve)


def save_mdn(model: MDN, path: Path | str, meta: dict) -> None:
    """Writes the weights (``layer{i}_weight``/``_bias``, torch layout) and ``meta`` JSON."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    linears = [m for m in model.modules() if isinstance(m, nn.Linear)]
    arrays = {}
    for i, linear in enumerate(linears):
        arrays[f"layer{i}_weight"] = linear.weight.detach().numpy().astype(np.float32)
        arrays[f"layer{i}_bias"] = linear.bias.detach().numpy().astype(np.float32)
    full_meta = {"format": "clothlab-mdn-1", "model": asdict(model.config), **meta}
    arrays["meta"] = np.array(json.dumps(full_meta))
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
