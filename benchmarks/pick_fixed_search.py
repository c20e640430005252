"""The grid behind ``clothlab.policies.pick.FIXED_GRASPS``: the best blind plan (one grasp point
and jaw yaw for every episode) on the training bottles of each environment, and on the
crumpled cloths of the textile task.

    python benchmarks/pick_fixed_search.py --json benchmarks/results/pick_fixed_search.json
    python benchmarks/pick_fixed_search.py --envs textile --json ...   # update one entry
    python benchmarks/pick_fixed_search.py --envs static conveyor --gripper hand --json ...

Entries are named by the environment (the jaw) or ``<env>-hand`` (the five-finger hand).

Each candidate runs 40 episodes (seeds 900000 + i, not the benchmark's); the grid: x from
-0.15 to 0.15 m in 5 cm steps (textile: -0.2 to 0.15 m), y 0, the bottles' centre height
(textile: the pads on the belt), yaw 0 and pi/2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from clothlab.bench import git_revision, write_json
from clothlab.policies.pick import FixedPickPolicy
from clothlab.serialization import machine
from clothlab.tasks.pick import pick_task_class
from clothlab.tasks.rollout import run_episodes

EPISODES = 40


def search(env: str, gripper: str = "jaw") -> dict:
    cls = pick_task_class(env)
    textile = env == "textile"
    task = cls(cls.Config(objects="rags" if textile else "bottles", gripper=gripper), 40)
    if textile:
        from clothlab.tasks.pick_textile import PAD_HALF_HEIGHT

        height = task.surface + PAD_HALF_HEIGHT
    else:
        height = (0.01 if env == "conveyor" else 0.0) + 0.025
    rows = []
    for x in np.arange(-0.2 if textile else -0.15, 0.151, 0.05):
        for yaw in (0.0, np.pi / 2):
            grasp = (round(float(x), 3), 0.0, round(height, 4), float(yaw))
            policy = FixedPickPolicy(task.policy_context(), task.num_envs, grasp=grasp)
            seeds = [900_000 + i for i in range(EPISODES)]
            result = run_episodes(task, policy, seeds, progress=False)
            success = float(np.mean([bool(e["success"]) for e in result.episodes]))
            rows.append({"grasp": list(grasp), "success_rate": success})
            print(env, grasp, success, flush=True)
    task.close()
    best = max(rows, key=lambda r: r["success_rate"])
    return {"grid": rows, "best": best, "git_revision": git_revision()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--envs", nargs="*", default=["static", "conveyor", "textile"])
    parser.add_argument("--gripper", default="jaw", choices=("jaw", "hand"))
    args = parser.parse_args()
    results = {}
    if args.json is not None and args.json.is_file():
        results = json.loads(args.json.read_text())  # keep the entries not searched again
    suffix = "" if args.gripper == "jaw" else f"-{args.gripper}"
    results.update({env + suffix: search(env, args.gripper) for env in args.envs})
    results.update({"episodes": EPISODES, "git_revision": git_revision(), "machine": machine()})
    write_json(results, args.json)


if __name__ == "__main__":
    main()
