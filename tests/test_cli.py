"""The command line and the demo."""

from __future__ import annotations

import json

import pytest

from clothlab.cli import main


def test_demo_unfolds_the_pentagon_and_writes_its_report(tmp_path):
    out = tmp_path / "demo"
    main(["demo", "--out", str(out), "--no-progress"])  # the shipped BC policy
    names = ("demo.gif", "steps.png", "coverage.png", "report.html", "metrics.json", "fling.gif")
    for name in names:
        assert (out / name).is_file(), name
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["final_coverage"] > summary["initial_coverage"] + 0.2
    fling = summary["fling"]  # Fling-v1: two UR5 arms let go in the air
    assert 0.45 <= fling["cloth_length"] <= 0.7 and fling["coverage"] > 0.5
    assert fling["release_height"] >= 0.28
    assert "data:image/gif;base64," in (out / "report.html").read_text()


def test_envs_lists_the_registry(capsys):
    main(["envs"])
    assert "clothlab/Flatten" in capsys.readouterr().out


def test_help_explains_the_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert all(word in text for word in ("demo", "envs", "bench", "starts", "record", "train"))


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


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["bench", "flatten", "--episodes", "0"], "--episodes"),
        (["bench", "flatten", "--seed", "-1"], "--seed"),
        (["bench", "flatten", "--policy", "telepathy"], "--policy"),
        (["bench", "fling", "--episodes", "0"], "--episodes"),
        (["demo", "--fps", "0"], "--fps"),
        (["demo", "--policy", "telepathy"], "--policy"),
        (["record", "--episodes", "0"], "--episodes"),
        (["starts", "--count", "0"], "--count"),
        (["train", "fling", "--total-episodes", "0"], "--total-episodes"),
        (["train", "fling", "--seed", "-2"], "--seed"),
        (["bench", "unfold-air", "--trials", "0"], "--trials"),
        (["bench", "unfold-air", "--policy", "telepathy"], "--policy"),
        (["record", "unfold-air", "--states", "0"], "--states"),
        (["train", "grasp-net", "--dof", "4"], "--dof"),
        (["demo", "--stage", "fold-in-space"], "--stage"),
        (["bench", "pick", "--gripper", "claw"], "--gripper"),
        (["bench", "pick", "--env", "textile", "--gripper", "hand"], "--gripper"),
        (["bench", "pick", "--gripper", "hand", "--obs", "rgb", "--policy", "visual"], "--obs"),
        (["bench", "pick", "--episodes", "0"], "--episodes"),
        (["bench", "pick", "--objects", "ycb"], "--objects"),
        (["bench", "pick", "--weights", "missing.npz"], "--weights"),
        (["bench", "pick", "--env", "textile", "--objects", "lemon"], "--objects"),
        (["bench", "pick", "--obs", "rgb", "--policy", "ppo"], "--policy"),
        (["bench", "pick", "--policy", "visual"], "--obs"),
        (["bench", "pick", "--no-hold"], "--no-hold needs --policy visual"),
        (["bench", "pick", "--env", "textile", "--obs", "rgb", "--policy", "visual"], "--obs"),
        (["train", "pick", "--env", "river"], "--env"),
        (["train", "pick-visual", "--epochs", "0"], "--epochs"),
        (["train", "pick", "--overrides", "gravity", "1"], "--overrides"),
        (["sweep", "pick", "--trials", "0"], "--trials"),
        (["record", "keypoints", "--states", "0"], "--states"),
        (["record", "keypoints", "--kinds", "folded-twice"], "--kinds"),
        (["train", "keypoints", "--input-size", "100"], "--input-size"),
        (["bench", "keypoints", "--detector", "telepathy"], "--detector"),
        (["bench", "keypoints", "--detector", "random", "--weights", "x.npz"], "--detector"),
        (["bench", "keypoints", "--first-seed", "2000000"], "--first-seed"),
        (["bench", "towel-pipeline", "--trials", "0"], "--trials"),
        (["bench", "towel-pipeline", "--seed", "-1"], "--seed"),
        (["bench", "towel-pipeline", "--weights", "missing.npz"], "--weights"),
        (["bench", "towel-pipeline", "--edge-detector", "oracle"], "--edge-detector"),
        (["bench", "towel-pipeline", "--hang-height", "0.3"], "--hang-height"),
        (["bench", "towel-pipeline", "--hang-height", "nan"], "--hang-height"),
    ],
)
def test_bad_arguments_end_in_one_line_naming_the_flag(capsys, argv, flag):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("clothlab: error: ") and flag in err[0]


def test_an_unwritable_json_path_is_refused_before_any_episode(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "fling", "--json", str(tmp_path / "file" / "out.json")])
    assert exit_info.value.code == 2
    assert "--json" in capsys.readouterr().err
