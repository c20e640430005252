"""The picking tasks' RGB observation and the visual policy's encoder: numpy inference equals
torch, the camera offset moves the picture, files are checked, a tiny training run works."""

import json

import numpy as np
import pytest

from clothlab.policies.pick_visual import (
    PoseEncoder,
    conv2d,
    spatial_soft_argmax,
    state_from_estimate,
)
from clothlab.tasks.pick import PickTask
from clothlab.tasks.pick_config import PROPRIO, PickConfig


def test_rgb_observation_is_the_camera_image_and_the_hand_state():
    task = PickTask(PickConfig(threads=1, obs="rgb", image_size=96), 2)
    task.reset(np.arange(2), np.arange(2))
    obs = task.observation()
    assert task.observation_space.contains({k: v[0] for k, v in obs.items()})
    assert obs["rgb"].shape == (2, 96, 96, 3) and obs["proprio"].shape == (2, 14)
    state = task.state_observation()
    np.testing.assert_array_equal(obs["proprio"], state[:, PROPRIO])
    np.testing.assert_allclose(state[:, :3], task.com, atol=1e-6)
    from clothlab.tasks.pick_render import render_pick

    np.testing.assert_array_equal(obs["rgb"][1], render_pick(task, 1, 96))


def test_a_displaced_camera_sees_a_shifted_picture():
    images = []
    for offset in ((0.0, 0.0, 0.0), (0.02, 0.0, 0.0)):
        task = PickTask(PickConfig(threads=1, obs="rgb", image_size=96, camera_offset=offset), 1)
        task.reset(np.arange(1), np.arange(1))
        images.append(task.observation()["rgb"][0].astype(float))
    assert np.abs(images[0] - images[1]).mean() > 1.0
    with pytest.raises(ValueError, match="camera_offset"):
        PickConfig(camera_offset=(0.5, 0.0, 0.0))


def test_numpy_convolution_and_keypoints_match_torch():
    torch = pytest.importorskip("torch")
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2, 3, 20, 20)).astype(np.float32)
    w = rng.normal(size=(5, 3, 4, 4)).astype(np.float32)
    b = rng.normal(size=5).astype(np.float32)
    expected = torch.nn.functional.conv2d(
        torch.from_numpy(x), torch.from_numpy(w), torch.from_numpy(b), stride=2, padding=1
    ).numpy()
    np.testing.assert_allclose(conv2d(x, w, b, 2, 1), expected, rtol=1e-4, atol=1e-4)
    peak = np.full((1, 1, 5, 7), -50.0)
    peak[0, 0, 4, 6] = 50.0  # bottom-right corner
    np.testing.assert_allclose(spatial_soft_argmax(peak), [[1.0, 1.0]], atol=1e-6)


def test_state_from_estimate_builds_the_pose_observation():
    proprio = np.arange(14, dtype=float)[None]
    state = state_from_estimate(np.array([[0.1, 0.2, 0.3]]), np.array([np.pi / 2]), proprio)
    assert state.shape == (1, 24)
    np.testing.assert_allclose(state[0, 3:7], [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    np.testing.assert_allclose(state[0, -3:], [0.1, 0.2 - 1.0, 0.3 - 2.0])


def test_encoder_files_are_checked(tmp_path):
    with pytest.raises(FileNotFoundError, match="train pick-visual"):
        PoseEncoder(tmp_path / "missing.npz")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="corrupt.npz"):
        PoseEncoder(corrupt)
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, meta=json.dumps({"format": "something-else"}))
    with pytest.raises(ValueError, match="clothlab-pick-visual-1"):
        PoseEncoder(wrong)


def test_a_tiny_training_run_writes_an_encoder_the_visual_policy_runs(tmp_path):
    pytest.importorskip("torch")
    from clothlab.learning.train_pick_visual import TrainPickVisual, train_pick_visual
    from clothlab.policies import make_policy

    args = TrainPickVisual(
        episodes=2, epochs=1, num_envs=2, image_size=96, out_dir=tmp_path, progress=False
    )
    summary = train_pick_visual(args)
    assert summary["views"] > 10 and np.isfinite(summary["validation"]["position_error_mean_mm"])
    task = PickTask(PickConfig(threads=1, obs="rgb", image_size=96), 2)
    task.reset(np.arange(2), np.arange(2))
    policy = make_policy(task, "visual", weights=summary["path"])
    actions = policy.act(task.observation(), np.arange(2))
    assert actions.shape == (2, 5) and np.all(np.abs(actions) <= 1)
    with pytest.raises(ValueError, match="obs='rgb'"):
        make_policy(PickTask(PickConfig(threads=1), 1), "visual", weights=summary["path"])
