"""README tables of seed 003's parts: the towel-corner keypoint detector on held-out images,
the towel pipeline on each start set, the pipeline's positions against the seed's arms'
reach, its folds on those arms, and the trials carried on past the judged verdicts.

Rendered by ``benchmarks/readme_tables.py`` from ``benchmarks/results/keypoints_<D>.json``
(``clothlab bench keypoints --detector D --json ...``), ``towel_pipeline*.json``
(``clothlab bench towel-pipeline``) and ``towel_reach*.json`` (``benchmarks/towel_reach.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from clothlab.bench.fling import bootstrap_ci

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


#: The towel-pipeline results of start sets 0-3, with the network and with perfect corners.
START_SETS = {
    0: ("towel_pipeline", "towel_pipeline_true_corners"),
    1: ("towel_pipeline_seed1", "towel_pipeline_true_corners_seed1"),
    2: ("towel_pipeline_seed2", "towel_pipeline_true_corners_seed2"),
    3: ("towel_pipeline_seed3", "towel_pipeline_true_corners_seed3"),
}


#: The default runs before the alignment's change at 228f578 (at 6d27f23): the floating
#: twins of the runs held up at 1.0 m and of the folds on the arms, which ran that code.
BEFORE_ALIGN_CHANGE = {seed: f"towel_pipeline_6d27f23_seed{seed}" for seed in START_SETS}


def _rate(trials: list[dict]) -> str:
    """Successes of ``trials`` as ``k/n (p %)`` and the share's 95 % bootstrap interval."""
    success = np.array([trial["success"] for trial in trials], dtype=float)
    low, high = bootstrap_ci(success, np.mean)
    return f"{_share(int(success.sum()), len(success))} | {100 * low:.0f}-{100 * high:.0f} %"


