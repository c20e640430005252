"""clothlab/PickTextile-v0: the belt carries the cloth, the pinch, success detection, the reward
terms' formulas, divergence, the pads on a pile, settings."""

import numpy as np
import pytest

from clothlab.policies.pick import ScriptedPick
from clothlab.tasks.pick_config import FINGERTIP_OFFSET, LIFT_OFFSET
from clothlab.tasks.pick_scene import BELT_TOP
from clothlab.tasks.pick_textile import PickTextileTask, cloth_frames
from clothlab.tasks.pick_textile_config import PickTextileConfig

HOLD = np.array([0.0, 0.0, 0.0, 0.0, 1.0])  # stay, jaw open
FAST = {"threads": 1, "num_starts": 4}


def _task(num_envs=2, **kwargs):
    task = PickTextileTask(PickTextileConfig(**{**FAST, **kwargs}), num_envs)
    task.reset(np.arange(num_envs), np.arange(num_envs) + 11)
    return task


@pytest.mark.parametrize("speed", [0.05, 0.12])
def test_belt_carries_the_cloth_at_the_set_speed_within_2_percent(speed):
    task = _task(belt_speed=speed)
    for _ in range(10):
        task.step(np.tile(HOLD, (2, 1)))
    start = task.centroid.copy()
    steps = 50
    for _ in range(steps):
        task.step(np.tile(HOLD, (2, 1)))
    velocity = (task.centroid - start)[:, 0] / (steps * task.config.policy_dt)
    np.testing.assert_allclose(velocity, speed, rtol=0.02)
    assert np.all(np.abs(task.centroid - start)[:, 1] < 0.003)


def test_scripted_pick_lifts_the_cloth_clear_and_success_is_detected_then():
    task = _task(num_envs=4)
    script = ScriptedPick.for_config(task.config)
    script.reset(4)
    context = task.policy_context()
    active = np.ones(4, bool)
    seen_success = np.zeros(4, bool)
    for _ in range(task.config.max_episode_steps):
        out = task.step(script(task.observation(), context.state()), active=active)
        info = out.info
        clear = info["clearance"] >= task.config.clearance
        held = info["held_particles"] > 0
        # success exactly when the held cloth's lowest particle is clear of the belt
        np.testing.assert_array_equal(info["success"][active], (clear & held)[active])
        seen_success |= info["success"]
        assert np.all(info["reward/success"][info["success"]] == task.config.success_bonus)
        assert np.all(info["time_to_lift"][info["success"]] > 0)
        active &= ~out.done
        if not active.any():
            break
    assert seen_success.all() and not task.diverged.any()


def test_a_jaw_closed_above_the_cloth_holds_nothing_until_it_opens_again():
    task = _task()
    close = np.array([0.0, 0.0, 0.0, 0.0, -1.0])
    for _ in range(15):
        out = task.step(np.tile(close, (2, 1)))  # closes at the home pose, far above
    assert task.closed.all()
    assert np.all(out.info["held_particles"] == 0)
    assert np.all(out.info["reward/lift_off"] == 0) and not out.info["success"].any()
    for _ in range(15):
        task.step(np.tile(HOLD, (2, 1)))
    assert not task.closed.any()


def test_reward_terms_follow_their_formulas():
    task = _task()
    config = task.config
    rng = np.random.default_rng(3)
    for _ in range(5):
        actions = rng.uniform(-1, 1, (2, config.action_dim))
        out = task.step(actions)
        dist = np.linalg.norm(task.tips - task.centroid[:, None], axis=2).mean(axis=1)
        np.testing.assert_allclose(out.info["fingertip_distance"], dist)
        np.testing.assert_allclose(
            out.info["reward/fingertips"], config.fingertips_reward / (dist + FINGERTIP_OFFSET)
        )
        np.testing.assert_allclose(
            out.info["reward/action"], -config.action_penalty * np.linalg.norm(actions, axis=1)
        )
        lift = task.centroid[:, 2] - task.start_height
        held = out.info["held_particles"] > 0
        paid = held & (lift > config.lift_off_height)
        remaining = np.maximum(config.target_height - lift, 0.0)
        expected = np.where(paid, config.lift_off_reward / (remaining + LIFT_OFFSET), 0.0)
        np.testing.assert_allclose(out.info["reward/lift_off"], expected)
        np.testing.assert_allclose(out.info["clearance"], task.lowest - BELT_TOP)
        terms = sum(
            out.info[f"reward/{k}"] for k in ("action", "fingertips", "lift_off", "success")
        )
        np.testing.assert_allclose(out.reward, terms)


def test_fingers_pressed_into_the_pile_with_the_jaw_open_do_not_trap_the_cloth():
    task = _task(num_envs=3)
    script = ScriptedPick.for_config(task.config)
    script.reset(3)
    context = task.policy_context()
    for _ in range(120):  # descend onto the pile, then keep the jaw open on the belt
        action = script(task.observation(), context.state())
        action[:, 2] = np.minimum(action[:, 2], -1.0 * (task.tcp[:, 2] > BELT_TOP + 0.015))
        action[:, -1] = 1.0
        task.step(action)
    assert np.all(task.tcp[:, 2] < BELT_TOP + 0.02)  # the pads are down on the belt
    assert not task.diverged.any()
    assert task.lowest.min() > BELT_TOP - 1e-3


def test_a_diverged_cloth_is_flagged_and_its_observation_kept():
    task = _task()
    task.step(np.tile(HOLD, (2, 1)))
    before = task.observation()
    task.sim._v[1, 0] = 1e6  # noqa: SLF001 (a blow-up the solver cannot produce on demand)
    out = task.step(np.tile(HOLD, (2, 1)))
    assert out.info["diverged"][1] and out.terminated[1]
    assert not out.info["diverged"][0] and not out.terminated[0]
    after = task.observation()
    assert np.all(np.isfinite(after))
    np.testing.assert_array_equal(after[1], before[1])


def test_cloth_frames_give_the_centroid_and_the_box_along_the_principal_axes():
    rng = np.random.default_rng(0)
    local = rng.uniform([-0.2, -0.05, 0.0], [0.2, 0.05, 0.01], (1, 400, 3))
    angle = 0.4
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    x = local @ rotation.T + [0.1, -0.2, 0.3]
    centroid, frame, centre, half = cloth_frames(x)
    np.testing.assert_allclose(centroid[0], x[0].mean(axis=0))
    long_axis = frame[0, :, 0]
    assert abs(abs(long_axis @ rotation[:, 0]) - 1.0) < 1e-3
    np.testing.assert_allclose(half[0], [0.2, 0.05, 0.005], atol=0.01)
    np.testing.assert_allclose(centre[0], [0.1, -0.2, 0.305], atol=0.01)


def test_settings_are_checked():
    with pytest.raises(ValueError, match="objects"):
        PickTextileConfig(objects="lemon")
    with pytest.raises(ValueError, match="split"):
        PickTextileConfig(split="test")
    with pytest.raises(ValueError, match="size_range"):
        PickTextileConfig(size_range=(1.2, 0.8))
    with pytest.raises(ValueError, match="clearance"):
        PickTextileConfig(clearance=0.0)
    with pytest.raises(ValueError, match="gripper"):
        PickTextileConfig(gripper="hand")


def test_render_shows_the_cloth():
    task = _task(num_envs=1)
    image = task.render()
    assert image.shape == (1, 224, 224, 3) and image.dtype == np.uint8
    # the cloth's colour (the renderer's red) appears in the picture
    red = (image[0, ..., 0] > 150) & (image[0, ..., 1] < 100)
    assert red.sum() > 50
