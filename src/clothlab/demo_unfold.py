"""``clothlab demo --stage unfold-air``: one unfolding-in-the-air trial (seed 000), filmed by the
front camera: crumpled drop, highest-point grasp, lift, lowest-point grasp, handover, swing-out,
the grasp-point network's grasp and the stretch (``unfold_air.gif``)."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

from clothlab.policies import make_policy
from clothlab.render import Renderer
from clothlab.tasks import unfold_air_config as C

#: Gripper marks in the video: right (the network's grasp) red, left (the holding one) blue.
MARK_COLORS = ((230, 40, 40), (40, 90, 230))


def _marked(image: np.ndarray, camera, grippers: np.ndarray) -> np.ndarray:
    image = image.copy()
    pixels, depth = camera.project(grippers)
    for (u, v), z, color in zip(pixels, depth, MARK_COLORS, strict=True):
        if z <= 0:
            continue
        u, v = int(round(u)), int(round(v))
        v0, v1 = max(v - 3, 0), min(v + 4, image.shape[0])
        u0, u1 = max(u - 3, 0), min(u + 4, image.shape[1])
        if v1 > v0 and u1 > u0:
            image[v0:v1, u0:u1] = color
    return image


def run_unfold_air_segment(
    out: Path, seed: int, fps: int, policy_name: str = "net", item: int = 0
) -> dict:
    """One trial of ``clothlab/UnfoldAir-v0`` on item ``item`` (``ITEMS`` index) with a
    registered grasp selector -> ``unfold_air.gif`` (front camera, every third frame)."""
    from clothlab.tasks.unfold_air import FAILURES, UnfoldAirTask

    garment = C.ITEMS[item].garment
    local = [i for i, it in enumerate(C.ITEMS) if it.garment == garment].index(item)
    task = UnfoldAirTask(C.UnfoldAirConfig(garment=garment), 1)
    camera = C.front_camera(6)
    renderers: dict[int, Renderer] = {}
    frames: list[np.ndarray] = []
    count = {"frame": 0}

    def record() -> None:
        count["frame"] += 1
        if count["frame"] % 3 == 0:
            look = task.appearances[0]
            renderer = renderers.setdefault(id(look), Renderer(camera, task.mesh, look))
            image = renderer.render(task.sim.positions, scales=task.sim.scales).rgb[0]
            frames.append(_marked(image, camera, task.sim.gripper_positions[0]))

    task.reset_on_frame = record
    episode_seed = 8 * (1000 + seed) + local  # beyond the default benchmark's seeds
    task.reset(np.array([0]), np.array([episode_seed]))
    policy = make_policy(task, policy_name)
    policy.reset(np.array([0]), np.array([episode_seed]))
    action = policy.act(task.observation(), np.array([0]))
    result = task.step(action, on_frame=record)
    frames += [frames[-1]] * fps
    video = np.stack(frames).repeat(2, axis=1).repeat(2, axis=2)
    out.mkdir(parents=True, exist_ok=True)
    iio.imwrite(out / "unfold_air.gif", video, duration=1000 / fps, loop=0)
    info = result.info
    return {
        "item": C.ITEMS[int(info["item"][0])].name,
        "seed": int(episode_seed),
        "policy": policy_name,
        "coverage": float(info["coverage"][0]),
        "grasp_success": bool(info["grasp_success"][0]),
        "failure": FAILURES[int(info["failure"][0])],
        "tension_stop": bool(info["tension_stop"][0]),
        "gripper_distance": float(info["distance"][0]),
    }
