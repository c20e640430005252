"""Seed 000's image-to-motion flattening tables (rendered by ``readme_tables.py`` from
``benchmarks/results``): the benchmark rows on crumpled and wrapped towels with 95 % intervals,
and the networks' grab and drop errors with the variability study and the ablation."""

from __future__ import annotations

from collections.abc import Callable

#: (row label, policy file suffix) in table order: flatten_motion_<init>_<suffix>.json.
BENCH_ROWS = (
    ("random (Flatten-v0: a corner or edge pixel to a random place)", "random"),
    ("motion-fixed (the best image-blind motion; 20 episodes)", "motion-fixed"),
    ("kp (keypoint template)", "kp"),
    ("motion-net (image -> DMP, shipped)", "motion-net"),
    ("oracle (privileged state; the demonstrator motion-net learns from)", "oracle"),
)
#: (row label, training results file, network file) of the networks.
NETWORKS = (
    ("high variability (54 starts per kind): shipped", "motion_net_training", "motion_net.npz"),
    ("poor variability (6 starts per kind)", "motion_net_training_poor", "motion_net_poor.npz"),
    ("no variability (1 start per kind)", "motion_net_training_no", "motion_net_no.npz"),
    (
        "high variability, no augmentation (ablation)",
        "motion_net_training_noaug",
        "motion_net_noaug.npz",
    ),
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
    """Grab and drop errors [cm] on the held-out starts and on each network's own training
    views, per training set, beside the training views' mean motion."""
    errors = load("motion_net_errors")
    lines = [
        "| network | training starts | training images | held-out grab / drop error cm "
        "| own training views: grab / drop cm |",
        "|---|---|---|---|---|",
    ]
    results = [errors]
    for label, name, file in NETWORKS:
        r = load(name)
        results.append(r)
        held, train = errors["networks"][file]["held_out"], errors["networks"][file]["train"]
        lines.append(
            f"| {label} | {r['train_starts']} | {r['train_samples']} | "
            f"{held['grab_error_cm_mean']:.1f} / {held['drop_error_cm_mean']:.1f} | "
            f"{train['grab_error_cm_mean']:.1f} / {train['drop_error_cm_mean']:.1f} |"
        )
    mean = errors["mean_motion_held_out"]
    lines += [
        f"| no network: the training views' mean motion | - | - | "
        f"{mean['grab_error_cm_mean']:.1f} / {mean['drop_error_cm_mean']:.1f} | - |",
        "",
        f"{mean['views']} held-out views (the last 6 starts of each kind); trained and scored "
        f"at commit {revision(*results)}.",
    ]
    return "\n".join(lines)
