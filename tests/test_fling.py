"""clothlab/Fling-v0: probing observation, action decoding and limits, rewards."""

import numpy as np
import pytest

from clothlab.tasks.fling import FlingConfig, FlingTask
from clothlab.tasks.fling_action import ACTION_DIM, decode_action

FAST = dict(resolution=7, probe_seconds=1.2, place_seconds=1.0, settle_seconds=0.5)


def test_probing_observation_samples_the_predefined_swing_and_the_free_corners():
    config = FlingConfig(**FAST)
    task = FlingTask(config, 2)
    task.reset(np.arange(2), np.array([3, 4]))
    obs = task.observation()
    assert obs.shape == (2, 64)
    pose = obs[:, :16].reshape(2, 8, 2)
    times = np.arange(8) * round(config.probe_seconds / 8 / task.sim.config.frame_dt) / 60
    swing = config.probe_amplitude * np.sin(2 * np.pi * times / (config.probe_seconds / 2))
    np.testing.assert_allclose(pose[0, :, 0], swing, atol=1e-6)
    np.testing.assert_allclose(pose[:, :, 1], config.hold_height, atol=1e-6)
    corners = obs[:, 16:].reshape(2, 8, 2, 3)
    # The free corners hang about one cloth length below the held edge, one on each side.
    expected = np.repeat(config.hold_height - task.lengths[:, None], 2, axis=1)
    np.testing.assert_allclose(corners[:, 0, :, 2], expected, atol=0.05)
    assert np.all(corners[:, 0, 0, 1] < 0) and np.all(corners[:, 0, 1, 1] > 0)
    # Lengths come from the seeds, inside the range, the same every time.
    low, high = config.length_range
    assert np.all((task.lengths >= low) & (task.lengths <= high))
    again = FlingTask(config, 1)
    again.reset(np.array([0]), np.array([4]))
    assert again.lengths[0] == task.lengths[1]
    np.testing.assert_array_equal(again.observation()[0], obs[1])


def test_static_start_observes_nothing_and_single_length_fixes_the_size():
    task = FlingTask(FlingConfig(probing=False, fixed_length=0.7, **FAST), 2)
    task.reset(np.arange(2), np.array([0, 1]))
    assert np.all(task.observation() == 0)
    np.testing.assert_allclose(task.lengths, 0.7)


def test_decoding_is_the_documented_affine_map():
    action = np.zeros((3, ACTION_DIM))
    action[0, :4] = [1.0, -1.0, -1.0, -1.0]
    action[1, :4] = [-1.0, 1.0, 1.0, 1.0]
    action[0, 54], action[1, 54] = -1.0, 1.0
    action[2, 4:54] = np.linspace(-1, 1, 50)
    params = decode_action(action, np.array([[0.0, 0.85]] * 3))
    np.testing.assert_allclose(params["start"][:2], [[0.1, 0.75], [-0.1, 0.95]])
    np.testing.assert_allclose(params["goal"], [[0.0, 0.05], [0.9, 0.65], [0.45, 0.35]])
    np.testing.assert_allclose(params["duration"], [1.0, 3.0, 2.0])
    np.testing.assert_allclose(params["weights"][2].ravel(), 300.0 * np.linspace(-1, 1, 50))


def test_executed_gripper_paths_keep_the_speed_limit_and_the_workspace():
    config = FlingConfig(**FAST)
    task = FlingTask(config, 3)
    task.reset(np.arange(3), np.array([0, 1, 2]))
    action = np.random.default_rng(0).uniform(-1, 1, (3, ACTION_DIM))
    action[:, 4:54] *= 40.0  # wild weights: clipped to [-1, 1], then rate-limited
    path = []
    task.step(action, on_frame=lambda: path.append(task.frame_record()["grippers"]))
    path = np.stack(path)  # (frames, E, 2, 3)
    held = path[: int(round(config.place_seconds * 60))]
    speed = np.linalg.norm(np.diff(held, axis=0), axis=-1) * 60.0
    assert speed.max() <= config.max_speed + 1e-9
    assert speed.max() > 0.5 * config.max_speed  # the limit is reached, so it was tested
    assert held[..., 2].min() >= config.workspace_z[0] - 1e-9
    assert held[..., 0].max() <= config.workspace_x[1] + 1e-9


def test_lowering_the_edge_lays_the_cloth_on_the_table_within_the_speed_limit():
    config = FlingConfig(**FAST)
    task = FlingTask(config, 2)
    task.reset(np.arange(2), np.array([0, 1]))
    action = np.zeros((2, ACTION_DIM))
    action[:, 2] = -1.0  # goal x = 0
    action[:, 3] = -1.0  # goal z = 5 cm
    action[1, 4:54] = 50.0  # absurd weights: clipped to 1, then rate-limited
    result = task.step(action)
    out = result.info
    assert np.all(result.terminated) and not np.any(out["diverged"])
    assert np.all(out["reward/height"] > 0.9)  # the cloth lies on the table (mean height < 11 cm)
    assert np.all(out["coverage"] > 0.2)
    assert np.all(-out["reward/action"] <= config.max_speed**2 + 1e-9)
    for key in ("reward/area", "reward/corner_x", "reward/direction"):
        assert np.all(np.isfinite(out[key]))
    total = (
        out["reward/area"]
        + out["reward/height"]
        + out["reward/corner_x"]
        + out["reward/direction"]
        + 0.01 * out["reward/action"]
    )
    np.testing.assert_allclose(result.reward, total)


def test_bad_actions_raise_clear_errors():
    task = FlingTask(FlingConfig(**FAST), 1)
    task.reset(np.array([0]), np.array([0]))
    with pytest.raises(ValueError, match="55"):
        task.step(np.zeros((1, 54)))
    with pytest.raises(ValueError, match="NaN"):
        task.step(np.full((1, ACTION_DIM), np.nan))
    with pytest.raises(ValueError, match="length_range"):
        FlingConfig(length_range=(0.7, 0.4))


def test_the_demonstrated_fling_round_trips_and_spreads_the_cloth():
    from clothlab.tasks.fling_action import demonstrated_action, encode_action

    action = demonstrated_action()
    params = decode_action(action[None], np.array([[0.0, 0.85]]))
    again = encode_action(
        params["start"][0] - [0.0, 0.85],
        params["goal"][0],
        params["weights"][0],
        params["duration"][0],
    )
    np.testing.assert_allclose(again, action, atol=1e-12)
    task = FlingTask(FlingConfig(), 4)
    task.reset(np.arange(4), np.arange(100, 104))
    out = task.step(np.tile(action, (4, 1))).info
    # A fixed fling spreads most cloths (it does not adapt to their size; that is PPO's job).
    assert out["coverage"].mean() > 0.7
    assert np.all(out["reward/direction"] > 0.3)  # free corners land beyond the held edge


def test_a_diverged_fling_ends_with_the_penalty_and_a_flag_not_nan():
    config = FlingConfig(**FAST)
    task = FlingTask(config, 2)
    task.reset(np.arange(2), np.array([0, 1]))
    task.sim._status[1] = 1  # as the solver's divergence check would flag it
    out = task.step(np.zeros((2, ACTION_DIM)))
    assert out.info["diverged"].tolist() == [False, True]
    assert out.reward[1] == config.divergence_penalty and np.isfinite(out.reward).all()
