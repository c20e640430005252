"""The command line and the demo."""

from __future__ import annotations

import json

import pytest

from clothlab.cli import main


def test_demo_writes_its_outputs_and_folds_the_towel(tmp_path):
    out = tmp_path / "demo"
    main(["demo", "--out", str(out), "--resolution", "64", "--no-progress"])
    for name in (
        "demo.gif",
        "final_rgb.png",
        "final_mask.png",
        "final_depth_mm.png",
        "final_layers.png",
        "metrics.json",
    ):
        assert (out / name).is_file(), name
    stages = json.loads((out / "metrics.json").read_text())["stages"]
    coverage = [stage["coverage"] for stage in stages]
    assert coverage[0] > 0.95
    assert abs(coverage[1] - 0.5) < 0.06
    assert abs(coverage[2] - 0.25) < 0.06


def test_help_explains_the_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "demo" in text and "starts" in text


def test_demo_refuses_non_rectangles(tmp_path):
    with pytest.raises(ValueError, match="rectangles"):
        main(["demo", "--cloth", "pentagon-0.35", "--out", str(tmp_path), "--no-progress"])


def test_starts_command_prints_coverage(tmp_path, capsys):
    main(
        [
            "starts",
            "--kind",
            "flat",
            "--cloth",
            "square-0.35",
            "--count",
            "2",
            "--cache",
            str(tmp_path),
        ]
    )
    assert "coverage 1.0" in capsys.readouterr().out
