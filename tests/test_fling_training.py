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
    for name in ("full.pt", "fling_full.npz", "full_curves.png", "full_history.json"):
        assert (tmp_path / name).is_file(), name
    assert list((tmp_path / "tensorboard" / "full").glob("events.out.tfevents.*"))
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
    # The exported numpy policy acts exactly like the torch one.
    from clothlab.learning.ppo import PPO
    from clothlab.policies.fling import FlingPolicy

    ppo = PPO.policy_from_checkpoint(make_envs("full", 1), tmp_path / "full.pt")
    policy = FlingPolicy(tmp_path / "fling_full.npz")
    obs = np.random.default_rng(0).normal(size=(6, 64))
    np.testing.assert_allclose(policy(obs), np.clip(ppo.act(obs), -1, 1), atol=1e-6)
    (tmp_path / "bad.npz").write_bytes(b"not a policy")
    with pytest.raises(ValueError, match="not a valid clothlab fling policy"):
        FlingPolicy(tmp_path / "bad.npz")


def test_bench_fling_reports_every_term_of_the_seed_tables():
    result = run_fling_bench(
        FlingBench(policy="demonstrated", episodes=3, num_envs=3, progress=False)
    )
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
    with pytest.raises(ValueError, match="unknown fling policy"):
        run_fling_bench(FlingBench(policy="telepathy", episodes=1, progress=False))
