"""``clothlab record unfold-air`` and ``clothlab record keypoints``: the image datasets of the
learned perception models (``clothlab record`` itself, flattening demonstrations, is in
:mod:`clothlab.cli`)."""

from __future__ import annotations

import tyro


def parse_record(config_class, args: list[str], prog: str):
    """A ``clothlab record <dataset>`` command's config, validated after parsing."""
    from clothlab.checks import deferred_validation

    with deferred_validation():
        config = tyro.cli(config_class, args=args, prog=prog, description=config_class.__doc__)
    config.validate()
    return config


def record_unfold_air_command(args: list[str]) -> None:
    from rich.console import Console

    from clothlab.data.unfold_air import RecordUnfoldAir, record_unfold_air

    config = parse_record(RecordUnfoldAir, args, "clothlab record unfold-air")
    summary = record_unfold_air(config)
    Console().print(
        f"recorded {summary['states']} hanging states (best tried grasp: coverage "
        f"{summary['best_coverage_mean']:.3f} on average) in {summary['wall_seconds']:.0f} s "
        f"-> {summary['out']}"
    )


def record_keypoints_command(args: list[str]) -> None:
    from rich.console import Console

    from clothlab.data.keypoints import RecordKeypoints, record_keypoints

    config = parse_record(RecordKeypoints, args, "clothlab record keypoints")
    summary = record_keypoints(config)
    Console().print(
        f"recorded {summary['images']} towel images with {summary['visible_corners']} visible "
        f"corners in {summary['wall_seconds']:.0f} s -> {summary['out']}"
    )


#: ``clothlab record <name>`` for the image datasets.
RECORDERS = {"unfold-air": record_unfold_air_command, "keypoints": record_keypoints_command}
