"""``clothlab bench keypoints``: the towel-corner detector on held-out rendered images.

The images are drawn like ``clothlab record keypoints`` draws its dataset (the 12 towels of
seed 003 flat, deformed and hanging, domain-randomized looks and camera poses) but from seeds
below the recordings' (:data:`clothlab.data.keypoints.RECORD_SEED`), so no state or look is
seen in training. Scores: PCK@r (share of visible corners with a detection within r px of
the 256 px image: 4 px is about 2 cm on the table, 10 px 5 cm, 20 px 10 cm) and average
precision at 10 px, per kind of state and over all.

Detectors: ``net`` (the shipped network, or ``--weights``), ``mask-polygon`` (engineered: the
four vertices of a polygon fitted to the cloth's outline, from the rendered cloth mask, as a
depth segmentation gives it) and ``random`` (four points anywhere in the image).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from clothlab.bench import Suite, git_revision
from clothlab.checks import CommandConfig, require_flag, require_writable
from clothlab.serialization import jsonable, machine

DETECTORS = ("net", "mask-polygon", "random")
PCK_RADII = (4, 10, 20)
AP_RADIUS = 10


@dataclass
class KeypointBench(CommandConfig):
    """Corner keypoints on held-out rendered towel images: PCK and average precision."""

    detector: str = "net"
    """net (the shipped detector), mask-polygon (engineered, from the cloth mask) or random."""
    weights: Path | None = None
    """A `clothlab train keypoints` file to evaluate instead of the shipped one (net)."""
    states: int = 4
    """States per towel and kind (12 towels; flat, deformed, hanging, or laid on request)."""
    renders: int = 2
    """Images per state."""
    kinds: tuple[str, ...] = ("flat", "deformed", "hanging")
    """Kinds of state."""
    first_seed: int = 0
    """Seed of the first state (below the recordings' seeds)."""
    threshold: float = 0.3
    """net: least heatmap score of a detection."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        from clothlab.data.keypoints import KINDS, RECORD_SEED

        require_flag(
            "detector", self.detector in DETECTORS, f"must be one of {DETECTORS}", self.detector
        )
        if self.weights is not None:
            require_flag(
                "detector", self.detector == "net", "must be net with --weights", self.detector
            )
        require_flag("states", self.states >= 1, "must be >= 1", self.states)
        require_flag("renders", self.renders >= 1, "must be >= 1", self.renders)
        for kind in self.kinds:
            require_flag("kinds", kind in KINDS, f"must each be one of {KINDS}", kind)
        last = self.first_seed + 1000 * 12
        require_flag(
            "first-seed",
            0 <= self.first_seed and last < RECORD_SEED,
            f"must keep the images below the recordings' seeds ({RECORD_SEED})",
            self.first_seed,
        )
        require_flag("threshold", 0 < self.threshold < 1, "must lie in (0, 1)", self.threshold)
        require_writable("json", self.json)


def _detector(args: KeypointBench):
    """``detect(rgb, mask, rng) -> (K, 3)`` for the chosen detector."""
    if args.detector == "net":
        from clothlab.perception.keypoints import DEFAULT_WEIGHTS, KeypointDetector

        model = KeypointDetector.load(args.weights or DEFAULT_WEIGHTS)
        return lambda rgb, mask, rng: model.detect(rgb, args.threshold, mask=mask)
    if args.detector == "mask-polygon":
        from clothlab.metrics import mask_corners

        def polygon(rgb, mask, rng):
            corners = mask_corners(mask, 4)
            return np.column_stack([corners, np.ones(len(corners))])

        return polygon

    def random(rgb, mask, rng):
        size = np.array([rgb.shape[1], rgb.shape[0]])
        return np.column_stack([rng.uniform(0, 1, (4, 2)) * size - 0.5, rng.uniform(0, 1, 4)])

    return random


def _scores(detections: list, truths: list) -> dict:
    from clothlab.metrics.keypoints import average_precision, pck

    scores = {f"pck{r}": pck(detections, truths, r) for r in PCK_RADII}
    scores[f"ap{AP_RADIUS}"] = average_precision(detections, truths, AP_RADIUS)
    scores["images"] = len(truths)
    scores["visible_corners"] = int(sum(len(t) for t in truths))
    return scores


def run_keypoint_bench(args: KeypointBench) -> dict:
    """Renders the held-out images, runs the detector and scores it."""
    from clothlab.cloth.towels import TOWELS
    from clothlab.data.keypoints import kind_states, render_views
    from clothlab.progress import progress_bar

    revision = git_revision()
    detect = _detector(args)
    per_kind: dict[str, tuple[list, list]] = {kind: ([], []) for kind in args.kinds}
    began = time.perf_counter()
    with progress_bar(args.progress, f"keypoints: {args.detector}", len(TOWELS)) as advance:
        for n, towel in enumerate(TOWELS):
            for kind in args.kinds:
                seed = args.first_seed + 1000 * n
                spec, states = kind_states(towel, kind, args.states, seed)
                views = render_views(spec, kind, states, args.renders, 256, seed)
                for k in range(len(views["rgb"])):
                    rng = np.random.default_rng([seed, k, 3])
                    found = detect(views["rgb"][k], views["mask"][k], rng)
                    per_kind[kind][0].append(found)
                    per_kind[kind][1].append(views["corners"][k][views["visible"][k]])
            advance(1)
    seconds = time.perf_counter() - began
    everything = (
        [d for ds, _ in per_kind.values() for d in ds],
        [t for _, ts in per_kind.values() for t in ts],
    )
    results: dict[str, Any] = {"detector": args.detector, **_scores(*everything)}
    results["kinds"] = {kind: _scores(*pair) for kind, pair in per_kind.items()}
    results.update(
        {
            "seconds": seconds,
            "config": jsonable(asdict(args)),
            "git_revision": revision,
            "machine": machine(),
        }
    )
    return results


def keypoint_table(args: KeypointBench, results: dict) -> Any:
    """The scores as a rich table, one row per kind of state and one for all."""
    from rich.table import Table

    table = Table(title=f"keypoints: {args.detector} on held-out rendered towels")
    for column in ("towels", "images", "corners", *(f"PCK@{r} px" for r in PCK_RADII), "AP@10"):
        table.add_column(column)
    rows = [*results["kinds"].items(), ("all", results)]
    for name, scores in rows:
        table.add_row(
            name,
            str(scores["images"]),
            str(scores["visible_corners"]),
            *(f"{scores[f'pck{r}']:.1%}" for r in PCK_RADII),
            f"{scores[f'ap{AP_RADIUS}']:.3f}",
        )
    return table


SUITE = Suite(KeypointBench, run_keypoint_bench, keypoint_table, ())
