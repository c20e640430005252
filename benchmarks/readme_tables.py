"""Every results table of the README, generated from the JSON files in ``benchmarks/results/``.

Each table sits in the README between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->``;
this script rewrites those blocks from the committed results (and nothing else), so a number
in a table is always one that a benchmark command wrote. ``tests/test_readme.py`` fails when
the README and the results disagree.

    python benchmarks/readme_tables.py           # rewrite the tables in README.md
    python benchmarks/readme_tables.py --check   # exit 1 if they are out of date

The commands that write each results file are listed in ``benchmarks/results/README.md``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
README = ROOT / "README.md"
sys.path.insert(0, str(Path(__file__).resolve().parent))

from seed000_motion_readme import flatten_motion, motion_networks  # noqa: E402
from seed000_readme import fling_v1  # noqa: E402
from seed000_unfold_readme import unfold_air  # noqa: E402
from seed001_readme import fold_table1, tiago_fold  # noqa: E402
from seed002_tables import SEED_NAMES, SEED_TABLE1, SEED_TABLE2  # noqa: E402
from seed003_readme import (  # noqa: E402
    keypoints,
    towel_carry_on,
    towel_fold_arms,
    towel_pipeline,
    towel_pipeline_sets,
    towel_reach,
)
from seed004_readme import pick  # noqa: E402

SUCCESS_COVERAGE = 0.95  # FlattenConfig.success_coverage of the runs
#: Seed 000, Tables I-II: coverage mean, std [%], share above 80 % [%], reward terms.
SEED_FLING = {
    "static-start": ("92.89 ± 3.17", "99.41", "0.68 ± 0.04; 7.49 ± 0.11; 6.50 ± 0.71; 7.95 ± 1.12"),
    "single-length": ("65.5 ± 19.7", "27.54", "0.58 ± 0.1; 6.34 ± 1.39; 6.82 ± 1.45; 3.75 ± 3.53"),
    "full": ("94.77 ± 2.18", "99.61", "0.69 ± 0.04; 7.69 ± 0.14; 8.2 ± 0.59; 8.05 ± 1.13"),
}


def load(name: str) -> dict:
    path = RESULTS / f"{name}.json"
    if not path.is_file():
        raise FileNotFoundError(f"no results file {path}; see benchmarks/results/README.md")
    return json.loads(path.read_text())


def _pm(mean: float, std: float, scale: float = 100.0, digits: int = 1) -> str:
    return f"{scale * mean:.{digits}f} ± {scale * std:.{digits}f}"


def _successes(result: dict) -> tuple[int, int]:
    """Episodes that end at >= 95 % coverage, and those with no wrong step besides."""
    episodes = result["episodes"]
    covered = [e["coverage"] >= SUCCESS_COVERAGE for e in episodes]
    strategic = [c and e["wrong_steps"] == 0 for c, e in zip(covered, episodes, strict=True)]
    return sum(covered), sum(strategic)


def _revision(*results: dict) -> str:
    """The commits (and, where recorded, the CPUs) the results were measured at."""
    revisions = sorted(
        {r["git_revision"][:7] + ("-dirty" * r["git_revision"].endswith("-dirty")) for r in results}
    )
    machines = sorted({f"{m['cpu']}, {m['simd']}" for r in results if (m := r.get("machine"))})
    return ", ".join(revisions) + (f" on {'; '.join(machines)}" if machines else "")


def flatten_table2() -> str:
    table = load("flatten_table2")
    lines = [
        "| policy (seed's name) | coverage % | actions | final ≥ 95 % | coverage % (seed 002) "
        "| actions (seed 002) |",
        "|---|---|---|---|---|---|",
    ]
    for r in table["rows"]:
        c, cs, a, a_s = SEED_TABLE2[r["policy"]]
        covered, _ = _successes(r)
        lines.append(
            f"| {r['policy']} ({SEED_NAMES[r['policy']]}) | "
            f"{_pm(r['coverage_mean'], r['coverage_std'])} | "
            f"{r['actions_mean']:.1f} ± {r['actions_std']:.1f} | {covered}/{len(r['episodes'])} | "
            f"{c} ± {cs} | {a} ± {a_s} |"
        )
    first = table["rows"][0]
    lines.append("")
    lines.append(
        f"Initial coverage {_pm(first['initial_coverage_mean'], first['initial_coverage_std'])} %"
        f" (the seed: about 40 %); measured at commit {_revision(*table['rows'])}."
    )
    return "\n".join(lines)


def flatten_table1() -> str:
    table = load("flatten_table1")
    lines = [
        "| cloth | colour | size | final ≥ 95 % | and no wrong step | coverage % | actions "
        "| seed 002 success |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table["rows"]:
        covered, strategic = _successes(r)
        n = len(r["episodes"])
        seed = SEED_TABLE1.get((r["color"], r["size"])) if r["cloth"] != "tshirt" else None
        lines.append(
            f"| {r['cloth']} | {r['color']} | {r['size']} | {covered}/{n} | {strategic}/{n} | "
            f"{_pm(r['coverage_mean'], r['coverage_std'])} | {r['actions_mean']:.1f} | "
            f"{f'{seed}/20' if seed else 'Fig. 11 (one shown)'} |"
        )
    lines.append("")
    lines.append(f"Measured at commit {_revision(*table['rows'])}.")
    return "\n".join(lines)


def flatten_more() -> str:
    rows = [
        ("square-0.5", "random", "flatten_towel_random"),
        ("square-0.5", "kp", "flatten_towel_kp"),
        ("square-0.5", "oracle", "flatten_towel_oracle"),
        ("pentagon-0.35", "demonstrator", "flatten_pentagon_demonstrator"),
    ]
    lines = [
        "| cloth | policy | initial coverage % | coverage % | actions | final ≥ 95 % |",
        "|---|---|---|---|---|---|",
    ]
    results = []
    for cloth, policy, name in rows:
        r = load(name)
        results.append(r)
        covered, _ = _successes(r)
        lines.append(
            f"| {cloth} | {policy} | "
            f"{_pm(r['initial_coverage_mean'], r['initial_coverage_std'])} | "
            f"{_pm(r['coverage_mean'], r['coverage_std'])} | "
            f"{r['actions_mean']:.1f} ± {r['actions_std']:.1f} | {covered}/{len(r['episodes'])} |"
        )
    lines.append("")
    lines.append(f"Measured at commit {_revision(*results)}.")
    return "\n".join(lines)


def fling() -> str:
    rows = [
        ("Static-start", "fling_static-start", "static-start"),
        ("Single-length", "fling_single-length", "single-length"),
        ("Full", "fling_full", "full"),
        ("Full, seeds 100000–100499", "fling_full_unseen", None),
        ("demonstrated fling (fixed action, no learning)", "fling_demonstrated", None),
        ("zero action (fixed)", "fling_zero", None),
        ("random actions", "fling_random", None),
    ]
    lines = [
        "| policy | episodes | coverage % | > 80 % | r_area | r_height | r_corner-x | r_direction "
        "| seed coverage % | seed > 80 % | seed r_area; r_height; r_corner-x; r_direction |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    results = []
    for label, name, seed in rows:
        r = load(name)
        results.append(r)
        terms = " | ".join(
            _pm(r[f"{k}_mean"], r[f"{k}_std"], 1.0, 2)
            for k in ("area", "height", "corner_x", "direction")
        )
        seed_cells = " | ".join(SEED_FLING[seed]) if seed else " | | "
        lines.append(
            f"| {label} | {len(r['episodes'])} | {_pm(r['coverage_mean'], r['coverage_std'])} | "
            f"{100 * r['frac_over_80']:.1f} | {terms} | {seed_cells} |"
        )
    lines.append("")
    lines.append(f"Measured at commit {_revision(*results)}.")
    return "\n".join(lines)


def bc_sweep() -> str:
    training = load("bc_training")
    sweep = training["sweep"]
    ms = sorted(sweep, key=int)
    return "\n".join(
        [
            "| M | " + " | ".join(ms) + " |",
            "|---|" + "---|" * len(ms),
            "| validation NLL | " + " | ".join(f"{sweep[m]:.2f}" for m in ms) + " |",
            "",
            f"{training['states']} labelled states; measured at commit {_revision(training)}.",
        ]
    )


def sim_speed() -> str:
    report = load("sim_speed")
    rows = report["rows"]
    lines = [
        "| scene | engine | grid | envs | sim s / CPU s | sim s / wall s | self-contacts "
        "| peak edge strain | ratio |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    tuned_strain = {
        (r["scene"], r["grid"]): r["max_strain"]
        for r in rows
        if r["engine"] == "mujoco" and r.get("mujoco_config") == "tuned"
    }
    for r in rows:
        if "speedup_vs_mujoco_tuned" in r:
            strain = tuned_strain.get((r["scene"], r["grid"]), 0.0)
            if strain > 0.10:  # the tuned setting blew up in this scene: no fair comparison
                ratio = (
                    f"**{r['speedup_vs_mujoco_project']:.0f}× project setting** (tuned MuJoCo "
                    f"is unstable here: peak strain {100 * strain:.0f} %)"
                )
            else:
                ratio = (
                    f"**{r['speedup_vs_mujoco_tuned']:.0f}× tuned MuJoCo** "
                    f"({r['speedup_vs_mujoco_project']:.0f}× project setting)"
                )
        elif "wall_throughput_vs_one_core" in r:
            ratio = f"{r['wall_throughput_vs_one_core']:.2f}× one core"
        else:
            ratio = ""
        engine = f"MuJoCo flex ({r['mujoco_config']})" if r["engine"] == "mujoco" else "clothlab"
        lines.append(
            f"| {r['scene']} | {engine} | {r['grid']}×{r['grid']} | {r['num_envs']} | "
            f"{r['sim_s_per_cpu_s']:.2f} | {r['sim_s_per_wall_s']:.2f} | "
            f"{r['self_contacts_mean']:.0f} | {100 * r['max_strain']:.2f} % | {ratio} |"
        )
    tuned = [t for t in report.get("mujoco_tuning", []) if t.get("match")]
    threads = sorted({r["machine"] for r in rows if "machine" in r})
    lines += [
        "",
        "Tuned MuJoCo: "
        + "; ".join(f"{t['grid']}×{t['grid']}: {t['setting']}" for t in tuned)
        + " (the cheapest setting of the sweep whose crumple coverage is within 0.05 of the "
        "project setting's, with a peak edge strain of at most 10 %).",
        "",
        f"Measured at commit {_revision(report)} ({'; '.join(threads)}).",
    ]
    return "\n".join(lines)


def physics_checks() -> str:
    report = load("physics_checks")
    lines = ["| check | measured | physics / target |", "|---|---|---|"]
    for r in report["rows"]:
        if "below_table" in r:
            measured = (
                f"{r['below_table']} below the table, deepest {1000 * r['max_penetration']:.3f} mm"
                f" into the box, {r['layer_crossings']} layer crossings"
            )
        elif r["unit"] == "m":
            measured = f"{1000 * r['measured']:.1f} mm"
            if "max" in r:
                measured += f" (max {1000 * r['max']:.1f} mm)"
        elif r["unit"] == "m/s at rest":
            measured = (
                f"{1000 * r['measured']:.1f} mm/s mean, {1000 * r['p99']:.1f} mm/s p99; net drift"
                f" {1000 * r['drift']:.2f} mm"
            )
        elif r["unit"] == "m/s":
            measured = f"{r['measured']:.3f} m/s"
        else:
            measured = f"{r['measured']:.2f}"
        if isinstance(r["expected"], str):
            expected = r["expected"]
        else:
            scale, unit = (1000.0, " mm") if r["unit"] == "m" else (1.0, f" {r['unit']}")
            expected = f"{scale * r['expected']:.{1 if unit == ' mm' else 3}f}{unit}".rstrip()
            expected += f" (error {100 * r['relative_error']:.1f} %)"
        lines.append(f"| {r['check']} | {measured} | {expected} |")
    lines += ["", f"Measured at commit {_revision(report)}."]
    return "\n".join(lines)


def robot_speed() -> str:
    report = load("robot_speed")
    lines = [
        "| robot | IK success (goal 99 %) | IK ms per solve, mean / median (goal 5) "
        "| RRT-Connect success (goal 95 %) | plan median s (goal 0.5) "
        "| failed pairs solved with 20 s | coupled frame / cloth frame (goal 2) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in report["rows"]:
        lines.append(
            f"| {r['robot']} | {100 * r['ik_success_rate']:.1f} % | {r['ik_ms']:.2f} / "
            f"{r['ik_ms_median']:.2f} | {100 * r['plan_success_rate']:.0f} % | "
            f"{r['plan_median_s']:.3f} | {r.get('plan_failures_solved_with_20s', '-')} | "
            f"{r['coupled_frame_cost_ratio']:.2f} |"
        )
    lines += ["", f"Measured at commit {_revision(report)}."]
    return "\n".join(lines)


TABLES: dict[str, Callable[[], str]] = {
    "flatten-table2": flatten_table2,
    "flatten-table1": flatten_table1,
    "flatten-more": flatten_more,
    "flatten-motion": lambda: flatten_motion(load, _revision),
    "motion-networks": lambda: motion_networks(load, _revision),
    "fling": fling,
    "fling-v1": lambda: fling_v1(load, _revision),
    "bc-sweep": bc_sweep,
    "sim-speed": sim_speed,
    "physics": physics_checks,
    "robot-speed": robot_speed,
    "fold-table1": lambda: fold_table1(load, _revision),
    "tiago-fold": lambda: tiago_fold(load, _revision),
    "unfold-air": lambda: unfold_air(load, _revision),
    "pick": lambda: pick(load, _revision),
    "keypoints": lambda: keypoints(load, _revision),
    "towel-pipeline": lambda: towel_pipeline(load, _revision),
    "towel-pipeline-sets": lambda: towel_pipeline_sets(load, _revision),
    "towel-reach": lambda: towel_reach(load, _revision),
    "towel-fold-arms": lambda: towel_fold_arms(load, _revision),
    "towel-carry-on": lambda: towel_carry_on(load, _revision),
}


def render(readme: str) -> str:
    """``readme`` with every table block regenerated from the results."""
    for name, make in TABLES.items():
        pattern = re.compile(
            rf"(<!-- table:{re.escape(name)} -->\n)(?:.*?\n)?(<!-- /table:{re.escape(name)} -->)",
            re.DOTALL,
        )
        if not pattern.search(readme):
            raise ValueError(f"README.md has no block <!-- table:{name} --> ... <!-- /table -->")
        body = make()
        readme = pattern.sub(lambda m, body=body: m.group(1) + body + "\n" + m.group(2), readme)
    return readme


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check; exit 1 if stale")
    args = parser.parse_args()
    current = README.read_text()
    fresh = render(current)
    if args.check:
        if fresh != current:
            print(
                "README.md tables differ from benchmarks/results; run benchmarks/readme_tables.py"
            )
            return 1
        print("README.md tables match benchmarks/results")
        return 0
    README.write_text(fresh)
    print(f"rewrote {len(TABLES)} tables in {README}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
