"""The five-finger hand on the picking tasks (``gripper="hand"``, seed 004's multi-finger rows)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

import clothlab  # noqa: E402
from clothlab.policies.pick import ScriptedPick  # noqa: E402
from clothlab.robots.hand import ACTUATORS, CLOSED_TARGETS, FINGERS, OPEN_TARGETS  # noqa: E402
from clothlab.tasks.pick import PickConveyorTask, PickTask  # noqa: E402
from clothlab.tasks.pick_config import PickConfig, proprio_slice  # noqa: E402
from clothlab.tasks.pick_control import hand_slices, quaternion  # noqa: E402


def _hand_task(objects: str = "lemon", cls=PickTask, num_envs: int = 1) -> PickTask:
    return cls(cls.Config(objects=objects, gripper="hand", threads=1), num_envs)


def test_hand_spaces_are_five_fingertips_and_five_servos():
    task = _hand_task()
    # pose 7 + TCP 3 + quaternion 4 + 5 fingertips + 5 servo coordinates + object - TCP 3
    assert task.observation_space.shape == (7 + 3 + 4 + 15 + 5 + 3,)
    assert task.action_space.shape == (3 + 1 + len(ACTUATORS),)
    assert PickConfig(gripper="hand", orientation_dofs=3).action_dim == 11
    assert proprio_slice("hand") == slice(7, 34) and proprio_slice("jaw") == slice(7, 21)
    task.reset(np.array([0]), np.array([3]))
    obs = task.observation()[0]
    tcp, quat = hand_slices("hand")
    np.testing.assert_allclose(obs[tcp], task.tcp[0], atol=1e-6)
    np.testing.assert_allclose(obs[quat], quaternion(task.tcp_rotation[[0]])[0], atol=1e-6)
    assert task.tips.shape == (1, len(FINGERS), 3)
    # The hand starts open: every servo coordinate at its open target.
    np.testing.assert_allclose(task.grip[0], OPEN_TARGETS, atol=0.02)
    task.close()


def test_empty_hand_closes_its_fingers_towards_the_thumb_along_the_tcp_y_axis():
    task = _hand_task()
    task.reset(np.array([0]), np.array([0]))

    def across() -> np.ndarray:
        """Fingertip coordinates along the TCP's y axis relative to the TCP [m]."""
        return (task.tips[0] - task.tcp[0]) @ task.tcp_rotation[0][:, 1]

    opened = across()
    # Thumb on one side, the four fingers on the other.
    assert np.all(np.sign(opened[1:]) == -np.sign(opened[0]))
    action = np.zeros((1, 9))
    action[0, 4:] = -1.0
    action[0, 4] = 1.0  # thumb opposition neutral
    for _ in range(50):  # 1 s
        task.step(action)
    closed = across()
    # Within the distal springs' pull on the servos (the ring + little tendon pulls each by half).
    np.testing.assert_allclose(task.grip[0, 1:], CLOSED_TARGETS[1:], atol=0.15)
    gap_open, gap_closed = opened[1:] - opened[0], closed[1:] - closed[0]
    assert np.all(np.abs(gap_closed) < np.abs(gap_open) - 0.05)
    task.close()


def test_thumb_opposition_tilts_the_thumb_sideways():
    task = _hand_task()
    task.reset(np.array([0]), np.array([0]))
    start = task.tips[0, 0] - task.tcp[0]
    action = np.zeros((1, 9))
    action[0, 4:] = 1.0
    action[0, 4] = -1.0  # thumb opposition at its far end
    for _ in range(30):
        task.step(action)
    moved = task.tips[0, 0] - task.tcp[0]
    along_fingers = task.tcp_rotation[0][:, 0]
    assert abs((moved - start) @ along_fingers) > 0.02
    assert task.grip[0, 0] == pytest.approx(CLOSED_TARGETS[0], abs=0.05)
    task.close()


@pytest.mark.parametrize(
    ("cls", "objects", "seed"),
    [(PickTask, "lemon", 0), (PickTask, "bottles", 1), (PickConveyorTask, "bottles", 2)],
)
def test_scripted_hand_grasp_lifts_the_object(cls, objects, seed):
    task = _hand_task(objects, cls)
    script = ScriptedPick.for_config(task.config)
    task.reset(np.array([0]), np.array([seed]))
    script.reset(1)
    for _ in range(task.config.max_episode_steps):
        out = task.step(script(task.observation(), task.object_state()))
        if out.terminated[0] or out.truncated[0]:
            break
    assert out.info["success"][0] and not out.info["diverged"][0]
    # Held in the closed hand: the object's COM within the fingers' reach of the TCP.
    assert np.linalg.norm(task.com[0] - task.tcp[0]) < 0.08
    task.close()


def test_hand_env_passes_the_gymnasium_checker_and_is_deterministic():
    from gymnasium.utils.env_checker import check_env

    env = clothlab.make("clothlab/PickStatic-v0", gripper="hand", threads=1)
    check_env(env.unwrapped, skip_render_check=True)
    rollouts = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        rng = np.random.default_rng(0)
        trace = [obs]
        for _ in range(15):
            obs, *_ = env.step(rng.uniform(-1, 1, 9).astype(np.float32))
            trace.append(obs)
        rollouts.append(np.stack(trace))
    np.testing.assert_array_equal(rollouts[0], rollouts[1])
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5, np.float32))
    env.close()


def test_hand_is_refused_where_it_does_not_apply():
    from clothlab.tasks.pick_textile_config import PickTextileConfig

    with pytest.raises(ValueError, match="gripper"):
        PickTextileConfig(gripper="hand")
    with pytest.raises(ValueError, match="gripper"):
        PickConfig(gripper="schunk")


def test_hand_baselines_act_in_the_hand_action_space():
    from clothlab.policies import make_policy
    from clothlab.policies.pick import FIXED_GRASPS

    task = _hand_task("bottles")
    task.reset(np.array([0]), np.array([0]))
    fixed = make_policy(task, "fixed")
    np.testing.assert_array_equal(fixed.grasp, FIXED_GRASPS["static-hand"])
    for name in ("fixed", "random", "scripted", "ppo"):
        policy = make_policy(task, name)
        policy.reset(np.array([0]), np.array([0]))
        action = policy.act(task.observation(), np.array([0]))
        assert action.shape == (1, 9) and np.all(np.abs(action) <= 1.0)
    task.close()
