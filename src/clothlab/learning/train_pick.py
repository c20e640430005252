"""``clothlab train pick``: per-step PPO on ``clothlab/PickStatic-v0`` / ``PickConveyor-v0`` /
``PickTextile-v0``.

Seed ``004_4cf5b7ae640a24f4.txt`` trains with Isaac Gym Envs' default PPO (rl_games: ELU
networks 256-128-64, learning rate 5e-4 (Table 2.3's fixed value), horizon 32, gamma 0.99,
GAE 0.95, clip 0.2) on thousands of GPU environments. Here: 64 MuJoCo environments stepped by
two threads, GAE over 32-step rollouts, truncated episodes bootstrapped, observation
normalization, rewards scaled by 0.01 for the value network (the success bonus is 1000).

Writes ``<out-dir>/<name>.pt`` (checkpoint), ``<name>_history.json`` (per update: success rate
of the episodes that ended, return, every reward term, losses), ``<name>_curves.png`` and the
exported policy ``pick_<name>.npz`` (numpy inference: :mod:`clothlab.policies.pick`). The
shipped ``src/clothlab/assets/pick_<name>.npz`` are the defaults of this command copied there
(``clothlab train pick --env static``, ``--env conveyor``, ``--env textile``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from clothlab.checks import CommandConfig


@dataclass
class TrainPick(CommandConfig):
    """Train a picking policy with per-step PPO (seed 004)."""

    env: str = "static"
    """static (table), conveyor (belt at 5 cm/s) or textile (a crumpled cloth on the belt)."""
    objects: str | None = None
    """Object set: lemon, shapes or bottles (default lemon); textile: rags."""
    obs: str = "pose"
    """pose (object position + quaternion) or bbox (its 8 box corners)."""
    gripper: str = "jaw"
    """jaw (the Panda's parallel jaw) or hand (the five-finger hand; static and conveyor)."""
    num_envs: int = 64
    """Environments simulated at once."""
    total_steps: int = 1_000_000
    """Environment steps (policy decisions, all environments together)."""
    max_minutes: float = 60.0
    """Stop after this much wall-clock training time (the issue's budget: 60 minutes)."""
    seed: int = 0
    """Seed of the run."""
    learning_rate: float = 1e-4
    """Adam step size (seed Table 2.3: 5e-4 from scratch; fine-tuning a clone takes 1e-4)."""
    imitation: bool = True
    """Start from a clone of the scripted grasp (see clothlab.learning.pick_imitation);
    --no-imitation trains from scratch as the seed does."""
    demo_episodes: int = 400
    """Scripted episodes cloned before PPO (with --imitation)."""
    demo_noise: float = 0.3
    """Action noise of the demonstrations (standard deviation, normalized actions)."""
    overrides: dict[str, float] = field(default_factory=dict)
    """Environment settings to change (the sweep's reward weights and heights), as name value
    pairs: --overrides target_height 0.1 success_bonus 500."""
    threads: int = 2
    """Threads stepping MuJoCo."""
    out_dir: Path = Path("runs/pick")
    """Where the checkpoint, curves and history go."""
    name: str = ""
    """Run name (default: the environment, objects and observation)."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        from clothlab.tasks.pick import pick_task_class

        if self.env not in ("static", "conveyor", "textile"):
            raise ValueError(f"--env must be static, conveyor or textile, got {self.env!r}")
        if self.objects is None:
            self.objects = "rags" if self.env == "textile" else "lemon"
        if self.num_envs < 1 or self.total_steps < self.num_envs:
            raise ValueError("--num-envs must be >= 1 and --total-steps >= --num-envs")
        if not self.max_minutes > 0:
            raise ValueError(f"--max-minutes must be positive, got {self.max_minutes}")
        if self.demo_episodes < 1 or not 0.0 <= self.demo_noise <= 1.0:
            raise ValueError("--demo-episodes must be >= 1 and --demo-noise in [0, 1]")
        if not 1e-6 <= self.learning_rate <= 1e-2:
            raise ValueError(f"--learning-rate must be in [1e-6, 1e-2], got {self.learning_rate}")
        known = set(pick_task_class(self.env).Config.__dataclass_fields__)
        unknown = sorted(set(self.overrides) - known)
        if unknown:
            raise ValueError(f"--overrides has unknown settings {unknown}; known: {sorted(known)}")
        self.env_kwargs()  # raises on bad values

    @property
    def run_name(self) -> str:
        base = f"{self.env}_{self.objects}" + ("" if self.obs == "pose" else f"_{self.obs}")
        base += "" if self.gripper == "jaw" else f"_{self.gripper}"
        return self.name or base

    def env_kwargs(self) -> dict:
        """Keyword arguments of the environment."""
        from clothlab.tasks.pick import pick_task_class

        kwargs = {
            "objects": self.objects,
            "obs": self.obs,
            "gripper": self.gripper,
            "threads": self.threads,
        }
        kwargs.update(self.overrides)
        if "max_episode_steps" in kwargs:
            kwargs["max_episode_steps"] = int(kwargs["max_episode_steps"])
        pick_task_class(self.env).Config(**kwargs)
        return kwargs


ENV_IDS = {
    "static": "clothlab/PickStatic-v0",
    "conveyor": "clothlab/PickConveyor-v0",
    "textile": "clothlab/PickTextile-v0",
}


def env_id(env: str) -> str:
    """Gymnasium id of a picking environment (``static``, ``conveyor`` or ``textile``)."""
    return ENV_IDS[env]


def ppo_config(args: TrainPick):
    """The PPO settings of a run."""
    from clothlab.learning.ppo import PPOConfig

    return PPOConfig(
        total_steps=args.total_steps,
        rollout_steps=32,
        learning_rate=args.learning_rate,
        anneal_lr=False,
        gamma=0.99,
        gae_lambda=0.95,
        minibatches=4,
        update_epochs=5,
        clip_coef=0.2,
        value_coef=1.0,
        entropy_coef=0.0,
        max_grad_norm=1.0,
        hidden=(256, 128, 64),
        init_log_std=-1.0 if args.imitation else -0.5,
        seed=args.seed,
        reward_scale=0.01,
        clip_value_loss=False,
        activation="elu",
        freeze_normalization=args.imitation,
    )


def train_pick(args: TrainPick) -> dict:
    """Trains one policy; returns a summary (training time, final success rates)."""
    import torch

    import clothlab
    from clothlab.learning.ppo import PPO
    from clothlab.progress import progress_bar

    torch.set_num_threads(max(1, args.threads))
    envs = clothlab.make_vec(
        env_id(args.env), args.num_envs, autoreset_mode="Disabled", **args.env_kwargs()
    )
    config = ppo_config(args)
    ppo = PPO(envs, config)
    start = time.perf_counter()
    imitation = {}
    if args.imitation:
        from clothlab.learning.pick_imitation import clone_into, collect_demonstrations
        from clothlab.tasks.pick import pick_task_class

        cls = pick_task_class(args.env)
        task = cls(cls.Config(**args.env_kwargs()), args.num_envs)
        demos = collect_demonstrations(
            task,
            args.demo_episodes,
            args.demo_noise,
            seed=args.seed + 1,
            gamma=config.gamma,
            reward_scale=config.reward_scale,
        )
        task.close()
        imitation = {
            "demo_episodes": demos.episodes,
            "demo_steps": len(demos.actions),
            "demo_success_rate": demos.success_rate,
            **clone_into(ppo, demos),
        }
    updates = max(1, config.total_steps // (args.num_envs * config.rollout_steps))
    deadline = start + 60.0 * args.max_minutes
    with progress_bar(args.progress, f"PPO pick ({args.run_name})", updates) as advance:
        while ppo.updates < updates and time.perf_counter() < deadline:
            ppo.train(stop_after=ppo.updates + 1)
            stats = ppo.history[-1]
            stats["seconds"] = time.perf_counter() - start
            advance(1)
    seconds = time.perf_counter() - start
    envs.close()
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    ppo.save(out / f"{args.run_name}.pt")
    from clothlab.serialization import git_revision

    meta = {
        "git_revision": git_revision(),
        "env": env_id(args.env),
        "env_kwargs": {k: v for k, v in args.env_kwargs().items() if k != "threads"},
        "training_seconds": seconds,
        "steps": ppo.steps,
        "imitation": imitation,
    }
    policy_path = out / f"pick_{args.run_name}.npz"
    ppo.export_policy(policy_path, meta)
    (out / f"{args.run_name}_history.json").write_text(json.dumps(ppo.history, indent=1))
    plot_curves(ppo.history, out / f"{args.run_name}_curves.png", args.run_name)
    tail = ppo.history[-max(1, len(ppo.history) // 20) :]
    rates = [h["success_rate"] for h in tail if "success_rate" in h]
    return {
        "name": args.run_name,
        "steps": ppo.steps,
        "updates": ppo.updates,
        "training_seconds": seconds,
        "training_success_rate": float(np.mean(rates)) if rates else float("nan"),
        "imitation": imitation,
        "policy": str(policy_path),
    }


def report(args: TrainPick) -> None:
    """``clothlab train pick``: trains and prints the summary."""
    from rich.console import Console

    summary = train_pick(args)
    Console().print(
        f"pick {summary['name']}: {summary['steps']:,} steps in "
        f"{summary['training_seconds'] / 60:.1f} min, success of the last training episodes "
        f"{summary['training_success_rate']:.1%} -> {summary['policy']}"
    )


def plot_curves(history: list[dict], path: Path, title: str) -> None:
    """Success rate of finished episodes and the reward terms against environment steps."""
    from clothlab.learning.ppo import plot_history

    keys = ["success_rate", "return"]
    plot_history(history, path, f"PPO pick: {title}", keys, "environment steps")
