"""The flattening benchmark: batched runs reproduce sequential runs; baselines are ordered."""

from __future__ import annotations

import json

import pytest

from clothlab.bench.flatten import FlattenBench, run_flatten_bench
from clothlab.cli import main
from clothlab.tasks.flatten import FlattenConfig

SMALL = FlattenConfig(
    cloth="square-0.35", start_pool=4, image_size=64, max_actions=6, fast_actions=True
)


def test_batched_episodes_equal_sequential_episodes():
    args = FlattenBench(policy="kp", episodes=4, progress=False)
    sequential = run_flatten_bench(args, SMALL)
    batched = run_flatten_bench(
        FlattenBench(policy="kp", episodes=4, num_envs=3, progress=False), SMALL
    )
    assert sequential["episodes"] == batched["episodes"]
    coverage = [e["coverage"] for e in sequential["episodes"]]
    assert sequential["coverage_mean"] == pytest.approx(sum(coverage) / 4)
    assert [e["seed"] for e in sequential["episodes"]] == [0, 1, 2, 3]
    assert sequential["success_rate"] == sum(c >= 0.95 for c in coverage) / 4


@pytest.mark.parametrize("policy", ["bc", "bc-straight"])
def test_an_episode_does_not_depend_on_its_batch_with_either_carry_motion(policy):
    """The learned policy with the demonstrated (task-weighted DMP) carry and with the
    straight one: the same per-episode results alone and in batches of 2 and 3."""
    kwargs = dict(policy=policy, cloth="pentagon-0.35", episodes=3, max_actions=3, progress=False)
    alone = run_flatten_bench(FlattenBench(**kwargs, num_envs=1))
    for num_envs in (2, 3):
        batched = run_flatten_bench(FlattenBench(**kwargs, num_envs=num_envs))
        assert batched["episodes"] == alone["episodes"], num_envs


def test_oracle_beats_random():
    oracle = run_flatten_bench(
        FlattenBench(policy="oracle", episodes=3, num_envs=3, progress=False), SMALL
    )
    random = run_flatten_bench(
        FlattenBench(policy="random", episodes=3, num_envs=3, progress=False), SMALL
    )
    assert oracle["coverage_mean"] > random["coverage_mean"] + 0.1
    assert oracle["coverage_mean"] > 0.75  # six short actions on a small towel


def test_unknown_policy_and_bad_flags_are_refused_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="--policy must be one of"):
        FlattenBench(policy="telepathy")
    with pytest.raises(ValueError, match="--episodes must be >= 1"):
        FlattenBench(episodes=0)
    with pytest.raises(ValueError, match="--seed must be >= 0"):
        FlattenBench(seed=-3)
    (tmp_path / "a-file").write_text("")
    with pytest.raises(ValueError, match="--json .* cannot be written"):
        FlattenBench(json=str(tmp_path / "a-file" / "results.json"))
    with pytest.raises(ValueError, match="--json .* is a directory"):
        FlattenBench(json=str(tmp_path))


def test_a_far_seed_generates_only_the_starts_it_uses(tmp_path, monkeypatch):
    monkeypatch.setenv("CLOTHLAB_CACHE", str(tmp_path))
    far = run_flatten_bench(
        FlattenBench(policy="kp", episodes=2, seed=7771, num_envs=2, progress=False), SMALL
    )
    sidecar = json.loads(next(tmp_path.glob("starts-*.json")).read_text())
    assert sidecar["indices"] == [7771, 7772]
    assert [e["seed"] for e in far["episodes"]] == [7771, 7772]


def test_bench_dispatch_table_covers_every_task_with_policies():
    from clothlab.bench import load_suites
    from clothlab.policies import POLICIES

    suites = load_suites()
    assert {task for suite in suites.values() for task in suite.tasks} == set(POLICIES)
    for suite in suites.values():
        assert callable(suite.run) and callable(suite.table)


def test_bench_cli_writes_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    main(
        [
            "bench",
            "flatten",
            "--policy",
            "random",
            "--episodes",
            "1",
            "--cloth",
            "square-0.35",
            "--max-actions",
            "1",
            "--json",
            str(out),
            "--no-progress",
        ]
    )
    results = json.loads(out.read_text())
    assert results["episodes"][0]["actions"] == 1


def test_a_material_preset_replaces_the_cloths_own_and_names_its_own_start_set():
    from clothlab.cloth import MATERIALS
    from clothlab.tasks.flatten import FlattenTask

    towel = FlattenTask(FlattenConfig(cloth="pentagon-0.35"), 1)
    shirt = FlattenTask(FlattenConfig(cloth="pentagon-0.35", material="cotton-shirt"), 1)
    assert shirt.cloth_spec().material == MATERIALS["cotton-shirt"]
    assert towel.cloth_spec().material != shirt.cloth_spec().material
    assert towel.start_cache().path != shirt.start_cache().path
    with pytest.raises(ValueError, match="unknown material 'silk'"):
        FlattenConfig(material="silk")


def test_the_motion_policies_run_in_the_bench_and_do_not_depend_on_their_batch():
    """motion-net (the shipped network, numpy) and motion-fixed on FlattenMotion-v0: the same
    per-episode results alone and batched, with 95 % intervals around the means."""
    for policy in ("motion-net", "motion-fixed"):
        kwargs = dict(policy=policy, episodes=2, progress=False)
        alone = run_flatten_bench(FlattenBench(**kwargs), SMALL)
        batched = run_flatten_bench(FlattenBench(**kwargs, num_envs=2), SMALL)
        assert alone["episodes"] == batched["episodes"], policy
        low, high = alone["coverage_ci95"]
        assert low <= alone["coverage_mean"] <= high


def test_weights_are_only_taken_by_learned_policies(tmp_path):
    with pytest.raises(ValueError, match="--weights .*only for the learned policies"):
        FlattenBench(policy="kp", weights=str(tmp_path))
    with pytest.raises(ValueError, match="--weights .*no such file"):
        FlattenBench(policy="motion-net", weights=str(tmp_path / "missing.npz"))
