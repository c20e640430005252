"""Re-tabulates towel-pipeline results from their trial logs with the current table code
(:func:`clothlab.pipeline.towel.substep_table` and :func:`failure_counts`), in place.

For when the tables' definitions change and the trials do not: the trials are read back
from each file's log, not run again. The file keeps its ``git_revision`` (the trials') and
gains ``retabulated_at`` (the tables').

    python benchmarks/towel_retabulate.py benchmarks/results/towel_pipeline_carry_on_seed0.json ...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from clothlab.bench import git_revision
from clothlab.pipeline.towel import Outcome, Trial, failure_counts, substep_table
from clothlab.serialization import write_results


def trial_from_log(log: dict) -> Trial:
    """The :class:`Trial` a benchmark log was written from (stages, outcomes, coverage)."""
    stages = [
        (
            o["stage"],
            Outcome(o["ok"], o["failure"], o["coverage"], judged=o.get("judged")),
        )
        for o in log["outcomes"]
    ]
    return Trial(stages=stages, initial_coverage=log["coverage"]["initial"])


def retabulate(result: dict) -> dict:
    """``result`` with its Table 1 rows, end-to-end counts and failure counts recomputed."""
    trials = [trial_from_log(log) for log in result["trials"]]
    if [t.success for t in trials] != [bool(log["success"]) for log in result["trials"]]:
        raise ValueError("the logs do not give back the trials' outcomes")
    substeps = substep_table(trials)
    return {
        **result,
        "end_to_end_success": substeps.pop("end_to_end_success"),
        "end_to_end_flawless": substeps.pop("end_to_end_flawless"),
        "substeps": substeps,
        "failures": failure_counts(trials),
        "retabulated_at": git_revision(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", nargs="+", type=Path, help="towel-pipeline results files")
    for path in parser.parse_args().results:
        result = retabulate(json.loads(path.read_text()))
        write_results(result, str(path))
        print(f"{path}: end to end {result['end_to_end_success']}, substeps {result['substeps']}")


if __name__ == "__main__":
    main()
