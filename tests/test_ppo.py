"""PPO on a batched contextual bandit: it learns, it is reproducible, it resumes exactly."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from gymnasium import spaces  # noqa: E402
from gymnasium.vector import AutoresetMode, VectorEnv  # noqa: E402

from clothlab.learning.ppo import PPO, PPOConfig  # noqa: E402


class Bandit(VectorEnv):
    """One-step episodes: observe a context c, act a, get -|a - 0.5 c - 0.3|^2."""

    metadata = {"autoreset_mode": AutoresetMode.DISABLED}

    def __init__(self, num_envs=16):
        self.num_envs = num_envs
        self.single_observation_space = spaces.Box(-1, 1, (2,), np.float32)
        self.single_action_space = spaces.Box(-2, 2, (2,), np.float32)
        self.observation_space = spaces.Box(-1, 1, (num_envs, 2), np.float32)
        self.action_space = spaces.Box(-2, 2, (num_envs, 2), np.float32)
        self.context = np.zeros((num_envs, 2))

    def reset(self, *, seed=None, options=None):
        mask = np.ones(self.num_envs, bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], bool)
        seeds = list(seed) if seed is not None else [None] * int(mask.sum())
        for env, s in zip(np.nonzero(mask)[0], seeds, strict=True):
            self.context[env] = np.random.default_rng(s).uniform(-1, 1, 2)
        return self.context.astype(np.float32), {}

    def step(self, actions):
        error = actions - (0.5 * self.context + 0.3)
        reward = -np.sum(error**2, axis=1)
        done = np.ones(self.num_envs, bool)
        return self.context.astype(np.float32), reward, done, np.zeros_like(done), {}


CONFIG = PPOConfig(total_steps=16 * 80, learning_rate=3e-3, hidden=(32,), update_epochs=4, seed=3)


def test_solves_a_batched_bandit():
    ppo = PPO(Bandit(), CONFIG)
    history = ppo.train()
    assert history[0]["reward_mean"] < -0.3
    # Sampled actions keep exploration noise (2 sigma^2); the mean action must be right.
    assert np.mean([h["reward_mean"] for h in history[-10:]]) > -0.15
    context = np.array([[0.5, -0.5]])
    np.testing.assert_allclose(ppo.act(context), [[0.55, 0.05]], atol=0.1)


def test_same_seed_same_curve_and_resume_continues_the_run(tmp_path):
    config = PPOConfig(total_steps=16 * 20, hidden=(16,), update_epochs=2, seed=1)
    full = PPO(Bandit(), config).train()
    again = PPO(Bandit(), config).train()
    assert full == again
    first = PPO(Bandit(), config)
    first.train(stop_after=8)
    first.save(tmp_path / "ckpt.pt")
    resumed = PPO(Bandit(), config)
    resumed.load(tmp_path / "ckpt.pt")
    assert resumed.train() == full
    with pytest.raises(ValueError, match="other PPO settings"):
        PPO(Bandit(), PPOConfig(total_steps=32, hidden=(16,), seed=2)).load(tmp_path / "ckpt.pt")
    (tmp_path / "bad.pt").write_bytes(b"garbage")
    with pytest.raises(ValueError, match=r"bad\.pt is not a clothlab PPO checkpoint"):
        PPO(Bandit(), config).load(tmp_path / "bad.pt")


def test_imitation_initialization_starts_at_the_demonstration():
    demo = np.array([0.3, 0.3])
    ppo = PPO(Bandit(), CONFIG, initial_mean=demo)
    np.testing.assert_allclose(ppo.act(np.zeros((4, 2))), np.tile(demo, (4, 1)), atol=0.05)
