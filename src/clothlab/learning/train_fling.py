"""``clothlab train fling``: PPO over the 55 DMP parameters of ``clothlab/Fling-v0`` or
(``--version 1``) ``clothlab/Fling-v1``.

The training regimes of seed ``000_d62a6d0bedc103ee.txt``:

- ``full``: probing phase and cloth sizes drawn from 0.45-0.7 m;
- ``static-start``: no probing (all observations zero), sizes drawn as in ``full``;
- ``single-length``: probing, but every cloth 0.7 x 0.7 m.

By default the policy mean starts at the demonstrated fling (``tasks.fling.demonstrated_action``)
that PPO then refines, as the seed's conclusions suggest; ``--no-imitation`` starts from zero.
Writes ``<out-dir>/<regime>.pt`` (checkpoint, resumable with ``--resume``), TensorBoard
scalars under ``<out-dir>/tensorboard/<regime>`` (every reward term, coverage, losses), the exported
policy ``fling_<regime>.npz``, ``<regime>_curves.png`` and ``<regime>_history.json`` (with
``--version 1`` every name gains a ``v1_`` prefix: ``fling_v1_<regime>.npz``). The shipped
policies (``src/clothlab/assets/fling_<regime>.npz`` and ``fling_v1_<regime>.npz``) are
``clothlab train fling [--version 1] --regime R --total-episodes 3200 --num-envs 32`` (the
defaults), copied there.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clothlab.checks import CommandConfig, require_flag
from clothlab.policies.base import Policy
from clothlab.tasks.fling import REGIMES


@dataclass
class TrainFling(CommandConfig):
    """Train a fling policy with PPO (seed 000)."""

    regime: str = "full"
    """full, static-start or single-length."""
    version: int = 0
    """0: clothlab/Fling-v0 (grippers only, place and release); 1: clothlab/Fling-v1 (two UR5
    arms, release from 0.3 m, randomized cloths; needs the [robots] extra)."""
    num_envs: int = 32
    """Flings simulated at once (one batched solver call per frame)."""
    total_episodes: int = 3200
    """Episodes (decisions) to train for."""
    seed: int = 0
    """Seed of the run (networks, sampling, cloth sizes)."""
    imitation: bool = True
    """Start the policy mean at the demonstrated fling."""
    out_dir: Path = Path("runs/fling")
    """Where the checkpoint, curves and history go."""
    resume: bool = False
    """Continue the run saved in out_dir."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        names = sorted(REGIMES)
        require_flag("regime", self.regime in names, f"must be one of {names}", self.regime)
        require_flag("num-envs", self.num_envs >= 1, "must be >= 1", self.num_envs)
        require_flag(
            "total-episodes", self.total_episodes >= 1, "must be >= 1", self.total_episodes
        )
        require_flag("seed", self.seed >= 0, "must be >= 0", self.seed)
        require_flag("version", self.version in (0, 1), "must be 0 or 1", self.version)

    @property
    def prefix(self) -> str:
        """File name prefix of this version's outputs."""
        return "" if self.version == 0 else f"v{self.version}_"


def make_envs(regime: str, num_envs: int, version: int = 0):
    """The vector environment of a regime (DISABLED autoreset: PPO resets finished envs)."""
    import clothlab

    if regime not in REGIMES:
        raise ValueError(f"unknown regime {regime!r}; choose from {sorted(REGIMES)}")
    return clothlab.make_vec(
        f"clothlab/Fling-v{version}", num_envs, autoreset_mode="Disabled", **REGIMES[regime]
    )


def initial_action(version: int) -> np.ndarray:
    """The demonstrated fling of a version (where the policy mean starts)."""
    if version == 1:
        from clothlab.tasks.fling_v1 import demonstrated_action_v1

        return demonstrated_action_v1()
    from clothlab.tasks.fling_action import demonstrated_action

    return demonstrated_action()


def train_fling(args: TrainFling) -> dict:
    """Trains (or resumes) one regime; returns a summary of the last updates."""
    from clothlab.learning.ppo import PPO, PPOConfig
    from clothlab.progress import progress_bar

    envs = make_envs(args.regime, args.num_envs, args.version)
    config = PPOConfig(
        total_steps=args.total_episodes,
        rollout_steps=1,
        learning_rate=3e-4,
        minibatches=2,
        update_epochs=8,
        hidden=(64, 64),
        init_log_std=-2.0,
        seed=args.seed,
    )
    ppo = PPO(envs, config, initial_mean=initial_action(args.version) if args.imitation else None)
    name = f"{args.prefix}{args.regime}"
    checkpoint = args.out_dir / f"{name}.pt"
    if args.resume:
        ppo.load(checkpoint)
    updates = max(1, config.total_steps // args.num_envs)
    start = time.perf_counter()
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(log_dir=str(args.out_dir / "tensorboard" / name))

    def log(stats: dict) -> None:
        for key, value in stats.items():
            if key not in ("update", "steps"):
                writer.add_scalar(key, value, stats["steps"])
        advance(1)

    with progress_bar(
        args.progress, f"PPO fling v{args.version} ({args.regime})", updates
    ) as advance:
        advance(ppo.updates)
        ppo.train(on_update=log)
    writer.close()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    ppo.save(checkpoint)
    meta = {"regime": args.regime, "env": f"clothlab/Fling-v{args.version}"}
    ppo.export_policy(args.out_dir / f"fling_{name}.npz", meta)
    (args.out_dir / f"{name}_history.json").write_text(json.dumps(ppo.history, indent=1))
    plot_curves(ppo.history, args.out_dir / f"{name}_curves.png", f"v{args.version} {args.regime}")
    tail = ppo.history[-max(1, len(ppo.history) // 10) :]
    return {
        "regime": args.regime,
        "version": args.version,
        "episodes": ppo.steps,
        "return": float(np.mean([h["return"] for h in tail])),
        "coverage": float(np.mean([h.get("coverage", np.nan) for h in tail])),
        "checkpoint": str(checkpoint),
        "seconds": time.perf_counter() - start,
    }


def plot_curves(history: list[dict], path: Path, title: str) -> None:
    """Return, every reward term and coverage per update."""
    from clothlab.learning.ppo import plot_history

    plot_history(history, path, f"PPO fling: {title}", ["return", "coverage"], "episodes")


class CheckpointPolicy(Policy):
    """The deterministic policy of a ``clothlab train fling`` checkpoint (torch).

    Args:
        weights: The checkpoint (``runs/fling/<regime>.pt``).
        probing: Whether the policy was trained with probing (static-start: ``False``).
    """

    name = "checkpoint"

    def __init__(self, context, num_envs: int, weights: Path | str | None = None) -> None:
        super().__init__(context, num_envs)
        if weights is None:
            raise ValueError("the checkpoint policy needs weights=<path of a .pt checkpoint>")
        try:
            from clothlab.learning.ppo import load_policy
        except ImportError as error:  # torch is in the [learn] extra
            raise ImportError(
                f"evaluating a PPO checkpoint needs torch ({error}); install the learning "
                "extra with `pip install -e '.[learn]'`"
            ) from error
        self.act_batch = load_policy(weights)

    def act(self, observation, env_ids):
        return np.clip(self.act_batch(np.asarray(observation)[np.asarray(env_ids)]), -1.0, 1.0)
