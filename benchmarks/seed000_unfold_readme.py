"""Seed 000's unfolding-in-the-air results table (rendered by ``readme_tables.py`` from
``benchmarks/results``): the RUNS A / RUNS B ablations of the grasp-point network beside the
seed's numbers, and the baselines."""

from __future__ import annotations

from collections.abc import Callable

#: Seed 000, results table, "Both" sets: coverage, grasp success, coverage with a successful
#: grasp.
SEED_BOTH = {
    "rgb": ("0.437", "0.306", "0.709"),
    "seg": ("0.474", "0.400", "0.653"),
    "bg_rgbd": ("0.591", "0.650", "0.702"),
    "full": ("0.609", "0.688", "0.717"),
    "3dof": ("0.383", "0.238", "0.581"),
}
#: (row label, results file, seed row) in table order.
ROWS = (
    ("6-DoF, RGB (RUNS A 1)", "unfold_air_net_rgb", "rgb"),
    ("6-DoF, Seg., RGB (RUNS A 2)", "unfold_air_net_seg", "seg"),
    ("6-DoF, random bg., RGB-D (RUNS A 3)", "unfold_air_net_bg_rgbd", "bg_rgbd"),
    ("6-DoF, Seg., crop, RGB-D: shipped `net` (RUNS A 4)", "unfold_air_net", "full"),
    ("3-DoF, RGB (RUNS B 1)", "unfold_air_net_3dof", "3dof"),
    ("random cloth pixel", "unfold_air_random", None),
    ("best fixed grasp (one pose for every trial)", "unfold_air_fixed", None),
    ("corner heuristic", "unfold_air_heuristic", None),
    ("oracle (best reachable of 16 tried grasps)", "unfold_air_oracle", None),
)


def _value(row: dict, key: str) -> str:
    value = row.get(key)
    if value is None:
        return "-"
    low, high = row[f"{key}_ci95"]
    return f"{value:.3f} ({low:.2f}-{high:.2f})"


def unfold_air(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """The table: all trials and the unseen items, with 95 % intervals."""
    lines = [
        "| grasp selector | trials | coverage | grasp success | coverage \\| success "
        "| unseen: coverage | unseen: success | plan failures | seed: coverage / success / "
        "cov. \\| success |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    results = []
    for label, name, seed in ROWS:
        r = load(name)
        results.append(r)
        failures = r["failures"]
        planned = sum(failures[k] for k in ("unreachable", "collision", "no path"))
        lines.append(
            f"| {label} | {r['trials']} | {_value(r, 'coverage_mean')} | "
            f"{_value(r, 'grasp_success_rate')} | {_value(r, 'coverage_success_mean')} | "
            f"{_value(r['unseen'], 'coverage_mean')} | "
            f"{_value(r['unseen'], 'grasp_success_rate')} | {planned} | "
            f"{' / '.join(SEED_BOTH[seed]) if seed else ''} |"
        )
    lines += ["", f"Measured at commit {revision(*results)}."]
    return "\n".join(lines)
