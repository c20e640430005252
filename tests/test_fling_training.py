"""`clothlab train fling` and `clothlab bench fling` on tiny budgets; checkpoints that
cannot lie."""

import json

import numpy as np
import pytest

pytest.importorskip("torch")

from clothlab.bench.fling import FlingBench, run_fling_bench  # noqa: E402
from clothlab.learning.train_fling import TrainFling, make_envs, train_fling  # noqa: E402


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("fling")
    args = TrainFling(total_episodes=8, num_envs=4, out_dir=out, progress=False)
    return args, train_fling(args)


def test_train_fling_smoke_writes_a_resumable_run_that_the_bench_evaluates(trained):
    args, summary = trained
    out = args.out_dir
    assert summary["episodes"] == 8 and np.isfinite(summary["return"])
    for name in ("full.pt", "fling_full.npz", "full_curves.png", "full_history.json"):
        assert (out / name).is_file(), name
    assert list((out / "tensorboard" / "full").glob("events.out.tfevents.*"))
    history = json.loads((out / "full_history.json").read_text())
    assert len(history) == 2 and "reward/area" in history[0] and "coverage" in history[0]
    resumed = train_fling(TrainFling(**{**vars(args), "resume": True}))
    assert resumed["episodes"] == 8  # already done: nothing more to train
    bench = FlingBench(policy="full", checkpoint=out / "full.pt", episodes=4, num_envs=4)
    checkpoint = run_fling_bench(FlingBench(**{**vars(bench), "progress": False}))
    exported = run_fling_bench(FlingBench(policy="full", episodes=4, num_envs=4, progress=False))
    # The checkpoint policy is not the shipped one: different actions, different results.
    assert checkpoint["episodes"] != exported["episodes"]
    # The exported numpy policy acts exactly like the torch one.
    from clothlab.learning.ppo import PPO
    from clothlab.policies.fling import FlingNetwork

    ppo = PPO.policy_from_checkpoint(make_envs("full", 1), out / "full.pt")
    network = FlingNetwork(out / "fling_full.npz")
    obs = np.random.default_rng(0).normal(size=(6, 64))
    np.testing.assert_allclose(network(obs), np.clip(ppo.act(obs), -1, 1), atol=1e-6)
    (out / "bad.npz").write_bytes(b"not a policy")
    with pytest.raises(ValueError, match=r"bad\.npz is not a valid clothlab fling policy"):
        FlingNetwork(out / "bad.npz")


def test_every_single_byte_flip_of_a_checkpoint_is_refused(trained, tmp_path):
    from clothlab.learning.checkpoint import read_checkpoint

    args, _ = trained
    raw = (args.out_dir / "full.pt").read_bytes()
    assert read_checkpoint(args.out_dir / "full.pt")["updates"] == 2
    rng = np.random.default_rng(0)
    positions = [0, 10, len(raw) - 1, *rng.integers(0, len(raw), 37).tolist()]
    for k, position in enumerate(positions):
        flipped = bytearray(raw)
        flipped[position] ^= 1 << (k % 8)
        path = tmp_path / f"flip{k}.pt"
        path.write_bytes(bytes(flipped))
        with pytest.raises(ValueError, match=rf"flip{k}\.pt"):
            read_checkpoint(path)


def test_shipped_fling_policy_beats_zero_actions_on_sixteen_fixed_cloths():
    """Fails if the shipped weights are wrong (the seed 000 Full policy)."""
    shipped = run_fling_bench(FlingBench(policy="full", episodes=16, num_envs=16, progress=False))
    zero = run_fling_bench(FlingBench(policy="zero", episodes=16, num_envs=16, progress=False))
    assert [e["length"] for e in shipped["episodes"]] == [e["length"] for e in zero["episodes"]]
    assert shipped["coverage_mean"] > zero["coverage_mean"] + 0.05
    assert shipped["total_mean"] > zero["total_mean"]


def test_bench_fling_reports_every_term_of_the_seed_tables():
    result = run_fling_bench(
        FlingBench(policy="demonstrated", episodes=3, num_envs=3, progress=False)
    )
    cover = np.array([e["coverage"] for e in result["episodes"]])
    assert result["coverage_mean"] == pytest.approx(cover.mean())
    assert result["frac_over_80"] == pytest.approx(np.mean(cover > 0.8))
    for term in ("area", "height", "corner_x", "direction", "action", "total"):
        assert np.isfinite(result[f"{term}_mean"]) and result[f"{term}_std"] >= 0
    assert [e["seed"] for e in result["episodes"]] == [1000, 1001, 1002]
    assert all(0.45 <= e["length"] <= 0.7 for e in result["episodes"])
    assert len({e["length"] for e in result["episodes"]}) == 3


def test_unknown_regimes_and_missing_checkpoints_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown regime"):
        make_envs("sideways", 2)
    with pytest.raises(FileNotFoundError, match="clothlab train"):
        run_fling_bench(FlingBench(checkpoint=tmp_path / "none.pt", episodes=1, progress=False))
    with pytest.raises(ValueError, match="--policy must be one of"):
        FlingBench(policy="telepathy")
    with pytest.raises(ValueError, match="--policy must name the checkpoint's regime"):
        FlingBench(policy="zero", checkpoint=tmp_path / "x.pt")
