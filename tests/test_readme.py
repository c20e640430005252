"""The README's results tables come from the committed benchmark results, and those reproduce."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import readme_tables  # noqa: E402

#: How far a re-run subset's mean may be from the committed per-episode results: exact on the
#: machine that measured them; across CPUs of another vector width, chaotic flattening
#: episodes move (see the README's Known limitations).
FLATTEN_TOLERANCE = 0.05
FLING_TOLERANCE = 0.02


def test_readme_tables_are_generated_from_the_committed_results():
    readme = (ROOT / "README.md").read_text()
    assert readme_tables.render(readme) == readme, "run python benchmarks/readme_tables.py"


def test_every_results_file_names_its_command_and_revision():
    listing = (ROOT / "benchmarks" / "results" / "README.md").read_text()
    for path in sorted((ROOT / "benchmarks" / "results").glob("*.json")):
        result = json.loads(path.read_text())
        assert "git_revision" in result, path.name
        stem = path.stem
        assert stem in listing or stem.rsplit("_", 1)[0] + "_<" in listing, path.name


def _committed(name: str, policy: str | None = None) -> dict:
    result = json.loads((ROOT / "benchmarks" / "results" / f"{name}.json").read_text())
    if "rows" in result:
        result = next(r for r in result["rows"] if r["policy"] == policy)
    return result


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["bc", "oracle"])
def test_a_table2_subset_reproduces(policy):
    from clothlab.bench.flatten import FlattenBench, run_flatten_bench

    committed = _committed("flatten_table2", policy)["episodes"][:6]
    rerun = run_flatten_bench(
        FlattenBench(policy=policy, cloth="pentagon-0.35", episodes=6, num_envs=6, progress=False)
    )
    before = np.mean([e["coverage"] for e in committed])
    assert rerun["coverage_mean"] == pytest.approx(before, abs=FLATTEN_TOLERANCE)
    assert [e["seed"] for e in rerun["episodes"]] == [e["seed"] for e in committed]


@pytest.mark.slow
def test_a_fling_subset_reproduces():
    from clothlab.bench.fling import FlingBench, run_fling_bench

    committed = _committed("fling_full")["episodes"][:50]
    rerun = run_fling_bench(FlingBench(policy="full", episodes=50, num_envs=25, progress=False))
    lengths = [e["length"] for e in rerun["episodes"]]
    np.testing.assert_allclose(lengths, [e["length"] for e in committed])  # same cloths
    before = np.mean([e["coverage"] for e in committed])
    assert rerun["coverage_mean"] == pytest.approx(before, abs=FLING_TOLERANCE)
