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
    for key in (
        "coverage_mean",
        "coverage_std",
        "actions_mean",
        "actions_std",
        "success_rate",
        "initial_coverage_mean",
        "episodes",
        "config",
        "git_revision",
    ):
        assert key in sequential


def test_oracle_beats_random():
    oracle = run_flatten_bench(
        FlattenBench(policy="oracle", episodes=3, num_envs=3, progress=False), SMALL
    )
    random = run_flatten_bench(
        FlattenBench(policy="random", episodes=3, num_envs=3, progress=False), SMALL
    )
    assert oracle["coverage_mean"] > random["coverage_mean"] + 0.1
    assert oracle["coverage_mean"] > 0.85


def test_unknown_policy_is_refused():
    with pytest.raises(ValueError, match="unknown policy"):
        run_flatten_bench(FlattenBench(policy="telepathy", progress=False), SMALL)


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
