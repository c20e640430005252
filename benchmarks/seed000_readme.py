"""Seed 000's Fling-v1 table (rendered by ``readme_tables.py`` from ``benchmarks/results``)."""

from __future__ import annotations

from collections.abc import Callable

#: Seed 000, Table II: coverage mean ± std [%] and share above 80 % [%] of each regime.
SEED_TABLE2 = {
    "static-start": ("92.89 ± 3.17", "99.41"),
    "single-length": ("65.5 ± 19.7", "27.54"),
    "full": ("94.77 ± 2.18", "99.61"),
}
#: (row label, results file, seed regime) in table order.
ROWS = (
    ("Full (probing, sizes 0.45-0.7 m)", "fling_v1_full", "full"),
    ("Static-start (no probing)", "fling_v1_static-start", "static-start"),
    ("Single-length (0.7 m only)", "fling_v1_single-length", "single-length"),
    ("Full from scratch (`--no-imitation`)", "fling_v1_full_scratch", None),
    ("demonstrated fling (fixed action)", "fling_v1_demonstrated", None),
    ("best straight line (fixed action)", "fling_v1_straight", None),
    ("random actions", "fling_v1_random", None),
)


def _interval(values: list[float], scale: float = 100.0) -> str:
    return f"{scale * values[0]:.1f}-{scale * values[1]:.1f}"


def fling_v1(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """The Fling-v1 version of seed 000's Tables I-II, every baseline row included."""
    lines = [
        "| policy | episodes | coverage % | 95 % CI | > 80 % (95 % CI) | r_area | r_height "
        "| r_corner-x | r_direction | r_action | seed coverage % | seed > 80 % |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    results = []
    for label, name, regime in ROWS:
        r = load(name)
        results.append(r)
        terms = " | ".join(
            f"{r[f'{k}_mean']:.2f} ± {r[f'{k}_std']:.2f}"
            for k in ("area", "height", "corner_x", "direction", "action")
        )
        seed = " | ".join(SEED_TABLE2[regime]) if regime else " | "
        lines.append(
            f"| {label} | {len(r['episodes'])} | "
            f"{100 * r['coverage_mean']:.1f} ± {100 * r['coverage_std']:.1f} | "
            f"{_interval(r['coverage_ci95'])} | {100 * r['frac_over_80']:.1f} "
            f"({_interval(r['frac_over_80_ci95'])}) | {terms} | {seed} |"
        )
    lines += ["", f"Measured at commit {revision(*results)}."]
    return "\n".join(lines)
