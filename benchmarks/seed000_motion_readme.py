"""Seed 000's image-to-motion flattening tables (rendered by ``readme_tables.py`` from
``benchmarks/results``): the benchmark rows on crumpled and wrapped towels with 95 % intervals,
and the networks' grab and drop errors with the variability study and the ablation."""

from __future__ import annotations

from collections.abc import Callable

#: (row label, policy file suffix) in table order: flatten_motion_<init>_<suffix>.json.
BENCH_ROWS = (
    ("random (Flatten-v0: a corner or edge pixel to a random place)", "random"),
    ("motion-fixed (the best image-blind motion; 20 episodes)", "motion-fixed"),
    ("kp (keypoint template, a random visible corner)", "kp"),
    ("motion-net, oracle teacher, global-pool head (the first network)", "motion-net-oracle"),
    ("motion-net, kp-far teacher, global-pool head (the second network)", "motion-net-pool"),
    ("motion-net (image -> DMP, kp-far teacher, spatial head, shipped)", "motion-net"),
    (
        "motion-net-on-cloth (the same, an off-cloth grab point moved onto the cloth)",
        "motion-net-on-cloth",
    ),
    (
        "motion-net-retry (on-cloth, and the grab map's next peak after a motion that changed "
        "nothing)",
        "motion-net-retry",
    ),
    ("motion-kp (the hard-coded demo between kp-far's points: the teacher)", "motion-kp"),
    ("bc (seed 002's MDN pick and place, wrapped square-0.5 demonstrator demos + DAgger)", "bc"),
    ("oracle (privileged state; the first network's teacher)", "oracle"),
)
#: (row label, training results file, network file, errors file) of the networks; the errors
#: file (``motion_net_errors.py``) scored the network under that file name.
NETWORKS = (
    ("kp-far teacher, spatial head, high variability (135 starts per kind): shipped",
     "motion_net_training", "motion_net.npz", "motion_net_errors_kp-far"),
    ("kp-far teacher, global-pool head (the seed's regression)", "motion_net_training_pool",
     "motion_net_pool.npz", "motion_net_errors_kp-far"),
    ("kp-far teacher, global-pool head, pixel-coordinate input channels (CoordConv)",
     "motion_net_training_coord", "motion_net_coord.npz", "motion_net_errors_kp-far"),
    ("oracle teacher, high variability (54 starts per kind)", "motion_net_training_oracle",
     "motion_net.npz", "motion_net_errors_oracle"),
    ("oracle teacher, poor variability (6 starts per kind)", "motion_net_training_poor",
     "motion_net_poor.npz", "motion_net_errors_oracle"),
    ("oracle teacher, no variability (1 start per kind)", "motion_net_training_no",
     "motion_net_no.npz", "motion_net_errors_oracle"),
    ("oracle teacher, high variability, no augmentation (ablation)",
     "motion_net_training_noaug", "motion_net_noaug.npz", "motion_net_errors_oracle"),
)  # fmt: skip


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
    views, per teacher and training set, beside each teacher's training views' mean motion."""
    errors = {t: load(f"motion_net_errors_{t}") for t in ("kp-far", "oracle")}
    lines = [
        "| network | training starts | training images | held-out grab / drop error cm "
        "| held-out grab error, mark shown / hidden cm | own training views: grab / drop cm |",
        "|---|---|---|---|---|---|",
    ]
    results = list(errors.values())
    for label, name, file, errors_file in NETWORKS:
        r = load(name)
        scores = load(errors_file)
        results += [r, scores]
        scored = scores["networks"][file]
        held, train = scored["held_out"], scored["train"]
        split = "-"  # the oracle recording was scored before the split existed
        if "held_out_mark_shown" in scored:
            shown, hidden = scored["held_out_mark_shown"], scored["held_out_mark_hidden"]
            split = f"{shown['grab_error_cm_mean']:.1f} / {hidden['grab_error_cm_mean']:.1f}"
        lines.append(
            f"| {label} | {r['train_starts']} | {r['train_samples']} | "
            f"{held['grab_error_cm_mean']:.1f} / {held['drop_error_cm_mean']:.1f} | {split} | "
            f"{train['grab_error_cm_mean']:.1f} / {train['drop_error_cm_mean']:.1f} |"
        )
    views = []
    for teacher, scored in errors.items():
        mean = scored["mean_motion_held_out"]
        views.append(f"{mean['views']} ({teacher})")
        lines.append(
            f"| no network: the {teacher} training views' mean motion | - | - | "
            f"{mean['grab_error_cm_mean']:.1f} / {mean['drop_error_cm_mean']:.1f} | - | - |"
        )
    lines += [
        "",
        f"Held-out views: {', '.join(views)}, the last tenth of each recording's starts; "
        f"trained and scored at commit {revision(*results)}.",
    ]
    return "\n".join(lines)
