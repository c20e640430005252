"""``clothlab demo --stage pick``: the shipped PPO policies pick a deformed bottle (with the
parallel jaw and with the five-finger hand) and a crumpled cloth from the belt moving at
5 cm/s (seed 004), filmed by the seed's front camera (``pick.gif``, ``pick_hand.gif``,
``pick_textile.gif``)."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

from clothlab.policies import make_policy


def run_pick_segment(
    out: Path, seed: int, fps: int, env: str = "conveyor", gripper: str = "jaw"
) -> dict:
    """One episode of the shipped picking policy -> ``pick.gif`` (``pick_hand.gif`` for the
    five-finger hand, ``pick_textile.gif`` for ``env="textile"``; every policy step, 50 Hz,
    shown at ``fps``)."""
    from clothlab.tasks.pick import pick_task_class

    cls = pick_task_class(env)
    objects = "rags" if env == "textile" else "bottles"
    task = cls(cls.Config(objects=objects, split="held-out", threads=1, gripper=gripper), 1)
    policy = make_policy(task, "ppo")
    episode_seed = 100_000 * 9000 + seed  # beyond the benchmark's seeds
    ids = np.array([0])
    task.reset(ids, np.array([episode_seed]))
    policy.reset(ids, np.array([episode_seed]))
    frames = [task.render()[0]]
    result = None
    for _ in range(task.config.max_episode_steps):
        result = task.step(policy.act(task.observation(), ids))
        frames.append(task.render()[0])
        if result.done[0]:
            break
    frames += [frames[-1]] * fps
    out.mkdir(parents=True, exist_ok=True)
    name = "pick_textile.gif" if env == "textile" else "pick.gif"
    if gripper != "jaw":
        name = f"pick_{gripper}.gif"
    iio.imwrite(out / name, np.stack(frames[::2]), duration=2000 / fps / 2, loop=0)
    info = result.info
    start = int(info["object"][0])
    return {
        "object": task.objects[start].name if env != "textile" else f"crumpled cloth {start}",
        "gif": str(out / name),
        "seed": int(episode_seed),
        "env": env,
        "gripper": gripper,
        "success": bool(info["success"][0]),
        "lift": float(info["lift"][0]),
        "seconds": float(info["time"][0]),
    }


def pick_lines(trials: list[dict], out: Path) -> str:
    """What ``clothlab demo --stage pick`` prints."""
    lines = []
    for trial in trials:
        outcome = f"lifted it {trial['lift']:.2f} m" if trial["success"] else "missed it"
        if trial["success"] and trial["env"] == "textile":
            outcome = f"lifted it clear of the belt (centroid up {trial['lift']:.2f} m)"
        by = " with the five-finger hand" if trial.get("gripper") == "hand" else ""
        lines.append(
            f"the PPO policy{by} on a held-out {trial['object']} (belt at 5 cm/s): {outcome} in "
            f"{trial['seconds']:.2f} s -> {trial['gif']}"
        )
    return "\n".join(lines + [f"  wrote {out / 'metrics.json'}"])
