"""The behaviour-cloning policies: shipped weights, bad weight files, the train command."""

import json

import numpy as np
import pytest

from clothlab.policies import make_policy
from clothlab.policies.bc import ASSETS
from clothlab.tasks.flatten import FlattenConfig, FlattenTask


@pytest.fixture(scope="module")
def pentagon_task():
    task = FlattenTask(
        FlattenConfig(cloth="pentagon-0.35", markers=True, start_pool=2, fast_actions=True), 2
    )
    task.reset(np.arange(2), np.arange(2))
    return task


def test_the_shipped_variants_load_the_networks_they_name(pentagon_task):
    policies = {
        name: make_policy(pentagon_task, name) for name in ("bc", "bc-single", "bc-straight")
    }
    assert policies["bc"].weights.num_components == 7
    assert policies["bc-single"].weights.num_components == 1
    assert policies["bc"].weights.meta["cloth"] == "pentagon-0.35"
    assert (policies["bc"].motion, policies["bc-straight"].motion) == ("demonstrated", "straight")
    observation = pentagon_task.observation()
    actions = {}
    for name, policy in policies.items():
        policy.reset(np.arange(2), np.arange(2))
        actions[name] = policy.act(observation, np.arange(2))
        policy.reset(np.arange(2), np.arange(2))  # deterministic: the same action again
        np.testing.assert_array_equal(policy.act(observation, np.arange(2)), actions[name])
    np.testing.assert_array_equal(actions["bc"], actions["bc-straight"])  # one network, two motions
    assert not np.allclose(actions["bc"], actions["bc-single"])


def test_the_shipped_towel_weights_act_on_the_towel():
    """``bc_square-0.5_m7.npz`` (the image-to-motion table's bc row) is the towel's network:
    it loads by cloth name and proposes finite actions inside the action space."""
    task = FlattenTask(FlattenConfig(cloth="square-0.5", markers=True, start_pool=2), 2)
    task.reset(np.arange(2), np.arange(2))
    policy = make_policy(task, "bc")
    assert policy.weights.meta["cloth"] == "square-0.5" and policy.weights.num_components == 7
    policy.reset(np.arange(2), np.arange(2))
    actions = policy.act(task.observation(), np.arange(2))
    assert actions.shape == (2, 4) and np.all(np.isfinite(actions))
    assert np.all(np.abs(actions) <= 1.0)


def test_bad_weight_files_name_the_problem(pentagon_task, tmp_path):
    with pytest.raises(FileNotFoundError, match="clothlab train bc"):
        make_policy(pentagon_task, "bc", weights=tmp_path / "none.npz")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ValueError, match="not a valid clothlab MDN weight file"):
        make_policy(pentagon_task, "bc", weights=corrupt)
    square = FlattenTask(FlattenConfig(cloth="square-0.35", start_pool=1), 1)
    with pytest.raises((ValueError, FileNotFoundError), match="clothlab train bc"):
        make_policy(square, "bc")
    # NaN weights and layers that do not chain are refused at load, naming the file.
    shipped = dict(np.load(ASSETS / "bc_pentagon-0.35_m7.npz"))
    poisoned = {**shipped, "layer1_weight": shipped["layer1_weight"].copy()}
    poisoned["layer1_weight"][0, 0] = np.nan
    np.savez(tmp_path / "nan.npz", **poisoned)
    with pytest.raises(ValueError, match=r"nan\.npz.*NaN"):
        make_policy(pentagon_task, "bc", weights=tmp_path / "nan.npz")
    chopped = {**shipped, "layer1_weight": shipped["layer1_weight"][:, :-1]}
    np.savez(tmp_path / "chopped.npz", **chopped)
    with pytest.raises(ValueError, match=r"chopped\.npz.*inputs"):
        make_policy(pentagon_task, "bc", weights=tmp_path / "chopped.npz")


def test_shipped_bc_policy_unfolds_eight_fixed_wrapped_pentagons():
    """Fails if the shipped weights are wrong: the learned method of seed 002 reaches at least
    0.9 mean coverage on 8 fixed wrapped starts of the benchmark set (Table II: 0.98)."""
    from clothlab.bench.flatten import FlattenBench, run_flatten_bench

    result = run_flatten_bench(
        FlattenBench(policy="bc", cloth="pentagon-0.35", episodes=8, num_envs=4, progress=False)
    )
    assert result["initial_coverage_mean"] < 0.6
    assert result["coverage_mean"] >= 0.9


def test_train_bc_smoke(tmp_path):
    pytest.importorskip("torch")
    from clothlab.learning.train_bc import TrainBC, train_bc

    args = TrainBC(
        data=tmp_path / "demos",
        record_episodes=2,
        dagger_rounds=1,
        dagger_episodes=1,
        components=(2,),
        sweep=(1, 2),
        out_dir=tmp_path / "out",
        epochs=3,
        progress=False,
    )
    summary = train_bc(args)
    weights = tmp_path / "out" / "bc_pentagon-0.35_m2.npz"
    assert weights.is_file() and (tmp_path / "out" / "bc_sweep.png").is_file()
    assert (tmp_path / "demos-dagger1" / "meta.json").is_file()
    assert set(summary["sweep"]) == {1, 2}
    assert np.isfinite(summary["models"][2]["validation_nll"])
    saved = json.loads((tmp_path / "out" / "bc_training.json").read_text())
    assert saved["states"] == summary["states"] > 0
