"""The behaviour-cloning policies: shipped weights, bad weight files, the train command."""

import json

import numpy as np
import pytest

from clothlab.policies import make_policy
from clothlab.tasks.flatten import FlattenConfig, FlattenTask


@pytest.fixture(scope="module")
def pentagon_task():
    task = FlattenTask(
        FlattenConfig(cloth="pentagon-0.35", markers=True, start_pool=2, fast_actions=True), 2
    )
    task.reset(np.arange(2), np.arange(2))
    return task


@pytest.mark.parametrize("name", ["bc", "bc-single", "bc-straight"])
def test_shipped_policies_pick_on_the_cloth(pentagon_task, name):
    policy = make_policy(name, pentagon_task.policy_context())
    policy.reset(np.arange(2), np.arange(2))
    observation = pentagon_task.observation()
    actions = policy.act(observation, np.arange(2))
    assert actions.shape == (2, 4) and np.all(np.abs(actions) <= 1.0)
    size = pentagon_task.config.image_size
    for env, action in enumerate(actions):
        u, v = np.rint((action[:2] + 1) * 0.5 * (size - 1)).astype(int)
        assert observation["mask"][env][v, u]
    assert policy.motion == ("straight" if name == "bc-straight" else "demonstrated")
    # Deterministic: the same observation gives the same action.
    policy.reset(np.arange(2), np.arange(2))
    np.testing.assert_array_equal(policy.act(observation, np.arange(2)), actions)


def test_bad_weight_files_name_the_problem(pentagon_task, tmp_path):
    context = pentagon_task.policy_context()
    with pytest.raises(FileNotFoundError, match="clothlab train bc"):
        make_policy("bc", context, weights=tmp_path / "none.npz")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ValueError, match="not a valid clothlab MDN weight file"):
        make_policy("bc", context, weights=corrupt)
    square = FlattenTask(FlattenConfig(cloth="square-0.35", start_pool=1), 1)
    with pytest.raises((ValueError, FileNotFoundError), match="clothlab train bc"):
        make_policy("bc", square.policy_context())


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
