"""Picking with PPO (seed 004): the imitation start, a tiny training run that exports a policy
the benchmark runs, seeded determinism of training, and an Optuna + Ray Tune sweep of two
tiny trials."""

import json

import numpy as np
import pytest

pytest.importorskip("torch")


def _tiny(tmp_path, name="run", **extra):
    from clothlab.learning.train_pick import TrainPick

    settings = dict(
        num_envs=4,
        total_steps=256,
        demo_episodes=4,
        threads=1,
        out_dir=tmp_path,
        name=name,
        progress=False,
    )
    settings.update(extra)
    return TrainPick(**settings)


def test_demonstrations_of_the_script_succeed_and_the_clone_fits_them():
    import clothlab
    from clothlab.learning.pick_imitation import clone_into, collect_demonstrations
    from clothlab.learning.ppo import PPO, PPOConfig
    from clothlab.tasks.pick import PickTask
    from clothlab.tasks.pick_config import PickConfig

    task = PickTask(PickConfig(threads=1), 4)
    demos = collect_demonstrations(task, episodes=8, noise=0.1, seed=0)
    assert demos.episodes == 8 and demos.success_rate >= 0.75
    assert demos.observations.shape[1] == 24 and demos.actions.shape[1] == 5
    assert np.all(np.abs(demos.actions) <= 1) and demos.returns.max() > 5  # the bonus, scaled
    envs = clothlab.make_vec("clothlab/PickStatic-v0", 2, autoreset_mode="Disabled", threads=1)
    ppo = PPO(envs, PPOConfig(hidden=(64, 64), activation="elu"))
    stats = clone_into(ppo, demos, epochs=40)
    # the clone explains most of the variance of the script's actions
    assert stats["actor_mse"] < 0.5 * demos.actions.var(axis=0).mean()
    np.testing.assert_allclose(ppo.norm.mean, demos.observations.mean(axis=0))


def test_a_tiny_run_exports_a_policy_the_benchmark_runs_and_training_is_seeded(tmp_path):
    from clothlab.bench.pick import PickBench, run_pick_bench
    from clothlab.learning.train_pick import train_pick
    from clothlab.policies.pick import PickNetwork

    first = train_pick(_tiny(tmp_path, "a"))
    second = train_pick(_tiny(tmp_path, "b"))
    assert first["steps"] == 256 and first["updates"] == 2
    history = json.loads((tmp_path / "a_history.json").read_text())
    assert len(history) == 2 and "reward/fingertips" in history[0]
    assert (tmp_path / "a_curves.png").is_file() and (tmp_path / "a.pt").is_file()
    a, b = PickNetwork(first["policy"]), PickNetwork(second["policy"])
    for (wa, ba), (wb, bb) in zip(a.layers, b.layers, strict=True):
        np.testing.assert_array_equal(wa, wb)
        np.testing.assert_array_equal(ba, bb)
    assert a.env_kwargs["objects"] == "lemon"
    results = run_pick_bench(
        PickBench(policy="ppo", weights=first["policy"], episodes=3, num_envs=3, progress=False)
    )
    assert results["episodes"] == 3 and 0.0 <= results["success_rate"] <= 1.0
    assert results["training"]["steps"] == 256


def test_train_pick_rejects_bad_settings(tmp_path):
    with pytest.raises(ValueError, match="unknown settings"):
        _tiny(tmp_path, overrides={"gravity": 1.0})
    with pytest.raises(ValueError, match="target_height"):
        _tiny(tmp_path, overrides={"target_height": 5.0})
    with pytest.raises(ValueError, match="--env"):
        _tiny(tmp_path, env="river")


def test_an_optuna_ray_sweep_of_two_tiny_trials(tmp_path):
    pytest.importorskip("ray")
    pytest.importorskip("optuna")
    from clothlab.sweep import SEARCH_SPACE, SweepPick, sweep_pick

    results = sweep_pick(
        SweepPick(
            trials=2,
            steps_per_trial=128,
            num_envs=4,
            demo_episodes=2,
            eval_episodes=2,
            concurrency=2,
            out_dir=tmp_path,
        )
    )
    assert len(results["trials"]) == 2 and not results["failed_trials"]
    for trial in results["trials"]:
        for name, (kind, low, high) in SEARCH_SPACE.items():
            value = np.log(trial[name]) if kind == "log" else trial[name]
            assert low - 1e-9 <= value <= high + 1e-9
        assert 0.0 <= trial["success_rate"] <= 1.0
    assert (tmp_path / "sweep.csv").read_text().count("\n") == 3
    assert (tmp_path / "parallel_coordinates.png").is_file()
