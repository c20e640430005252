"""``clothlab train bc``: train the mixture-density behaviour-cloning policy from a dataset.

Re-creates the shipped weights (``src/clothlab/assets/bc_<cloth>_m<M>.npz``) with::

    clothlab train bc --out-dir src/clothlab/assets

which records the demonstration dataset first if ``--data`` does not exist yet.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from clothlab.checks import CommandConfig, require_flag
from clothlab.serialization import git_revision


@dataclass
class TrainBC(CommandConfig):
    """Train MDN behaviour cloning (seed 002) from recorded demonstrations."""

    data: Path = Path("data/pentagon-demos")
    """Dataset directory (`clothlab record`); recorded first if it does not exist."""
    record_episodes: int = 200
    """Episodes to record when the dataset does not exist."""
    cloth: str = "pentagon-0.35"
    """Cloth the dataset was recorded on."""
    components: tuple[int, ...] = (1, 7)
    """Gaussians M of each model to train (1 = the seed's Ours\\mdn ablation, 7 = Ours)."""
    sweep: tuple[int, ...] = ()
    """Also compare these M by validation loss (the seed's Fig. 6a), e.g. 1 2 3 5 7 9."""
    dagger_rounds: int = 1
    """Rounds of data aggregation: the freshly trained M=7 policy acts, the demonstrator labels
    the states it visits, and all models are retrained on the union."""
    dagger_episodes: int = 100
    """Episodes recorded per aggregation round."""
    out_dir: Path = Path("runs/bc")
    """Where the weights (bc_<cloth>_m<M>.npz), curves and sweep go."""
    epochs: int = 300
    """Training epochs."""
    seed: int = 0
    """Seed of initialization, split and augmentation."""
    progress: bool = True
    """Show progress bars."""

    def validate(self) -> None:
        for flag, value in (
            ("record-episodes", self.record_episodes),
            ("dagger-episodes", self.dagger_episodes),
            ("epochs", self.epochs),
        ):
            require_flag(flag, value >= 1, "must be >= 1", value)
        require_flag("dagger-rounds", self.dagger_rounds >= 0, "must be >= 0", self.dagger_rounds)
        require_flag("seed", self.seed >= 0, "must be >= 0", self.seed)
        require_flag(
            "components",
            all(m >= 1 for m in self.components) and self.components,
            "must be >= 1",
            self.components,
        )


def load_training_data(
    roots: list[Path],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Features (N, F), labels (N, 4) and episode ids (N,) of datasets, and the first's meta.

    The label of a step is the labeler's action where the dataset has one (DAgger), else the
    executed action: ``(u_pick, v_pick, u_place, v_place)``.
    """
    from clothlab.data import Dataset

    features, labels, episodes, metas = [], [], [], []
    for root in roots:
        dataset = Dataset(root)
        if dataset.meta.get("task") != "flatten" or "fabric" not in dataset.meta.get(
            "features", []
        ):
            raise ValueError(f"{root} is not a flattening dataset with fabric features")
        metas.append(dataset.meta)
        for i in range(len(dataset)):
            episode = dataset.episode(i)
            features.append(episode["feature.fabric"])
            labels.append(episode["label"] if "label" in episode else episode["action"])
            episodes.append(np.full(len(episode["action"]), len(episodes)))
    if not features:
        raise ValueError(f"{roots} hold no episodes; record some with `clothlab record`")
    return np.concatenate(features), np.concatenate(labels), np.concatenate(episodes), metas[0]


def train_bc(args: TrainBC) -> dict:
    """Trains one model per ``args.components`` (and the sweep); returns a summary."""
    from clothlab.data.record import RecordConfig, record

    revision = git_revision()  # the code that runs, before anything can change under it
    if not (args.data / "meta.json").is_file():
        record(
            RecordConfig(
                out=args.data,
                cloth=args.cloth,
                episodes=args.record_episodes,
                progress=args.progress,
            )
        )
    roots = [args.data]
    summary = _train_models(args, roots, args.components)
    for k in range(1, args.dagger_rounds + 1):
        root = args.data.with_name(f"{args.data.name}-dagger{k}")
        if not (root / "meta.json").is_file():
            actor = max(args.components)
            record(
                RecordConfig(
                    out=root,
                    policy="bc",
                    weights=args.out_dir / f"bc_{args.cloth}_m{actor}.npz",
                    labeler="demonstrator",
                    cloth=args.cloth,
                    episodes=args.dagger_episodes,
                    first_episode=args.record_episodes + (k - 1) * args.dagger_episodes,
                    progress=args.progress,
                )
            )
        roots.append(root)
        summary = _train_models(args, roots, args.components)
    if args.sweep:
        summary = _train_models(args, roots, tuple(sorted(set(args.sweep) | set(args.components))))
        sweep = {m: summary["models"][m]["validation_nll"] for m in sorted(args.sweep)}
        summary["sweep"] = sweep
        _plot_sweep(sweep, args.out_dir / "bc_sweep.png")
    summary["git_revision"] = revision
    (args.out_dir / "bc_training.json").write_text(json.dumps(summary, indent=2))
    return summary


def _train_models(args: TrainBC, roots: list[Path], components: tuple[int, ...]) -> dict:
    """Trains one MDN per M in ``components`` on the union of ``roots``; saves those in
    ``args.components``."""
    from clothlab.learning.mdn import MDNConfig, TrainConfig, count_parameters, save_mdn, train_mdn
    from clothlab.progress import progress_bar

    features, labels, episodes, meta = load_training_data(roots)
    cloth = meta.get("env", {}).get("cloth")
    if cloth != args.cloth:
        raise ValueError(f"{roots[0]} was recorded on {cloth}, not {args.cloth}")
    args.out_dir.mkdir(parents=True, exist_ok=True)
    train_config = TrainConfig(epochs=args.epochs, seed=args.seed)
    summary: dict = {
        "data": [str(r) for r in roots],
        "states": int(len(features)),
        "models": {},
    }
    curves = {}
    for m in sorted(components):
        model_config = MDNConfig(input_dim=features.shape[1], num_components=m)
        start = time.perf_counter()
        with progress_bar(args.progress, f"training MDN M={m}", args.epochs) as advance:
            result = train_mdn(
                features,
                labels,
                episodes,
                model_config,
                train_config,
                progress=lambda *_: advance(1),
            )
        entry = {
            "parameters": count_parameters(result.model),
            "validation_nll": result.final_validation_loss,
            "train_nll": float(np.mean(result.train_loss[-max(1, args.epochs // 10) :])),
            "seconds": time.perf_counter() - start,
        }
        curves[m] = result
        if m in args.components:
            path = args.out_dir / f"bc_{args.cloth}_m{m}.npz"
            save_mdn(
                result.model,
                path,
                {
                    "cloth": args.cloth,
                    "datasets": [str(r) for r in roots],
                    "states": int(len(features)),
                    "train": json.loads(json.dumps(asdict(replace(train_config)), default=str)),
                    "validation_nll": entry["validation_nll"],
                },
            )
            entry["weights"] = str(path)
        summary["models"][m] = entry
    _plot_curves(curves, args.out_dir / "bc_training.png")
    return summary


def _plot_curves(curves, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for m, result in curves.items():
        (line,) = ax.plot(result.train_loss, alpha=0.5, label=f"M={m} train")
        ax.plot(result.validation_loss, color=line.get_color(), label=f"M={m} validation")
    ax.set_xlabel("epoch")
    ax.set_ylabel("negative log-likelihood (eq. 9)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_sweep(sweep: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    ax.plot(list(sweep), list(sweep.values()), "o-")
    ax.set_xlabel("Gaussians M")
    ax.set_ylabel("validation NLL")
    ax.set_title("MDN components (cf. seed 002 Fig. 6a)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
