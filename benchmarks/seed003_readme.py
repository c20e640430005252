"""README table of seed 003's parts: the towel-corner keypoint detector on held-out images.

Rendered by ``benchmarks/readme_tables.py`` from ``benchmarks/results/keypoints_<D>.json``
(``clothlab bench keypoints --detector D --json ...``).
"""

from __future__ import annotations

from collections.abc import Callable

DETECTOR_NAMES = {
    "net": "keypoint network (shipped, RGB only)",
    "mask-polygon": "mask polygon (engineered, ideal cloth mask)",
    "random": "random",
}


def keypoints(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """PCK and AP of each detector per kind of state."""
    lines = [
        "| detector | state | images | visible corners | PCK@4 px | PCK@10 px | PCK@20 px "
        "| AP@10 px |",
        "|---|---|---|---|---|---|---|---|",
    ]
    results = [load(f"keypoints_{name}") for name in DETECTOR_NAMES]
    for name, result in zip(DETECTOR_NAMES.values(), results, strict=True):
        for kind, scores in [*result["kinds"].items(), ("all", result)]:
            lines.append(
                f"| {name} | {kind} | {scores['images']} | {scores['visible_corners']} | "
                + " | ".join(f"{100 * scores[f'pck{r}']:.1f} %" for r in (4, 10, 20))
                + f" | {scores['ap10']:.3f} |"
            )
    lines += ["", f"Measured at commit {revision(*results)}."]
    return "\n".join(lines)


SUBSTEP_NAMES = {
    "edge_tracing_and_unfolding": "Edge tracing & unfolding (Figure 1.1-1.8)",
    "tracing_can_start": "Edge tracing can start (1.3)",
    "edge_visible_after_tracing": "Edge visible after tracing (1.4-1.5)",
    "corner_keypoints_detected": "Corner keypoints detected (1.5)",
    "edge_grasped_for_lift": "Edge grasped for lift (1.6-1.8)",
    "alignment": "Alignment (1.9-1.10)",
    "folding": "Folding (1.11-1.16)",
    "end_to_end_success": "End-to-end success",
}
COVERAGE_NAMES = {
    "initial": "Initial",
    "tracing_result": "Tracing result (1.5)",
    "lift_result": "Lift result (1.8)",
    "first_fold": "First fold (1.12)",
    "second_fold": "Second fold (1.16)",
}


def _mean(row: dict) -> str:
    mean = "–" if row["mean"] is None else f"{100 * row['mean']:.0f} %"
    return f"{mean} ({row['trials']})"


def _share(done: int, counted: int) -> str:
    return f"{done}/{counted} ({100 * done / counted:.0f} %)" if counted else f"{done}/0"


def towel_pipeline(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """Seed 003's Tables 1 and 2 and the failure modes, simulated beside the seed's, with the
    ablation whose unfolding finds the exposed edge's corners perfectly
    (``towel_pipeline_true_corners.json``, ``--edge-detector true-corners``)."""
    result, perfect = load("towel_pipeline"), load("towel_pipeline_true_corners")
    seed = result["seed_tables"]
    rows, perfect_rows = (
        {**r["substeps"], "end_to_end_success": r["end_to_end_success"]} for r in (result, perfect)
    )
    lines = [
        "| Table 1: substep | clothlab (simulated) | clothlab, perfect edge corners "
        "| seed 003 (real robot) |",
        "|---|---|---|---|",
    ]
    for key, name in SUBSTEP_NAMES.items():
        lines.append(
            f"| {name} | {_share(*rows[key])} | {_share(*perfect_rows[key])} "
            f"| {_share(*seed['substeps'][key])} |"
        )
    lines += [
        "",
        "| Table 2: coverage at | clothlab (trials) | clothlab, perfect edge corners (trials) "
        "| seed 003 (trials) |",
        "|---|---|---|---|",
    ]
    for key, name in COVERAGE_NAMES.items():
        theirs = seed["coverage"][key]
        lines.append(
            f"| {name} | {_mean(result['coverage'][key])} | {_mean(perfect['coverage'][key])} "
            f"| {100 * theirs[0]:.0f} % ({theirs[1]}) |"
        )
    lines += ["", "| trials ended by | clothlab | seed 003 |", "|---|---|---|"]
    for mode, count in result["failures"].items():
        theirs = seed["failures"].get(mode)
        lines.append(
            f"| {mode.replace('_', ' ')} | {count} | {'–' if theirs is None else theirs} |"
        )
    lines += [
        "",
        "| towel | trials through fold 2 | rectangularity | corner spread [cm] |",
        "|---|---|---|---|",
    ]
    for name, folds in result["fold_quality"].items():
        shape = sum(f["rectangularity"] for f in folds) / len(folds)
        spread = sum(f["corner_spread"] for f in folds) / len(folds)
        lines.append(f"| {name} | {len(folds)} | {shape:.2f} | {100 * spread:.1f} |")
    lines += [
        "",
        "| corners visible at the start | trials | edge exposed | end to end |",
        "|---|---|---|---|",
    ]
    for corners, row in result["by_visible_corners"].items():
        lines.append(
            f"| {corners} | {row['trials']} | {row['edge_exposed']} | {row['end_to_end']} |"
        )
    lines += ["", f"Measured at commit {revision(result, perfect)}."]
    return "\n".join(lines)
