"""The towel pipeline's state machine (seed 003): stage order, injected failures, tables."""

from __future__ import annotations

import pytest

from clothlab.bench.towel_pipeline import SEED_SUBSTEPS
from clothlab.pipeline.towel import (
    STAGES,
    Outcome,
    coverage_table,
    failure_counts,
    run_pipeline,
    substep_table,
)

COVERAGE_AFTER = {"lay_down_traced": 0.62, "lift_unfold": 0.97, "fold_1": 0.51, "fold_2": 0.27}


def scripted(fail_at: str | None = None, mode: str = "grip_lost", aligned_after: int = 1):
    """Steps that succeed (reporting the seed's coverages) until ``fail_at``, and a log of
    the stages called."""
    called: list[str] = []
    alignments = iter(range(1, 100))

    def step(stage: str):
        def run() -> Outcome:
            called.append(stage)
            coverage = COVERAGE_AFTER.get(stage)
            if stage == fail_at:
                # Only a towel laid down after tracing is measured when its stage fails.
                laid_down = stage == "lay_down_traced"
                return Outcome(False, mode, coverage=coverage if laid_down else None)
            if stage == "align":
                return Outcome(True, done=next(alignments) >= aligned_after)
            return Outcome(True, coverage=coverage)

        return run

    return {stage: step(stage) for stage in STAGES}, called


def test_a_clean_run_goes_through_every_stage_in_order():
    steps, called = scripted()
    trial = run_pipeline(steps, initial_coverage=0.28)
    assert called == list(STAGES)
    assert trial.success and trial.failure is None
    log = trial.to_json()
    assert log["states"] == list(STAGES)
    assert log["coverage"] == {
        "initial": 0.28,
        "tracing_result": 0.62,
        "lift_result": 0.97,
        "first_fold": 0.51,
        "second_fold": 0.27,
    }


@pytest.mark.parametrize(
    ("stage", "mode"),
    [
        ("grasp_lowest", "grip_lost"),
        ("trace", "grip_lost"),
        ("lay_down_traced", "edge_not_exposed"),
        ("detect_edge", "keypoint_miss"),
        ("grasp_edge", "failed_release"),
        ("fold_1", "collision"),
    ],
)
def test_an_injected_failure_ends_the_trial_there_with_its_mode(stage, mode):
    steps, called = scripted(fail_at=stage, mode=mode)
    trial = run_pipeline(steps, initial_coverage=0.3)
    assert called == list(STAGES[: STAGES.index(stage) + 1]), "nothing runs after a failure"
    assert not trial.success and trial.failure == mode
    assert trial.stages[-1][0] == stage


def test_tracing_is_tried_once_and_a_laid_down_towel_without_an_edge_still_counts_coverage():
    steps, called = scripted(fail_at="lay_down_traced", mode="edge_not_exposed")
    trial = run_pipeline(steps)
    assert called.count("trace") == 1
    assert trial.coverage("tracing_result") == 0.62 and trial.coverage("lift_result") is None


def test_alignment_repeats_until_aligned_and_gives_up_after_the_limit():
    steps, called = scripted(aligned_after=3)
    trial = run_pipeline(steps, max_alignments=3)
    assert called.count("align") == 3 and trial.success
    steps, called = scripted(aligned_after=5)
    trial = run_pipeline(steps, max_alignments=2)
    assert called.count("align") == 2 and "fold_1" not in called
    assert trial.failure == "other" and "misaligned" in trial.stages[-1][1].detail["reason"]


def test_the_tables_count_like_the_seed():
    """60 trials failing where the seed's did give the seed's Table 1 and failure counts."""
    plan = (
        [("grasp_lowest", "failed_release")] * 2
        + [("trace", "grip_lost")] * 5
        + [("lay_down_traced", "edge_not_exposed")] * 26
        + [("detect_edge", "keypoint_miss")] * 2
        + [("grasp_edge", "grip_lost")] * 2
        + [("align", "other")] * 5
        + [("fold_2", "collision")] * 1
        + [(None, "grip_lost")] * 17
    )
    trials = [run_pipeline(scripted(stage, mode)[0], initial_coverage=0.28) for stage, mode in plan]
    # The seed's Table 1, as the benchmark prints it beside the simulated one.
    table = substep_table(trials)
    assert table.pop("end_to_end_flawless") == table["end_to_end_success"]
    assert table == SEED_SUBSTEPS
    coverage = coverage_table(trials)
    assert coverage["initial"]["trials"] == 60
    assert coverage["tracing_result"] == {"mean": pytest.approx(0.62), "trials": 53}
    assert coverage["lift_result"]["trials"] == 23 and coverage["second_fold"]["trials"] == 17
    counts = failure_counts(trials)
    assert counts["edge_not_exposed"] == 26 and sum(counts.values()) == 43


def test_a_judged_failure_is_counted_where_it_happened_while_the_trial_carries_on():
    """A verdict the robot cannot see (judged from the simulator's state) fails its Table 1
    row, and the trial goes on; it is the cause when the trial fails later."""
    steps, called = scripted()
    steps["detect_edge"] = lambda: Outcome(True, judged="keypoint_miss")
    folded = run_pipeline(steps, initial_coverage=0.3)
    assert called == [s for s in STAGES if s != "detect_edge"], "every stage runs after it"
    assert folded.success and not folded.flawless and folded.failure is None
    log = folded.to_json()
    assert log["flawless"] is False and log["outcomes"][4]["judged"] == "keypoint_miss"

    steps, _ = scripted(fail_at="fold_1", mode="grip_lost")
    steps["lay_down_traced"] = lambda: Outcome(True, coverage=0.5, judged="edge_not_exposed")
    lost = run_pipeline(steps, initial_coverage=0.3)
    assert not lost.success and lost.failure == "edge_not_exposed"

    clean = run_pipeline(scripted()[0], initial_coverage=0.3)
    assert clean.success and clean.flawless and "flawless" not in clean.to_json()
    table = substep_table([folded, lost, clean])
    assert table["edge_visible_after_tracing"] == [2, 3]
    assert table["corner_keypoints_detected"] == [1, 2]
    assert table["edge_tracing_and_unfolding"] == [1, 3], "only the unfolding judged right"
    assert table["end_to_end_success"] == [2, 3] and table["end_to_end_flawless"] == [1, 3]
    assert failure_counts([folded, lost, clean])["edge_not_exposed"] == 1


def test_bad_steps_and_outcomes_are_refused():
    steps, _ = scripted()
    with pytest.raises(ValueError, match="no step given"):
        run_pipeline({k: v for k, v in steps.items() if k != "trace"})
    with pytest.raises(TypeError, match="not Outcome"):
        run_pipeline({**steps, "trace": lambda: True})
    with pytest.raises(ValueError, match="failure mode"):
        Outcome(False, "slipped on a banana")
    with pytest.raises(ValueError, match="no failure mode"):
        Outcome(True, "grip_lost")
    with pytest.raises(ValueError, match="coverage"):
        Outcome(True, coverage=float("nan"))
    with pytest.raises(ValueError, match="judged"):
        Outcome(False, "grip_lost", judged="keypoint_miss")
    with pytest.raises(ValueError, match="judged"):
        Outcome(True, judged="slipped on a banana")
    with pytest.raises(ValueError, match="max_alignments"):
        run_pipeline(steps, max_alignments=0)
