"""Grab and drop errors [cm] of image-to-motion networks on the recorded demonstrations: the
held-out views and the network's own training views, beside always predicting the training
views' mean motion (what a network that learned nothing from the image would score).

    python benchmarks/motion_net_errors.py --teacher kp-far \\
        --networks src/clothlab/assets/motion_net.npz runs/motion_net_kp_noaug.npz ... \\
        --json benchmarks/results/motion_net_errors_kp-far.json

Each network is scored on the recording of ``--teacher`` (``data/motion-demos/<teacher>``), on
the training views of its own ``--starts`` (read from the file; with ``--shown-grabs-only``,
only those whose grab point shows a mark). Held-out errors are also split
by whether the demonstrated grab point shows a corner mark (a saturated pixel within 3 px of it
in the 128 px view): a teacher with the cloth's state may grab a corner hidden under a fold,
which no image shows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from clothlab.bench import git_revision, write_json
from clothlab.learning.motion_augment import mark_at_grab
from clothlab.learning.train_motion_net import (
    START_KINDS,
    TEACHERS,
    grab_drop_errors_cm,
    load_samples,
)
from clothlab.policies.motion_net import MotionNet
from clothlab.serialization import machine
from clothlab.tasks.flatten import FlattenConfig
from clothlab.tasks.flatten_motion import FlattenMotionTask


def _summary(errors: np.ndarray) -> dict:
    return {
        "grab_error_cm_mean": float(errors[:, 0].mean()),
        "drop_error_cm_mean": float(errors[:, 1].mean()),
        "views": len(errors),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("data/motion-demos"))
    parser.add_argument("--teacher", choices=sorted(TEACHERS), default="kp-far")
    parser.add_argument("--networks", type=Path, nargs="+", required=True)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    roots = [args.data / args.teacher / kind for kind in START_KINDS]
    labeler = TEACHERS[args.teacher][1]
    task = FlattenMotionTask(FlattenConfig(cloth="square-0.5", markers=True, start_pool=None), 1)
    context = task.policy_context()
    every = load_samples(roots, None, labeler)
    held = every["held_out"]
    mean = np.tile(every["labels"][~held].mean(axis=0), (int(held.sum()), 1))
    results = {
        "mean_motion_held_out": _summary(grab_drop_errors_cm(context, mean, every["labels"][held])),
        "teacher": args.teacher,
        "networks": {},
    }
    for path in args.networks:
        network = MotionNet(path)
        samples = load_samples(roots, network.meta.get("starts"), labeler)
        rows = {}
        trained = ~samples["held_out"]
        if network.meta.get("shown_grabs_only"):  # it never saw the views with a hidden mark
            trained &= mark_at_grab(samples["images"], samples["labels"])
        for name, mask in (("held_out", samples["held_out"]), ("train", trained)):
            predicted = network(samples["images"][mask])
            errors = grab_drop_errors_cm(context, predicted, samples["labels"][mask])
            rows[name] = _summary(errors)
            if name == "held_out":
                shown = mark_at_grab(samples["images"][mask], samples["labels"][mask])
                rows["held_out_mark_shown"] = _summary(errors[shown])
                rows["held_out_mark_hidden"] = _summary(errors[~shown])
        results["networks"][path.name] = {**rows, "meta": network.meta}
        print(path.name, rows, flush=True)
    results.update({"git_revision": git_revision(), "machine": machine()})
    write_json(results, args.json)


if __name__ == "__main__":
    main()
