"""``clothlab bench fold``: pick/place point errors on layer images (seed 001, Table 1).

The seed evaluates its CNN and AML regressors on the 10 test images of its dataset
(images 10000-10009) and reports each coordinate's absolute error, mean ± std over those
"10 runs", with AML's misses as its uncertainty. This suite does the same on a test split
(``--runs 10``; ``--runs 1000`` for statistics): ``--split synthetic``, the seed's style
(:mod:`clothlab.perception.fold_images`, from image 10000), ``--split rendered``, folds
simulated and seen through a noisy depth camera (:mod:`clothlab.perception.fold_render`,
from image 10000), or the first ``--runs`` images of any folder in the seed's format
(``--data``, e.g. the seed's own test set). It adds the percentage of correct points: PCK@r,
the fraction of pick and place points within r px (Euclidean) of their labels.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from clothlab.bench import Suite, git_revision
from clothlab.checks import CommandConfig, require_flag, require_writable
from clothlab.policies import POLICIES
from clothlab.serialization import jsonable, machine

COORDINATES = ("pick_x", "pick_y", "place_x", "place_y")
PCK_RADII = (2, 5)
TEST_FIRST_INDEX = 10000


@dataclass
class FoldBench(CommandConfig):
    """Pick/place point errors of a fold regressor on held-out layer images (seed 001)."""

    model: str = "cnn"
    """cnn, aml (the shipped regressors), geometric (engineered, no learning), fixed (the best
    constant answer) or random."""
    weights: Path | None = None
    """A `clothlab train fold` file to evaluate instead of the shipped cnn/aml model."""
    runs: int = 10
    """Test images (the seed: 10, images 10000-10009)."""
    split: str = "synthetic"
    """synthetic (the seed's style) or rendered (simulated folds, depth camera, layer
    pipeline); both from image 10000."""
    depth_noise: float = 0.003
    """rendered split: standard deviation of the depth camera's Gaussian noise [m]."""
    data: Path | None = None
    """A folder in the seed's format (image<N>.png + labels.txt): its first --runs images,
    instead of --split."""
    num_envs: int = 100
    """Images per policy call."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        names = sorted(POLICIES["fake-folding"])
        require_flag("model", self.model in names, f"must be one of {names}", self.model)
        if self.weights is not None:
            require_flag(
                "model",
                self.model in ("cnn", "aml"),
                "must be cnn or aml with --weights",
                self.model,
            )
        require_flag("runs", self.runs >= 1, "must be >= 1", self.runs)
        splits = ["rendered", "synthetic"]
        require_flag("split", self.split in splits, f"must be one of {splits}", self.split)
        noise = self.depth_noise
        require_flag("depth-noise", 0 <= noise <= 0.02, "must lie in [0, 0.02] m", noise)
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_writable("json", self.json)


def test_images(args: FoldBench):
    """The evaluated images: the first ``runs`` of ``--data`` or of the test split."""
    from clothlab.perception.fold_dataset import read_fold_dataset
    from clothlab.perception.fold_images import synthetic_folds
    from clothlab.perception.fold_render import RenderedFoldConfig, rendered_folds
    from clothlab.progress import progress_bar

    if args.data is None and args.split == "synthetic":
        return synthetic_folds(args.runs, seed=0, first_index=TEST_FIRST_INDEX)
    if args.data is None:
        config = RenderedFoldConfig(depth_noise=args.depth_noise)
        with progress_bar(args.progress, "simulating folds", args.runs) as advance:
            return rendered_folds(args.runs, 0, TEST_FIRST_INDEX, config, lambda: advance(1))
    dataset = read_fold_dataset(args.data)
    if len(dataset) < args.runs:
        raise ValueError(f"--data {args.data} holds {len(dataset)} images, fewer than --runs")
    return dataset.subset(np.arange(args.runs))


def _mean_std(values: np.ndarray) -> list[float]:
    return [float(values.mean()), float(values.std())]


def run_fold_bench(args: FoldBench) -> dict:
    """Runs the evaluation and returns the JSON-ready results."""
    from clothlab.policies import policy_class
    from clothlab.progress import progress_bar
    from clothlab.tasks.fake_folding import pixels_from_actions

    revision = git_revision()
    dataset = test_images(args)
    cls = policy_class("fake-folding", args.model)
    kwargs = {"weights": args.weights} if args.weights is not None else {}
    batch = min(args.num_envs, args.runs)
    policy = cls(None, batch, **kwargs)
    grey = dataset.grey()
    predictions, misses = [], []
    start = time.perf_counter()
    with progress_bar(args.progress, f"fold: {args.model}", args.runs) as advance:
        for first in range(0, args.runs, batch):
            indices = np.arange(first, min(first + batch, args.runs))
            env_ids = np.arange(len(indices))
            policy.reset(env_ids, indices)  # image k's random answer depends only on k
            actions = policy.act(grey[indices], env_ids)
            predictions.append(np.round(pixels_from_actions(actions)))
            if hasattr(policy, "last_misses"):
                misses.append(policy.last_misses)
            advance(len(indices))
    seconds = time.perf_counter() - start
    pixels = np.concatenate(predictions)
    errors = np.abs(pixels - dataset.labels)
    distances = np.linalg.norm((pixels - dataset.labels).reshape(-1, 2, 2), axis=2)
    results: dict[str, Any] = {"model": args.model, "runs": args.runs}
    for k, name in enumerate(COORDINATES):
        results[f"{name}_error"] = _mean_std(errors[:, k])
    for radius in PCK_RADII:
        results[f"pck{radius}"] = float(np.mean(distances <= radius))
        results[f"pick_pck{radius}"] = float(np.mean(distances[:, 0] <= radius))
        results[f"place_pck{radius}"] = float(np.mean(distances[:, 1] <= radius))
    if misses:
        all_misses = np.concatenate(misses)
        for k, name in enumerate(COORDINATES):
            results[f"{name}_misses"] = _mean_std(all_misses[:, k].astype(float))
    results.update(
        {
            "data": str(args.data) if args.data is not None else f"{args.split} test split",
            "images_per_second": args.runs / max(seconds, 1e-9),
            "images": [
                {"name": name, "label": dataset.labels[i].tolist(), "pixels": pixels[i].tolist()}
                for i, name in enumerate(dataset.names)
            ],
            "config": jsonable(asdict(args)),
            "git_revision": revision,
            "machine": machine(),
        }
    )
    return results


def fold_table(args: FoldBench, results: dict) -> Any:
    """The results as a rich table (the seed's Table 1 layout)."""
    from rich.table import Table

    table = Table(title=f"fold: {args.model} on {args.runs} images of the {results['data']}")
    table.add_column("coordinate")
    table.add_column("error [px]")
    if f"{COORDINATES[0]}_misses" in results:
        table.add_column("misses")
    for name in COORDINATES:
        mean, std = results[f"{name}_error"]
        row = [name.replace("_", " "), f"{mean:.2f} ± {std:.2f}"]
        if f"{name}_misses" in results:
            row.append("{:.1f} ± {:.1f}".format(*results[f"{name}_misses"]))
        table.add_row(*row)
    for radius in PCK_RADII:
        row = [f"PCK@{radius} px", f"{results[f'pck{radius}']:.1%}"]
        table.add_row(*(row + [""] * (len(table.columns) - 2)))
    return table


SUITE = Suite(FoldBench, run_fold_bench, fold_table, ("fake-folding",))
