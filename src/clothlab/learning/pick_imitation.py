"""Imitation initialization of the picking PPO: demonstrations of the scripted grasp, cloned into
the actor (and the critic fitted to their returns) before PPO takes over.

The seed (``004_4cf5b7ae640a24f4.txt``) trains from scratch on 16,384 GPU environments for an
hour (about 10^9 steps). Two CPU cores give about 10^7 steps an hour, and PPO from scratch
did not find the grasp in that budget here (0 lifts in 0.76 M steps, see the README), so
clothlab starts PPO where the fling starts it (seed 000's conclusion: refine a demonstration):
the engineered scripted grasp (:class:`clothlab.policies.pick.ScriptedPick`), executed with
Gaussian action noise so that the clone sees and corrects off-script states (DART, Laskey
et al. 2017), labels are the script's noise-free actions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Demonstrations:
    """Observation-action pairs of the scripted grasp.

    Attributes:
        observations: Shape (M, obs_dim).
        actions: The script's actions (labels), shape (M, action_dim), in [-1, 1].
        returns: Discounted, scaled returns of the executed (noisy) episodes from each step,
            shape (M,).
        success_rate: Success of the noisy executions.
        episodes: Number of episodes.
    """

    observations: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    success_rate: float
    episodes: int


def collect_demonstrations(
    task,
    episodes: int,
    noise: float,
    seed: int,
    gamma: float = 0.99,
    reward_scale: float = 0.01,
) -> Demonstrations:
    """Runs the scripted grasp with action noise on a picking task.

    Args:
        task: A :class:`clothlab.tasks.pick.PickTask` (its ``num_envs`` run at once).
        episodes: Episodes to record.
        noise: Standard deviation of the Gaussian noise added to the executed actions.
        seed: Episode ``i`` has seed ``seed * 1_000_000 + i``; the noise comes from ``seed``.
        gamma: Discount of the returns.
        reward_scale: Factor on the rewards (as PPO's ``reward_scale``).
    """
    from clothlab.policies.pick import ScriptedPick

    config, n = task.config, task.num_envs
    script = ScriptedPick.for_config(config)
    rng = np.random.default_rng(seed)
    seeds = [seed * 1_000_000 + i for i in range(episodes)]
    next_episode = min(n, episodes)
    slots = np.arange(next_episode)
    task.reset(slots, np.array(seeds[:next_episode]))
    script.reset(n)
    active = np.zeros(n, bool)
    active[slots] = True
    buffers: list[list] = [[] for _ in range(n)]
    observations, actions, returns = [], [], []
    successes = finished = 0
    while active.any():
        obs = task.observation()
        state = task.object_state()
        ids = np.nonzero(active)[0]
        clean = np.zeros((n, config.action_dim))
        for env in ids:
            clean[env] = script.act_one(int(env), obs[env], state)
        executed = np.clip(clean + noise * rng.standard_normal(clean.shape), -1.0, 1.0)
        out = task.step(executed, active=active)
        for env in ids:
            buffers[env].append((obs[env], clean[env], out.reward[env] * reward_scale))
        done = np.nonzero(active & out.done)[0]
        for env in done:
            ret = 0.0
            episode_returns = []
            for _, _, r in reversed(buffers[env]):
                ret = r + gamma * ret
                episode_returns.append(ret)
            observations += [b[0] for b in buffers[env]]
            actions += [b[1] for b in buffers[env]]
            returns += episode_returns[::-1]
            successes += int(out.terminated[env] and not out.info["diverged"][env])
            finished += 1
            buffers[env] = []
            active[env] = False
        if len(done):
            fresh = done[: max(0, episodes - next_episode)]
            if len(fresh):
                task.reset(fresh, np.array(seeds[next_episode : next_episode + len(fresh)]))
                script.reset(n, fresh)
                active[fresh] = True
                next_episode += len(fresh)
    return Demonstrations(
        np.asarray(observations, np.float64),
        np.asarray(actions, np.float64),
        np.asarray(returns, np.float64),
        successes / max(finished, 1),
        finished,
    )


def clone_into(ppo, demos: Demonstrations, epochs: int = 30, learning_rate: float = 1e-3) -> dict:
    """Fits the PPO actor's mean to the demonstrated actions and its critic to their returns;
    sets the observation normalization to the demonstrations' statistics.

    Returns:
        ``{"actor_mse": ..., "critic_mse": ..., "seconds": ...}`` of the last epoch.
    """
    import torch

    start = time.perf_counter()
    obs = demos.observations
    ppo.norm.mean, ppo.norm.var = obs.mean(axis=0), obs.var(axis=0)
    ppo.norm.count = float(len(obs))
    x = torch.from_numpy(ppo._normalized(obs))
    y = torch.from_numpy(demos.actions.astype(np.float32))
    g = torch.from_numpy(demos.returns.astype(np.float32))
    agent = ppo.agent
    parameters = list(agent.actor_mean.parameters()) + list(agent.critic.parameters())
    optimizer = torch.optim.Adam(parameters, lr=learning_rate)
    generator = torch.Generator().manual_seed(ppo.config.seed)
    batch = 512
    actor_loss = critic_loss = torch.tensor(0.0)
    for _ in range(epochs):
        order = torch.randperm(len(x), generator=generator)
        for begin in range(0, len(x), batch):
            idx = order[begin : begin + batch]
            actor_loss = ((agent.mean(x[idx]) - y[idx]) ** 2).mean()
            critic_loss = ((agent.value(x[idx]) - g[idx]) ** 2).mean()
            optimizer.zero_grad()
            (actor_loss + critic_loss).backward()
            optimizer.step()
    return {
        "actor_mse": float(actor_loss.item()),
        "critic_mse": float(critic_loss.item()),
        "seconds": time.perf_counter() - start,
    }
