"""Re-counts towel-pipeline results by a stricter success: folded twice *and* unfolded before
folding (the aligned towel's coverage at least ``--min-unfolded``).

Since commit 08fc975 the pipeline ends a trial whose aligned towel still lies folded
(``FoldConfig.min_unfolded``), so its ``end_to_end_success`` already is this count. Results
from before counted every trial whose two folds roughly halved the covered area, also those of
a towel that lay folded in half when the folding began. The trials up to alignment are the
same either way, so this re-count of an older result is what the stricter pipeline gives.

    python benchmarks/towel_unfolded_recount.py benchmarks/results/towel_pipeline.json ... \
        [--min-unfolded 0.8] [--json PATH]

The JSON's ``git_revision`` is the commit the re-count ran at; each row keeps the revision of
the result it re-counts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def recount(result: dict, min_unfolded: float) -> dict:
    """The trials folded twice, and of those the ones whose towel covered at least
    ``min_unfolded`` [-] when the (last) alignment accepted it."""
    folded = [trial for trial in result["trials"] if trial["success"]]
    unfolded = 0
    for trial in folded:
        aligned = [o for o in trial["outcomes"] if o["stage"] == "align"][-1]
        unfolded += aligned["coverage"] >= min_unfolded
    return {
        "git_revision": result["git_revision"],
        "trials": len(result["trials"]),
        "folded_twice": len(folded),
        "folded_twice_from_unfolded": unfolded,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", nargs="+", type=Path, help="towel-pipeline JSON files")
    parser.add_argument("--min-unfolded", type=float, default=0.8, help="least coverage [-]")
    parser.add_argument("--json", type=Path, help="write the counts here")
    args = parser.parse_args()
    if not 0.0 <= args.min_unfolded <= 1.0:
        parser.error(f"--min-unfolded must lie in [0, 1], got {args.min_unfolded}")
    counts = {}
    for path in args.results:
        if not path.is_file():
            parser.error(f"no results file {path}")
        counts[path.name] = recount(json.loads(path.read_text()), args.min_unfolded)
        row = counts[path.name]
        print(
            f"{path.name}: folded twice {row['folded_twice']}/{row['trials']}, of them from a "
            f"towel unfolded to >= {args.min_unfolded}: {row['folded_twice_from_unfolded']} "
            f"(at {row['git_revision'][:7]})"
        )
    if args.json:
        from clothlab.serialization import git_revision

        written = {"git_revision": git_revision(), "min_unfolded": args.min_unfolded}
        args.json.write_text(json.dumps({**written, "results": counts}, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
