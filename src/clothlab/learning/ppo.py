"""Proximal policy optimization for batched continuous-action environments, in one file.

In the spirit of CleanRL's ``ppo_continuous_action.py``: a Gaussian policy with a
state-independent log standard deviation, a separate value network, generalized advantage
estimation, the clipped surrogate objective (seed ``000_d62a6d0bedc103ee.txt``, "RL & PPO"),
running observation normalization, optional imitation initialization of the policy mean,
TensorBoard-style scalar logging, checkpoints that resume the same run bit for bit.

The environment is a Gymnasium ``VectorEnv`` with ``autoreset_mode`` DISABLED: PPO resets the
finished environments itself (``options={"reset_mask": done}``), which suits one-decision
episodes such as a fling, where every step ends every episode.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.distributions import Normal

from clothlab.learning.checkpoint import read_checkpoint, write_checkpoint


@dataclass(frozen=True)
class PPOConfig:
    """Hyper-parameters (CleanRL's defaults where they apply).

    Attributes:
        total_steps: Environment steps (decisions) to train for, over all environments.
        rollout_steps: Steps per environment between updates.
        learning_rate: Adam step size (annealed linearly to 0 with ``anneal_lr``).
        anneal_lr: Anneal the learning rate.
        gamma: Discount.
        gae_lambda: GAE parameter.
        minibatches: Minibatches per epoch.
        update_epochs: Passes over each batch.
        clip_coef: Surrogate clipping epsilon.
        value_coef: Weight of the value loss.
        entropy_coef: Weight of the entropy bonus.
        max_grad_norm: Gradient clipping.
        hidden: Widths of the hidden layers of both networks.
        init_log_std: Initial log standard deviation of the policy.
        normalize_observations: Running mean/std normalization of observations.
        seed: Seed of initialization, sampling and environment resets.
        reward_scale: Factor on the rewards before learning (returns of order 1-10 suit the
            value network; logged returns stay unscaled).
        clip_value_loss: Clip the value update like the policy (CleanRL's ``clip_vloss``).
        activation: ``"tanh"`` or ``"elu"`` hidden activations.
        freeze_normalization: Keep the observation statistics as they are (e.g. those of
            the demonstrations a cloned policy was fitted on).
    """

    total_steps: int = 20_000
    rollout_steps: int = 1
    learning_rate: float = 3e-4
    anneal_lr: bool = True
    gamma: float = 0.99
    gae_lambda: float = 0.95
    minibatches: int = 4
    update_epochs: int = 10
    clip_coef: float = 0.2
    value_coef: float = 0.5
    entropy_coef: float = 0.0
    max_grad_norm: float = 0.5
    hidden: tuple[int, ...] = (64, 64)
    init_log_std: float = -0.5
    normalize_observations: bool = True
    seed: int = 0
    reward_scale: float = 1.0
    clip_value_loss: bool = True
    activation: str = "tanh"
    freeze_normalization: bool = False

    def __post_init__(self) -> None:
        if self.activation not in ("tanh", "elu"):
            raise ValueError(f"activation must be 'tanh' or 'elu', got {self.activation!r}")
        if not self.reward_scale > 0:
            raise ValueError(f"reward_scale must be positive, got {self.reward_scale}")


def _config_of(state: dict) -> PPOConfig:
    settings = json.loads(state["config"])
    settings["hidden"] = tuple(settings["hidden"])
    return PPOConfig(**settings)


def load_policy(path: Path | str) -> Callable[[np.ndarray], np.ndarray]:
    """The deterministic policy of a checkpoint: observations (B, obs_dim) -> actions
    (B, action_dim), the policy mean (not clipped)."""
    state = read_checkpoint(path)
    try:
        config = _config_of(state)
        weights = state["agent"]
        linear = sorted(k for k in weights if k.startswith("actor_mean.") and k.endswith("weight"))
        obs_dim = int(weights[linear[0]].shape[1])
        action_dim = int(weights[linear[-1]].shape[0])
        agent = Agent(obs_dim, action_dim, config)
        agent.load_state_dict(weights)
        norm = RunningNorm(obs_dim)
        norm.load(state["norm"])
    except Exception as error:
        raise ValueError(f"{path} does not hold a usable PPO policy ({error})") from error

    def act(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float64).reshape(len(obs), -1)
        if x.shape[1] != obs_dim:
            raise ValueError(f"observations must have shape (B, {obs_dim}), got {x.shape}")
        x = norm(x) if config.normalize_observations else x
        with torch.no_grad():
            return agent.mean(torch.from_numpy(np.asarray(x, dtype=np.float32))).numpy()

    return act


def plot_history(
    history: list[dict], path: Path | str, title: str, keys: list[str], xlabel: str
) -> None:
    """One small plot per logged quantity (``keys``, then every ``reward/<term>``) against
    the run's ``steps``, written as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(keys) + sorted(k for k in history[0] if k.startswith("reward/"))
    fig, axes = plt.subplots(1, len(keys), figsize=(2.6 * len(keys), 2.6))
    steps = [h["steps"] for h in history]
    for ax, key in zip(np.atleast_1d(axes), keys, strict=True):
        ax.plot(steps, [h.get(key, np.nan) for h in history])
        ax.set_title(key, fontsize=8)
        ax.set_xlabel(xlabel, fontsize=7)
        ax.tick_params(labelsize=6)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


class RunningNorm:
    """Running mean and variance of observations (parallel Welford update)."""

    def __init__(self, dim: int) -> None:
        self.mean = np.zeros(dim)
        self.var = np.ones(dim)
        self.count = 1e-4

    def update(self, batch: np.ndarray) -> None:
        mean, var, count = batch.mean(axis=0), batch.var(axis=0), len(batch)
        delta = mean - self.mean
        total = self.count + count
        self.mean = self.mean + delta * count / total
        self.var = (self.var * self.count + var * count + delta**2 * self.count * count / total) / (
            total
        )
        self.count = total

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.clip((x - self.mean) / np.sqrt(self.var + 1e-8), -10.0, 10.0)

    def state(self) -> dict:
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "count": self.count}

    def load(self, state: dict) -> None:
        self.mean, self.var = np.array(state["mean"]), np.array(state["var"])
        self.count = float(state["count"])


def _mlp(sizes: list[int], out_gain: float, activation: str = "tanh") -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        linear = nn.Linear(sizes[i], sizes[i + 1])
        last = i == len(sizes) - 2
        nn.init.orthogonal_(linear.weight, out_gain if last else np.sqrt(2))
        nn.init.zeros_(linear.bias)
        layers.append(linear)
        if not last:
            layers.append(nn.Tanh() if activation == "tanh" else nn.ELU())
    return nn.Sequential(*layers)


class Agent(nn.Module):
    """Gaussian policy (mean network, state-independent log-std) and value network."""

    def __init__(self, obs_dim: int, action_dim: int, config: PPOConfig) -> None:
        super().__init__()
        self.critic = _mlp([obs_dim, *config.hidden, 1], 1.0, config.activation)
        self.actor_mean = _mlp([obs_dim, *config.hidden, action_dim], 0.01, config.activation)
        self.mean_offset = nn.Parameter(torch.zeros(action_dim), requires_grad=False)
        self.log_std = nn.Parameter(torch.full((action_dim,), config.init_log_std))

    def mean(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor_mean(obs) + self.mean_offset

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(obs).squeeze(-1)

    def distribution(self, obs: torch.Tensor) -> Normal:
        mean = self.mean(obs)
        return Normal(mean, self.log_std.expand_as(mean).exp())


class PPO:
    """A training run: ``train()`` steps it, ``save``/``load`` checkpoint it.

    Args:
        envs: The vector environment (Box observations and actions, DISABLED autoreset).
        config: Hyper-parameters.
        initial_mean: Optional action the policy mean starts from (imitation initialization,
            e.g. the DMP parameters of a demonstrated trajectory), shape (action_dim,).
    """

    def __init__(self, envs, config: PPOConfig, initial_mean: np.ndarray | None = None) -> None:
        self.envs, self.config = envs, config
        self.num_envs = envs.num_envs
        self.obs_dim = int(np.prod(envs.single_observation_space.shape))
        self.action_dim = int(np.prod(envs.single_action_space.shape))
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.agent = Agent(self.obs_dim, self.action_dim, config)
        if initial_mean is not None:
            self.agent.mean_offset.data = torch.as_tensor(initial_mean, dtype=torch.float32)
        self.optimizer = torch.optim.Adam(
            self.agent.parameters(), lr=config.learning_rate, eps=1e-5
        )
        self.norm = RunningNorm(self.obs_dim)
        self.generator = torch.Generator().manual_seed(config.seed)
        self.steps = 0
        self.updates = 0
        self.history: list[dict] = []
        self.finished = {"episodes": 0, "successes": 0}
        self._obs = None
        self._episode = 0
        self._env_seeds = np.zeros(self.num_envs, dtype=np.int64)  # seed of each env's episode

    # -------------------------------------------------------------------- environment
    def _seeds(self, count: int) -> list[int]:
        seeds = [self.config.seed * 1_000_003 + self._episode + i for i in range(count)]
        self._episode += count
        return seeds

    def _reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        if mask is None:
            seeds = self._seeds(self.num_envs)
            obs, _ = self.envs.reset(seed=seeds)
            self._env_seeds[:] = seeds
        else:
            seeds = self._seeds(int(mask.sum()))
            obs, _ = self.envs.reset(seed=seeds, options={"reset_mask": mask})
            self._env_seeds[mask] = seeds
        return np.asarray(obs, dtype=np.float64).reshape(self.num_envs, -1)

    # -------------------------------------------------------------------- training
    def train(
        self, on_update: Callable[[dict], None] | None = None, stop_after: int | None = None
    ) -> list[dict]:
        """Trains until ``config.total_steps`` (or until ``stop_after`` updates in all, to
        checkpoint and resume later); returns the per-update log."""
        config = self.config
        steps_per_update = self.num_envs * config.rollout_steps
        num_updates = max(1, config.total_steps // steps_per_update)
        if self._obs is None:
            self._obs = self._reset()
        last = num_updates if stop_after is None else min(num_updates, stop_after)
        while self.updates < last:
            stats = self._update(num_updates)
            self.history.append(stats)
            if on_update is not None:
                on_update(stats)
        return self.history

    def _update(self, num_updates: int) -> dict:
        config, agent = self.config, self.agent
        t, n = config.rollout_steps, self.num_envs
        if config.anneal_lr:
            fraction = 1.0 - self.updates / num_updates
            self.optimizer.param_groups[0]["lr"] = fraction * config.learning_rate
        obs_buf = np.zeros((t, n, self.obs_dim), np.float32)
        act_buf = np.zeros((t, n, self.action_dim), np.float32)
        logp_buf = np.zeros((t, n), np.float32)
        rew_buf = np.zeros((t, n), np.float32)
        done_buf = np.zeros((t, n), np.float32)
        val_buf = np.zeros((t, n), np.float32)
        raw_buf = np.zeros((t, n), np.float32)
        episodes = successes = 0
        infos: list[dict] = []
        for step in range(t):
            if config.normalize_observations and not config.freeze_normalization:
                self.norm.update(self._obs)
            obs = self._normalized(self._obs)
            with torch.no_grad():
                dist = agent.distribution(torch.from_numpy(obs))
                noise = torch.randn(dist.mean.shape, generator=self.generator)
                action = dist.mean + dist.stddev * noise
                logp = dist.log_prob(action).sum(-1)
                value = agent.value(torch.from_numpy(obs))
            next_obs, reward, terminated, truncated, info = self.envs.step(action.numpy())
            done = np.logical_or(terminated, truncated)
            obs_buf[step], act_buf[step] = obs, action.numpy()
            logp_buf[step], val_buf[step] = logp.numpy(), value.numpy()
            infos.append(info)
            next_obs = np.asarray(next_obs, dtype=np.float64).reshape(n, -1)
            raw_buf[step] = reward
            learn_reward = np.asarray(reward, dtype=np.float64) * config.reward_scale
            cut = np.asarray(truncated, bool) & ~np.asarray(terminated, bool)
            if cut.any():  # a time limit is not the end of the task: bootstrap its value
                with torch.no_grad():
                    final = agent.value(torch.from_numpy(self._normalized(next_obs[cut])))
                learn_reward[cut] += config.gamma * final.numpy()
            rew_buf[step], done_buf[step] = learn_reward, done
            if done.any() and "success" in info:
                self.finished["episodes"] += int(done.sum())
                self.finished["successes"] += int(np.asarray(info["success"])[done].sum())
                episodes += int(done.sum())
                successes += int(np.asarray(info["success"])[done].sum())
            if done.any():
                fresh = self._reset(done)
                next_obs = np.where(done[:, None], fresh, next_obs)
            self._obs = next_obs
            self.steps += n
        with torch.no_grad():
            next_value = agent.value(torch.from_numpy(self._normalized(self._obs))).numpy()
        advantages = np.zeros_like(rew_buf)
        last = np.zeros(n, np.float32)
        for step in reversed(range(t)):
            following = next_value if step == t - 1 else val_buf[step + 1]
            alive = 1.0 - done_buf[step]
            delta = rew_buf[step] + config.gamma * following * alive - val_buf[step]
            last = delta + config.gamma * config.gae_lambda * alive * last
            advantages[step] = last
        returns = advantages + val_buf
        b_obs = torch.from_numpy(obs_buf.reshape(-1, self.obs_dim))
        b_act = torch.from_numpy(act_buf.reshape(-1, self.action_dim))
        b_logp, b_adv = torch.from_numpy(logp_buf.ravel()), torch.from_numpy(advantages.ravel())
        b_ret, b_val = torch.from_numpy(returns.ravel()), torch.from_numpy(val_buf.ravel())
        batch = len(b_obs)
        minibatch = max(1, batch // config.minibatches)
        clip_fractions = []
        for _ in range(config.update_epochs):
            order = torch.randperm(batch, generator=self.generator)
            for start in range(0, batch, minibatch):
                idx = order[start : start + minibatch]
                dist = agent.distribution(b_obs[idx])
                logp = dist.log_prob(b_act[idx]).sum(-1)
                ratio = (logp - b_logp[idx]).exp()
                adv = b_adv[idx]
                if len(idx) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                policy_loss = torch.max(
                    -adv * ratio, -adv * ratio.clamp(1 - config.clip_coef, 1 + config.clip_coef)
                ).mean()
                value = agent.value(b_obs[idx])
                clipped = b_val[idx] + (value - b_val[idx]).clamp(
                    -config.clip_coef, config.clip_coef
                )
                if config.clip_value_loss:
                    value_loss = (
                        0.5
                        * torch.max((value - b_ret[idx]) ** 2, (clipped - b_ret[idx]) ** 2).mean()
                    )
                else:
                    value_loss = 0.5 * ((value - b_ret[idx]) ** 2).mean()
                entropy = dist.entropy().sum(-1).mean()
                loss = policy_loss + config.value_coef * value_loss - config.entropy_coef * entropy
                self.optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), config.max_grad_norm)
                self.optimizer.step()
                clip_fractions.append(((ratio - 1).abs() > config.clip_coef).float().mean().item())
        self.updates += 1
        stats = {
            "update": self.updates,
            "steps": self.steps,
            "return": float(raw_buf.sum() / max(done_buf.sum(), 1.0)),
            "reward_mean": float(raw_buf.mean()),
            "value_loss": float(value_loss.item()),
            "policy_loss": float(policy_loss.item()),
            "clip_fraction": float(np.mean(clip_fractions)),
            "std": float(agent.log_std.exp().mean().item()),
        }
        if episodes:
            stats["episodes"] = episodes
            stats["success_rate"] = successes / episodes
        for key in infos[-1] if infos else ():
            if key.startswith("reward/") or key == "coverage":
                values = np.concatenate([np.ravel(i[key]) for i in infos if key in i])
                stats[key] = float(np.mean(values))
        return stats

    def _normalized(self, obs: np.ndarray) -> np.ndarray:
        x = self.norm(obs) if self.config.normalize_observations else obs
        return np.asarray(x, dtype=np.float32)

    # -------------------------------------------------------------------- inference
    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Actions for observations, shape (B, obs_dim) -> (B, action_dim)."""
        x = torch.from_numpy(self._normalized(np.asarray(obs).reshape(len(obs), -1)))
        with torch.no_grad():
            dist = self.agent.distribution(x)
            return (dist.mean if deterministic else dist.sample()).numpy()

    def export_policy(self, path: Path | str, meta: dict | None = None) -> None:
        """Writes the deterministic policy (observation normalization, mean network, offset)
        as ``.npz`` arrays for torch-free inference (``clothlab.policies.fling``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        linears = [m for m in self.agent.actor_mean if isinstance(m, nn.Linear)]
        arrays = {
            f"layer{i}_{kind}": getattr(layer, kind).detach().numpy().astype(np.float64)
            for i, layer in enumerate(linears)
            for kind in ("weight", "bias")
        }
        arrays["mean_offset"] = self.agent.mean_offset.detach().numpy().astype(np.float64)
        arrays["obs_mean"], arrays["obs_var"] = self.norm.mean, self.norm.var
        info = {"format": "clothlab-ppo-policy-1", "config": asdict(self.config), **(meta or {})}
        arrays["meta"] = np.array(json.dumps(info))
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, **arrays)
        tmp.replace(path)

    # -------------------------------------------------------------------- checkpoints
    def save(self, path: Path | str) -> None:
        """Everything needed to resume: networks, optimizer, normalization, random states
        (:func:`write_checkpoint`: content-hashed, loadable with ``weights_only=True``)."""
        state = {
            "agent": self.agent.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "norm": self.norm.state(),
            "generator": self.generator.get_state(),
            "torch_rng": torch.get_rng_state(),
            "steps": self.steps,
            "updates": self.updates,
            "episode": self._episode,
            "env_seeds": self._env_seeds.tolist(),
            "history": self.history,
            "config": json.dumps(asdict(self.config)),
        }
        write_checkpoint(path, state)

    @classmethod
    def policy_from_checkpoint(cls, envs, path: Path | str) -> PPO:
        """A PPO whose networks and observation normalization come from a checkpoint, for
        acting (``act``); the checkpoint's own settings are used."""
        state = read_checkpoint(path)
        try:
            ppo = cls(envs, _config_of(state))
            ppo.agent.load_state_dict(state["agent"])
            ppo.norm.load(state["norm"])
        except Exception as error:
            raise ValueError(f"{path} is not a valid PPO checkpoint ({error})") from error
        return ppo

    def load(self, path: Path | str) -> None:
        """Restores a checkpoint written by :meth:`save` (same config and environment).

        The environments restart their current episodes from the seeds they began with, so a
        run of one-decision episodes (a fling) continues exactly as if never interrupted;
        longer episodes restart from their beginning."""
        state = read_checkpoint(path)
        try:
            self.agent.load_state_dict(state["agent"])
            self.optimizer.load_state_dict(state["optimizer"])
        except Exception as error:
            raise ValueError(f"{path} is not a valid PPO checkpoint ({error})") from error
        if json.loads(state["config"]) != json.loads(json.dumps(asdict(self.config))):
            raise ValueError(f"{path} was written with other PPO settings")
        self.norm.load(state["norm"])
        self.generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        self.steps, self.updates = state["steps"], state["updates"]
        self._episode = state["episode"]
        self._env_seeds = np.array(state["env_seeds"], dtype=np.int64)
        self.history = state["history"]
        if self.updates:
            obs, _ = self.envs.reset(seed=self._env_seeds.tolist())
            self._obs = np.asarray(obs, dtype=np.float64).reshape(self.num_envs, -1)
