"""Seed 002's Tables I and II in simulation (``002_6fc9697f4ebe333d.txt``, IV.C).

Table II: every policy on the wrapped 35 cm pentagon, 20 episodes from seed 0, at most 20
actions, stopping at 95 % coverage. Table I: the full method (``bc``) over 20 trials for three
fabric colours and three sizes (small / normal / big = 0.8 / 1.0 / 1.2 x, seen by the normal
cloth's camera), plus a T-shirt; success means final coverage > 95 % and no wrong strategy
step (a step that loses more than 2 % coverage or misses the cloth).

    python benchmarks/seed002_tables.py --table 2 --json runs/table2.json
    python benchmarks/seed002_tables.py --table 1 --json runs/table1.json
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from clothlab.bench import git_revision
from clothlab.bench.flatten import FlattenBench, run_flatten_bench

#: Seed 002, Table II: coverage [%] mean, std; actions mean, std.
SEED_TABLE2 = {
    "random": (57.0, 7.0, 20, 0),
    "oracle": (98.2, 1.5, 5, 2),  # HUMAN
    "kp": (74.8, 8.7, 20, 0),
    "bc-single": (79.4, 7.3, 20, 0),  # Ours\mdn
    "bc-straight": (91.6, 4.7, 13, 7),  # Ours\dmp
    "bc": (97.8, 2.5, 7, 4),  # Ours
}
SEED_NAMES = {
    "random": "Rand",
    "oracle": "HUMAN",
    "kp": "KP",
    "bc-single": "Ours\\mdn",
    "bc-straight": "Ours\\dmp",
    "bc": "Ours",
}
#: Seed 002, Table I: (colour, size, cloth, scale) -> successes of 20.
SEED_TABLE1 = {
    ("purple", "normal"): 20,
    ("yellow", "normal"): 19,
    ("white", "normal"): 20,
    ("white", "small"): 20,
    ("white", "big"): 19,
}
SIZES = {"small": 0.8, "normal": 1.0, "big": 1.2}


@dataclass
class Args:
    """Reproduce seed 002's Table I or II."""

    table: int = 2
    """1 (colours, sizes, T-shirt) or 2 (policies)."""
    episodes: int = 20
    """Episodes per row."""
    seed: int = 0
    """Seed of the first episode."""
    num_envs: int = 10
    """Episodes simulated at once."""
    tshirt: bool = True
    """Table I: add the T-shirt row (needs bc_tshirt_m7.npz)."""
    json: Path | None = None
    """Also write the rows as JSON here."""


def table2(args: Args) -> list[dict]:
    rows = []
    for policy in ("random", "kp", "bc-single", "bc-straight", "bc", "oracle"):
        result = run_flatten_bench(
            FlattenBench(
                policy=policy,
                cloth="pentagon-0.35",
                episodes=args.episodes,
                seed=args.seed,
                num_envs=args.num_envs,
            )
        )
        rows.append(result)
    print(
        "| policy (seed name) | coverage % (sim) | actions (sim) | success | seed coverage % "
        "| seed actions |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        c, cs, a, as_ = SEED_TABLE2[r["policy"]]
        print(
            f"| {r['policy']} ({SEED_NAMES[r['policy']]}) | {100 * r['coverage_mean']:.1f} ± "
            f"{100 * r['coverage_std']:.1f} | {r['actions_mean']:.1f} ± {r['actions_std']:.1f} | "
            f"{r['success_rate']:.0%} | {c} ± {cs} | {a} ± {as_} |"
        )
    return rows


def table1(args: Args) -> list[dict]:
    cases = [("purple", "normal"), ("yellow", "normal"), ("white", "normal")]
    cases += [("white", "small"), ("white", "big")]
    rows = []
    for color, size in cases:
        result = run_flatten_bench(
            FlattenBench(
                policy="bc",
                cloth="pentagon-0.35",
                episodes=args.episodes,
                seed=args.seed,
                num_envs=args.num_envs,
                color=color,
                cloth_scale=SIZES[size],
            )
        )
        rows.append({"color": color, "size": size, "cloth": "pentagon-0.35", **result})
    if args.tshirt:
        result = run_flatten_bench(
            FlattenBench(
                policy="bc",
                cloth="tshirt",
                episodes=args.episodes,
                seed=args.seed,
                num_envs=args.num_envs,
                color="white",
            )
        )
        rows.append({"color": "white", "size": "normal", "cloth": "tshirt", **result})
    print(
        "| cloth | colour | size | final > 95 % (sim) | and no wrong step (sim) | coverage % "
        "(sim) | actions | seed success |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        covered = round(r["success_rate"] * args.episodes)
        strategic = round(r["strategy_success_rate"] * args.episodes)
        seed = SEED_TABLE1.get((r["color"], r["size"])) if r["cloth"] != "tshirt" else None
        print(
            f"| {r['cloth']} | {r['color']} | {r['size']} | {covered}/{args.episodes} | "
            f"{strategic}/{args.episodes} | "
            f"{100 * r['coverage_mean']:.1f} ± {100 * r['coverage_std']:.1f} | "
            f"{r['actions_mean']:.1f} | {f'{seed}/20' if seed else 'Fig. 11 (shown)'} |"
        )
    return rows


def main(args: Args) -> list[dict]:
    if args.table not in (1, 2):
        raise SystemExit("--table must be 1 or 2")
    rows = table1(args) if args.table == 1 else table2(args)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps(
                {"table": args.table, "rows": rows, "git_revision": git_revision()}, indent=2
            )
        )
        print(f"wrote {args.json}")
    return rows


if __name__ == "__main__":
    main(tyro.cli(Args))
