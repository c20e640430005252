"""Seed 000's image-to-motion flattening tables (rendered by ``readme_tables.py`` from
``benchmarks/results``): the benchmark rows on crumpled and wrapped towels with 95 % intervals,
and the networks' grab and drop errors with the variability study and the ablation."""

from __future__ import annotations

from collections.abc import Callable

#: (row label, policy file suffix) in table order: flatten_motion_<init>_<suffix>.json.
BENCH_ROWS = (
    ("random (Flatten-v0: a corner or edge pixel to a random place)", "random"),
    ("motion-random (80 uniform DMP values)", "motion-random"),
    ("motion-fixed (best image-blind motion)", "motion-fixed"),
    ("kp (keypoint template)", "kp"),
    ("motion-net (image -> DMP, shipped)", "motion-net"),
    ("motion-demo (the hard-coded demo it learns from)", "motion-demo"),
    ("oracle (privileged particle state)", "oracle"),
)
#: (row label, training results file) of the networks.
NETWORKS = (
    ("high variability (all 54 training starts per kind): shipped", "motion_net_training"),
    ("poor variability (6 starts per kind)", "motion_net_training_poor"),
    ("no variability (1 start per kind)", "motion_net_training_no"),
    ("high variability, no augmentation (ablation)", "motion_net_training_noaug"),
)


def _cell(result: dict) -> str:
    low, high = result["coverage_ci95"]
    successes = sum(e["success"] for e in result["episodes"])
    return (
        f"{100 * result['coverage_mean']:.1f} ({100 * low:.1f}-{100 * high:.1f}) | "
        f"{result['actions_mean']:.1f} | {successes}/{len(result['episodes'])}"
    )


def flatten_motion(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """The benchmark table: final coverage % (95 % interval), actions, episodes >= 95 %."""
    lines = [
        "| policy | crumpled: coverage % (95 % CI) | actions | ≥ 95 % "
        "| wrapped: coverage % (95 % CI) | actions | ≥ 95 % |",
        "|---|---|---|---|---|---|---|",
    ]
    results = []
    for label, suffix in BENCH_ROWS:
        crumpled = load(f"flatten_motion_crumpled_{suffix}")
        wrapped = load(f"flatten_motion_wrapped_{suffix}")
        results += [crumpled, wrapped]
        lines.append(f"| {label} | {_cell(crumpled)} | {_cell(wrapped)} |")
    initial = {r["config"]["bench"]["init"]: r["initial_coverage_mean"] for r in results}
    lines += [
        "",
        f"Initial coverage {100 * initial['crumpled']:.1f} % (crumpled), "
        f"{100 * initial['wrapped']:.1f} % (wrapped); measured at commit {revision(*results)}.",
    ]
    return "\n".join(lines)


def motion_networks(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """Grab and drop errors [cm] on the held-out starts, per training set."""
    lines = [
        "| network | training starts | training images | grab error cm (median) "
        "| drop error cm (median) | training min |",
        "|---|---|---|---|---|---|",
    ]
    results = []
    for label, name in NETWORKS:
        r = load(name)
        results.append(r)
        v = r["validation"]
        lines.append(
            f"| {label} | {r['train_starts']} | {r['train_samples']} | "
            f"{v['grab_error_cm_mean']:.1f} ({v['grab_error_cm_median']:.1f}) | "
            f"{v['drop_error_cm_mean']:.1f} ({v['drop_error_cm_median']:.1f}) | "
            f"{r['training_seconds'] / 60:.0f} |"
        )
    lines += [
        "",
        f"{results[0]['held_out_samples']} held-out images (the last 6 starts of each kind); "
        f"trained at commit {revision(*results)}.",
    ]
    return "\n".join(lines)
