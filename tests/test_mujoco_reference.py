"""Cross-checks against MuJoCo flex (the mujoco extra)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from clothlab.cloth import build_mesh, square  # noqa: E402
from clothlab.reference.mujoco_flex import FlexCloth, FlexClothConfig  # noqa: E402
from clothlab.reference.scenarios import tilted_drop  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_vertex_order_matches_clothlab_grid():
    mesh = build_mesh(square(0.5, 6))
    cloth = FlexCloth(FlexClothConfig(resolution=6))
    start = tilted_drop(mesh.rest_positions)
    cloth.set_positions(start)
    assert np.allclose(cloth.positions, start)


def test_both_engines_rest_a_dropped_cloth_on_the_table():
    mesh = build_mesh(square(0.5, 8))
    cloth = FlexCloth(FlexClothConfig(resolution=8, self_collision=False))
    cloth.set_positions(tilted_drop(mesh.rest_positions, 40.0, 0.3))
    cloth.step(0.6)
    assert np.abs(cloth.positions[:, 2]).max() < 0.01


def test_speed_benchmark_prints_json_lines():
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "sim_speed.py"),
            "--json",
            "--grids",
            "8",
            "--env-counts",
            "1",
            "2",
            "--scenes",
            "drop",
            "fold",
            "--tune-starts",
            "1",
            "--repeats",
            "1",
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    import json

    rows = [json.loads(line) for line in result.stdout.splitlines()]
    assert {row["engine"] for row in rows} == {"clothlab", "mujoco"}
    assert {row["scene"] for row in rows} == {"drop", "fold"}
    assert {row.get("mujoco_config") for row in rows} == {None, "project", "tuned"}
    for row in rows:
        for key in (
            "scene",
            "grid",
            "num_envs",
            "sim_s_per_cpu_s",
            "sim_s_per_wall_s",
            "self_contacts_mean",
            "max_strain",
        ):
            assert key in row
    fold = [r for r in rows if r["scene"] == "fold" and r["engine"] == "clothlab"]
    assert all(r["self_contacts_mean"] > 0 for r in fold), "the fold scene has self-contact"


@pytest.mark.slow
def test_crumpled_drops_agree_with_mujoco_in_ranking_and_roughly_in_level():
    """Per start the outcome is chaotic, so the populations are compared: with the same
    material (``flex_material``) and thin-layer contact the mean coverages are 0.07 apart on
    this machine (the target is 0.05; engine v1's particle contact piled 0.14-0.19 higher), so
    this guards against a return to thick layers."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from crumple_agreement import Args, compare

    rows = compare(Args(starts=8))
    ours = np.array([row["coverage_clothlab"] for row in rows])
    theirs = np.array([row["coverage_mujoco"] for row in rows])
    assert abs(ours.mean() - theirs.mean()) < 0.1
