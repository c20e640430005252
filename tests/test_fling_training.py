"""`clothlab train fling` and `clothlab bench fling` on tiny budgets."""

import json

import numpy as np
import pytest

pytest.importorskip("torch")

from clothlab.bench.fling import FlingBench, run_fling_bench  # noqa: E402
from clothlab.learning.train_fling import TrainFling, make_envs, train_fling  # noqa: E402


def test_train_fling_smoke_writes_a_resumable_run_that_the_bench_evaluates(tmp_path):
    args = TrainFling(total_episodes=8, num_envs=4, out_dir=tmp_path, progress=False)
    summary = train_fling(args)
    assert summary["episodes"] == 8 and np.isfinite(summary["return"])
    for name in ("full.pt", "full_curves.png", "full_history.json"):
        assert (tmp_path / name).is_file(), name
    history = json.loads((tmp_path / "full_history.json").read_text())
    assert len(history) == 2 and "reward/area" in history[0] and "coverage" in history[0]
    resumed = train_fling(TrainFling(**{**vars(args), "resume": True}))
    assert resumed["episodes"] == 8  # already done: nothing more to train
    result = run_fling_bench(
        FlingBench(
            policy="full", checkpoint=tmp_path / "full.pt", episodes=4, num_envs=4, progress=False
        )
    )
    assert 0.0 <= result["coverage_mean"] <= 1.2 and 0.0 <= result["frac_over_80"] <= 1.0


def test_bench_fling_reports_every_term_of_the_seed_tables():
    result = run_fling_bench(FlingBench(episodes=3, num_envs=3, progress=False))
    for key in ("coverage_mean", "coverage_std", "frac_over_80"):
        assert key in result
    for term in ("area", "height", "corner_x", "direction", "action", "total"):
        assert f"{term}_mean" in result and f"{term}_std" in result
    assert [e["seed"] for e in result["episodes"]] == [1000, 1001, 1002]
    assert all(0.45 <= e["length"] <= 0.7 for e in result["episodes"])


def test_unknown_regimes_and_missing_checkpoints_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown regime"):
        make_envs("sideways", 2)
    with pytest.raises(FileNotFoundError, match="clothlab train"):
        run_fling_bench(FlingBench(checkpoint=tmp_path / "none.pt", episodes=1, progress=False))
    with pytest.raises(ValueError, match="needs --checkpoint"):
        run_fling_bench(FlingBench(policy="full", episodes=1, progress=False))
