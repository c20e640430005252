"""The state machine of seed 003's towel pipeline, from a crumpled towel to a towel folded
twice (seed ``003_6657a2c65b0f0622.txt``, Figure 1 and "Evaluation").

The seed's sequence is mostly predetermined: the machine runs its stages in order, each one
a motion primitive or a perception step that reports an :class:`Outcome`. Failure is detected
per stage and ends the trial with the stage's failure mode, with the seed's best-effort
behaviour: one tracing attempt (tracing itself ends at a corner or when the cloth is about to
slip, and either way the cloth is laid down), no recovery loops. Alignment is the one repeated
stage: while the towel is misaligned or off-centre it is lifted by a short edge and laid down
again, up to ``max_alignments`` times.

Some verdicts no robot could reach: whether tracing left an edge exposed and whether the
chosen corners are one edge's are judged from the simulator's state, as the seed's authors
judged them by eye. A stage may report such a verdict as ``Outcome.judged`` and succeed, so
that the trial carries on as the robot would, not knowing: the seed's Table 1 counts the
verdict (:func:`passed`), and the trial's end says whether the towel ended folded twice
(:attr:`Trial.success`) and whether every stage was judged right on the way
(:attr:`Trial.flawless`).

The stages are given as callables, so the same machine runs the simulated pipeline and tests
that inject failures. Every trial logs its stage sequence, each stage's outcome and the
coverage measured along the way; :func:`substep_table` and :func:`coverage_table` turn trials
into the seed's Tables 1 and 2.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

#: The stages in the order the seed runs them (Figure 1's panels in brackets).
STAGES = (
    "grasp_highest",  # top-down grasp at the crumpled towel's highest point (1.1)
    "grasp_lowest",  # lift, detect the lowest point from the side camera, grasp it (1.2)
    "trace",  # tactile edge tracing, one best-effort attempt (1.3-1.4)
    "lay_down_traced",  # lay the traced towel down; fails if no edge is exposed (1.5)
    "detect_edge",  # corner keypoints of the exposed edge (1.5)
    "grasp_edge",  # grasp both corners of that edge (1.6)
    "lift_unfold",  # lift to unfold and lay down (1.7-1.8)
    "align",  # re-grasp a short edge and lay down while misaligned (1.9-1.10)
    "fold_1",  # slide grasps, first dual-arm fold arc (1.11-1.12)
    "reposition",  # drag to the centre, rotate by 60 and 30 degrees (1.13-1.15)
    "fold_2",  # second fold arc (1.16)
)
FAILURE_MODES = (
    "grip_lost",
    "failed_release",
    "edge_not_exposed",
    "keypoint_miss",
    "collision",
    "other",
)
#: Coverage rows of the seed's Table 2 and the stage after which each is measured.
COVERAGE_STAGES = {
    "initial": None,
    "tracing_result": "lay_down_traced",
    "lift_result": "lift_unfold",
    "first_fold": "fold_1",
    "second_fold": "fold_2",
}


@dataclass(frozen=True)
class Outcome:
    """What one stage reports.

    Attributes:
        ok: Whether the stage succeeded.
        failure: The failure mode (:data:`FAILURE_MODES`) when it did not.
        coverage: Coverage of the towel after the stage [-], when measured (also by a stage
            that failed after laying the towel down, as the seed's Table 2 counts it).
        done: ``align`` only: False while the towel still needs another alignment.
        detail: Anything else worth logging (JSON-ready).
        judged: The failure mode the simulator's judge found in a stage that succeeded as
            far as the robot can tell (it carries on), or ``None``.
    """

    ok: bool
    failure: str | None = None
    coverage: float | None = None
    done: bool = True
    detail: dict = field(default_factory=dict)
    judged: str | None = None

    def __post_init__(self) -> None:
        if self.ok and self.failure is not None:
            raise ValueError(f"a successful stage has no failure mode, got {self.failure!r}")
        if not self.ok and self.failure not in FAILURE_MODES:
            raise ValueError(
                f"a failed stage needs a failure mode of {FAILURE_MODES}, got {self.failure!r}"
            )
        if self.judged is not None and (not self.ok or self.judged not in FAILURE_MODES):
            raise ValueError(
                f"a judged failure belongs to a stage that succeeded and is one of "
                f"{FAILURE_MODES}, got ok={self.ok}, judged={self.judged!r}"
            )
        if self.coverage is not None and not (math.isfinite(self.coverage) and self.coverage >= 0):
            raise ValueError(f"coverage must be a finite number >= 0, got {self.coverage}")


@dataclass
class Trial:
    """The log of one run of the pipeline.

    Attributes:
        stages: Each stage run, in order, with its outcome (``align`` once per attempt).
        initial_coverage: Coverage of the crumpled towel before the first stage [-].
        extra: Anything else logged with the trial (towel, timing; JSON-ready).
    """

    stages: list[tuple[str, Outcome]] = field(default_factory=list)
    initial_coverage: float | None = None
    extra: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Whether every stage through the second fold succeeded: the towel ends folded twice."""
        return bool(self.stages) and self.stages[-1][0] == "fold_2" and self.stages[-1][1].ok

    @property
    def flawless(self) -> bool:
        """Whether the trial succeeded with no stage judged failed on the way (the seed's
        end-to-end success); the same as :attr:`success` when judged failures end trials."""
        return self.success and self.first_judged is None

    @property
    def first_judged(self) -> str | None:
        """The first judged failure mode (:attr:`Outcome.judged`), or ``None``."""
        return next((o.judged for _, o in self.stages if o.judged is not None), None)

    @property
    def failure(self) -> str | None:
        """Why the trial failed, or ``None`` if it succeeded: the first judged failure if a
        stage carried on past one (the cause), else the failure mode that ended it."""
        if self.success or not self.stages:
            return None
        return self.first_judged or self.stages[-1][1].failure

    def outcome(self, stage: str) -> Outcome | None:
        """The last outcome of ``stage``, or ``None`` if the trial did not reach it."""
        found = [o for s, o in self.stages if s == stage]
        return found[-1] if found else None

    def coverage(self, row: str) -> float | None:
        """Coverage at a row of the seed's Table 2 (:data:`COVERAGE_STAGES`), if measured."""
        stage = COVERAGE_STAGES[row]
        if stage is None:
            return self.initial_coverage
        outcome = self.outcome(stage)
        return None if outcome is None else outcome.coverage

    def to_json(self) -> dict:
        return {
            "states": [s for s, _ in self.stages],
            "outcomes": [
                {
                    "stage": s,
                    "ok": o.ok,
                    "failure": o.failure,
                    "coverage": o.coverage,
                    **({"judged": o.judged} if o.judged is not None else {}),
                    **o.detail,
                }
                for s, o in self.stages
            ],
            "success": self.success,
            **({"flawless": self.flawless} if self.first_judged is not None else {}),
            "failure": self.failure,
            "coverage": {row: self.coverage(row) for row in COVERAGE_STAGES},
            **self.extra,
        }


def run_pipeline(
    steps: Mapping[str, Callable[[], Outcome]],
    initial_coverage: float | None = None,
    max_alignments: int = 3,
) -> Trial:
    """Runs the stages in order until one fails or the second fold is done.

    Args:
        steps: A callable per stage of :data:`STAGES`, each returning its :class:`Outcome`.
        initial_coverage: Coverage of the crumpled towel [-], logged as Table 2's first row.
        max_alignments: Most ``align`` attempts; a towel still misaligned after them ends
            the trial (``other``).
    """
    missing = [s for s in STAGES if s not in steps]
    if missing:
        raise ValueError(f"no step given for stages {missing}")
    if int(max_alignments) != max_alignments or max_alignments < 1:
        raise ValueError(f"max_alignments must be an integer >= 1, got {max_alignments}")
    trial = Trial(initial_coverage=initial_coverage)
    for stage in STAGES:
        attempts = max_alignments if stage == "align" else 1
        for _ in range(attempts):
            outcome = steps[stage]()
            if not isinstance(outcome, Outcome):
                raise TypeError(f"step {stage!r} returned {type(outcome).__name__}, not Outcome")
            trial.stages.append((stage, outcome))
            if not outcome.ok:
                return trial
            if outcome.done:
                break
        if stage == "align" and not outcome.done:
            reason = f"still misaligned after {max_alignments} alignments"
            trial.stages.append((stage, Outcome(False, "other", detail={"reason": reason})))
            return trial
    return trial


#: Rows of the seed's Table 1 and the stage a trial must get through for each. Each row
#: counts the trials that got through the row before it (the seed: 58/60, 27/58, 25/27, ...).
SUBSTEP_ROWS = (
    ("tracing_can_start", "grasp_lowest"),
    ("edge_visible_after_tracing", "lay_down_traced"),
    ("corner_keypoints_detected", "detect_edge"),
    ("edge_grasped_for_lift", "lift_unfold"),
    ("alignment", "align"),
    ("folding", "fold_2"),
)


#: The stages of the seed's unfolding (Figure 1.1-1.8), Table 1's first row.
UNFOLDING = STAGES[: STAGES.index("lift_unfold") + 1]


def passed(trial: Trial, stage: str) -> bool:
    """Whether the trial got through ``stage``, judged right (the machine stops at the first
    failure the robot sees; a judged one it carries on past)."""
    outcome = trial.outcome(stage)
    return outcome is not None and outcome.ok and outcome.judged is None


def substep_table(trials: Sequence[Trial]) -> dict:
    """The seed's Table 1 as ``[successes, trials counted]`` per row, plus
    ``edge_tracing_and_unfolding`` (every stage through the lift judged right, of all
    trials), ``end_to_end_success`` (folded twice) and ``end_to_end_flawless`` (folded twice
    with every stage judged right; the same count unless stages carried on past judged
    failures)."""
    table = {}
    counted = list(trials)
    for name, stage in SUBSTEP_ROWS:
        through = [t for t in counted if passed(t, stage)]
        table[name] = [len(through), len(counted)]
        counted = through
    table["edge_tracing_and_unfolding"] = [
        sum(all(passed(t, stage) for stage in UNFOLDING) for t in trials),
        len(trials),
    ]
    table["end_to_end_success"] = [sum(t.success for t in trials), len(trials)]
    table["end_to_end_flawless"] = [sum(t.flawless for t in trials), len(trials)]
    return table


def coverage_table(trials: Sequence[Trial]) -> dict:
    """The seed's Table 2: per row the mean coverage over the trials that measured it and
    their number, ``{"mean": ..., "trials": ...}`` (the seed warns of the upward bias: later
    rows count only the trials that got there)."""
    table = {}
    for row in COVERAGE_STAGES:
        values = [c for t in trials if (c := t.coverage(row)) is not None]
        mean = float(sum(values) / len(values)) if values else None
        table[row] = {"mean": mean, "trials": len(values)}
    return table


def failure_counts(trials: Sequence[Trial]) -> dict:
    """Trials ended by each failure mode."""
    return {mode: sum(t.failure == mode for t in trials) for mode in FAILURE_MODES}
