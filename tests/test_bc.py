"""The behaviour-cloning policies: shipped weights, bad weight files, the train command."""

import json

import numpy as np
import pytest

from clothlab.perception import fabric_features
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


@pytest.mark.parametrize("name", ["bc", "bc-single", "bc-straight"])
def test_shipped_networks_pick_near_a_marked_corner_before_any_snapping(pentagon_task, name):
    policy = make_policy(pentagon_task, name)
    policy.reset(np.arange(2), np.arange(2))
    observation = pentagon_task.observation()
    context = pentagon_task.policy_context()
    table_depth = context.camera.plane_depth(float(context.table_heights[0]))
    features = fabric_features(observation["rgb"], observation["depth"], table_depth, 5)
    alpha, mu, _ = policy.weights.mixture(features)
    raw_pick = mu[np.arange(2), alpha.argmax(axis=1), :2]  # the network's own output
    regions = features.reshape(2, 6, 3)
    seen = regions[..., 2] > -0.5
    # People (and the demonstrator) pick a marked corner: the learned pick lies within
    # 0.15 (10 px of 128) of one of the visible corner regions.
    for env in range(2):
        corners = regions[env, :5][seen[env, :5], :2]
        assert np.min(np.linalg.norm(corners - raw_pick[env], axis=1)) < 0.15
    assert policy.motion == ("straight" if name == "bc-straight" else "demonstrated")
    actions = policy.act(observation, np.arange(2))
    # Deterministic: the same observation gives the same action.
    policy.reset(np.arange(2), np.arange(2))
    np.testing.assert_array_equal(policy.act(observation, np.arange(2)), actions)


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