def towel_pipeline_sets(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """End-to-end success on each start set and on all four together, with the keypoint
    network and with perfect edge corners, each with its 95 % bootstrap interval."""
    lines = [
        "| start set (`--seed`) | end to end | 95 % CI | corners detected | alignment "
        "| end to end, perfect edge corners | 95 % CI |",
        "|---|---|---|---|---|---|---|",
    ]
    pooled: dict[str, list] = {"net": [], "perfect": []}
    counts = np.zeros((2, 2), dtype=int)
    results = []
    for seed, (net_name, perfect_name) in START_SETS.items():
        net, perfect = load(net_name), load(perfect_name)
        results += [net, perfect]
        pooled["net"] += net["trials"]
        pooled["perfect"] += perfect["trials"]
        steps = net["substeps"]
        detected, aligned = steps["corner_keypoints_detected"], steps["alignment"]
        counts += [detected, aligned]
        lines.append(
            f"| {seed} | {_rate(net['trials'])} | {_share(*detected)} | {_share(*aligned)} "
            f"| {_rate(perfect['trials'])} |"
        )
    lines.append(
        f"| all {len(pooled['net'])} | {_rate(pooled['net'])} | {_share(*counts[0])} "
        f"| {_share(*counts[1])} | {_rate(pooled['perfect'])} |"
    )
    lines += ["", f"Measured at commit {revision(*results)}."]
    return "\n".join(lines)


#: Hang heights [m] of the reach comparison and their result files' suffix.
HANG_RUNS = {1.4: "", 1.0: "_hang_1.0"}


def towel_reach(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """Per stage, the share of the positions the floating grippers took that seed 003's two
    arms reach and the trials that leave their reach, with the towel held up at 1.4 and at
    1.0 m; then the end-to-end success on each start set at both heights."""
    reach = {height: load(f"towel_reach{suffix}") for height, suffix in HANG_RUNS.items()}
    heights = list(HANG_RUNS)
    lines = [
        "| stage | "
        + " | ".join(f"reached, {h} m | trials out of reach, {h} m" for h in heights)
        + " |",
        "|---|" + "---|---|" * len(heights),
    ]
    # The stages in the pipeline's order (the JSON's per-trial counts) in which a gripper moved.
    stages = [
        stage
        for stage in reach[heights[0]]["trials_out_of_reach_in"]
        if any(stage in reach[h]["stages"] for h in heights)
    ]
    for stage in stages:
        cells = []
        for height in heights:
            result = reach[height]
            row = result["stages"].get(stage)
            share = "-" if row is None else f"{100 * row['share_reached']:.0f} %"
            out = result["trials_out_of_reach_in"][stage]
            cells += [share, f"{out}/{len(result['trials'])}"]
        lines.append(f"| {stage} | " + " | ".join(cells) + " |")
    within = [
        f"- | {reach[h]['trials_within_reach']}/{len(reach[h]['trials'])} within" for h in heights
    ]
    lines.append("| whole trial | " + " | ".join(within) + " |")
    lines += [
        "",
        "| start set (`--seed`) | "
        + " | ".join(f"end to end, {h} m | 95 % CI" for h in heights)
        + " |",
        "|---|" + "---|---|" * len(heights),
    ]
    results = list(reach.values())
    pooled: dict[float, list] = {h: [] for h in heights}
    for seed, net_name in BEFORE_ALIGN_CHANGE.items():
        cells = []
        for height in heights:
            suffix = HANG_RUNS[height]
            run = load(f"towel_pipeline{suffix}_seed{seed}" if suffix else net_name)
            results.append(run)
            pooled[height] += run["trials"]
            cells.append(_rate(run["trials"]))
        lines.append(f"| {seed} | " + " | ".join(cells) + " |")
    total = len(pooled[heights[0]])
    lines.append(f"| all {total} | " + " | ".join(_rate(pooled[h]) for h in heights) + " |")
    lines += ["", f"Measured at commit {revision(*results)}."]
    return "\n".join(lines)


def _arm_counts(trials: list[dict]) -> dict[str, int]:
    """Of the trials the arms folded in, how many turned the stack between the folds (and
    how many of those folded twice), needed a tilted grasp, had a grasp out of reach, turned
    the wrist off its rotation, or lost the IK (position too) in some frame."""
    stats = [t["arms"] for t in trials if t.get("arms")]
    turned = [
        t
        for t in trials
        if any(o["stage"] == "reposition" and "turned" in o for o in t["outcomes"])
    ]
    return {
        "turns": len(turned),
        "turns_folded": sum(bool(t["success"]) for t in turned),
        "tilted": sum(s["tilted"] > 0 for s in stats),
        "unreached": sum(s["unreached"] > 0 for s in stats),
        "turned": sum(s["turned"] > 0 for s in stats),
        "ik_failures": sum(s["ik_failures"] > 0 for s in stats),
    }


def towel_fold_arms(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """The two folds on the floating grippers and on seed 003's two arms
    (``towel_pipeline_fold_arms_seed<S>.json``, ``--fold-arms``), trial by trial from the same
    aligned towels: per start set, then per towel over the four sets."""
    lines = [
        "| start set (`--seed`) | trials reaching fold 1 | folded twice, floating grippers "
        "| folded twice, arms | end to end, arms | 95 % CI |",
        "|---|---|---|---|---|---|",
    ]
    results, pooled, by_towel = [], {"floating": [], "arms": []}, {}
    for seed, net_name in BEFORE_ALIGN_CHANGE.items():
        floating, arms = load(net_name), load(f"towel_pipeline_fold_arms_seed{seed}")
        results += [floating, arms]
        pairs = [
            (f, a)
            for f, a in zip(floating["trials"], arms["trials"], strict=True)
            if "fold_1" in a["states"]
        ]
        pooled["floating"] += [f for f, _ in pairs]
        pooled["arms"] += [a for _, a in pairs]
        for f, a in pairs:
            row = by_towel.setdefault(a["towel"], [0, 0, 0])
            row[0] += 1
            row[1] += bool(f["success"])
            row[2] += bool(a["success"])
        folded = [
            sum(bool(f["success"]) for f, _ in pairs),
            sum(bool(a["success"]) for _, a in pairs),
        ]
        lines.append(
            f"| {seed} | {len(pairs)} | {_share(folded[0], len(pairs))} "
            f"| {_share(folded[1], len(pairs))} | {_rate(arms['trials'])} |"
        )
    reached = len(pooled["arms"])
    lines.append(
        f"| all | {reached} | {_share(sum(t['success'] for t in pooled['floating']), reached)} "
        f"| {_share(sum(t['success'] for t in pooled['arms']), reached)} "
        f"| {_rate([t for r in results[1::2] for t in r['trials']])} |"
    )
    lines += [
        "",
        "| towel | trials reaching fold 1 | folded twice, floating | folded twice, arms |",
    ]
    lines.append("|---|---|---|---|")
    for name, (count, floating_ok, arms_ok) in by_towel.items():
        lines.append(f"| {name} | {count} | {floating_ok} | {arms_ok} |")
    counts = _arm_counts(pooled["arms"])
    lines += [
        "",
        f"Of the {reached} trials the arms folded in: the stack turned between the folds "
        f"{counts['turns']} ({counts['turns_folded']} of them folded twice), a grasp tilted "
        f"to reach {counts['tilted']}, a grasp out of reach even so {counts['unreached']}, "
        f"the wrist turned off its rotation on an arc {counts['turned']}, the IK lost in some "
        f"frame "
        f"{counts['ik_failures']}.",
        "",
        f"Measured at commit {revision(*results)}.",
    ]
    return "\n".join(lines)


#: Start sets run with ``--carry-on`` (``towel_pipeline_carry_on_seed<S>.json``).
CARRY_ON_SETS = (0, 1, 2, 3)
#: The verdicts judged from the simulator's state that ``--carry-on`` goes on past.
JUDGED = ("edge_not_exposed", "keypoint_miss")


def _first_judged(trial: dict) -> str | None:
    return next((o["judged"] for o in trial["outcomes"] if "judged" in o), None)


def towel_carry_on(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """End to end with the judged verdicts ending trials (the default) and with the robot
    carrying on past them (``--carry-on``), per start set: towels folded twice, those with
    every stage judged right (flawless), and what became of the trials judged failed."""
    lines = [
        "| start set (`--seed`) | judged verdicts end the trial | carried on: folded twice "
        "| 95 % CI | carried on: flawless | judged failed, carried on | of those, folded twice |",
        "|---|---|---|---|---|---|---|",
    ]
    results, pooled_default, pooled = [], [], []
    for seed in CARRY_ON_SETS:
        default, carried = load(START_SETS[seed][0]), load(f"towel_pipeline_carry_on_seed{seed}")
        results += [default, carried]
        pooled_default += default["trials"]
        pooled += carried["trials"]
        lines.append(f"| {seed} | " + _carry_on_cells(default["trials"], carried["trials"]))
    lines.append(f"| all {len(pooled)} | " + _carry_on_cells(pooled_default, pooled))
    lines += [
        "",
        "| judged failure (the first in a trial) | trials | folded twice |",
        "|---|---|---|",
    ]
    for mode in JUDGED:
        judged = [t for t in pooled if _first_judged(t) == mode]
        lines.append(
            f"| {mode.replace('_', ' ')} | {len(judged)} | "
            f"{_share(sum(bool(t['success']) for t in judged), len(judged))} |"
        )
    lines += ["", f"Measured at commit {revision(*results)}."]
    return "\n".join(lines)


def _carry_on_cells(default: list[dict], carried: list[dict]) -> str:
    judged = [t for t in carried if _first_judged(t) is not None]
    flawless = sum(bool(t["success"]) and _first_judged(t) is None for t in carried)
    return (
        f"{_share(sum(bool(t['success']) for t in default), len(default))} | {_rate(carried)} "
        f"| {_share(flawless, len(carried))} | {len(judged)} "
        f"| {_share(sum(bool(t['success']) for t in judged), len(judged))} |"
    )
