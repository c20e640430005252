"""``clothlab demo --stage pipeline``: one run of seed 003's towel pipeline, crumpled to
folded twice, filmed from the front of the work cell with the state's name on every frame
(``pipeline.gif``); the trial's log goes to ``metrics.json``."""

from __future__ import annotations

from pathlib import Path

import cv2
import imageio.v3 as iio
import numpy as np

from clothlab.render import Camera, Renderer

#: The demo's towel and start, by default a trial that gets through both folds (the benchmark
#: says how often that happens: ``clothlab bench towel-pipeline``).
DEMO_TOWEL = "guest-towel-30x50"
DEMO_START_SEED = 0
DEMO_START = 1
#: Gripper marks: the tactile gripper red, the other blue.
MARK_COLORS = ((230, 40, 40), (40, 90, 230))


def front_view(width: int = 320, height: int = 240) -> Camera:
    """A camera 2.6 m in front of the table, 1 m up, looking at a point 0.7 m above its centre:
    the table and a towel held up at :data:`clothlab.pipeline.towel_scene.HANG_HEIGHT`."""
    eye, target = np.array([0.0, -2.6, 1.0]), np.array([0.0, 0.0, 0.7])
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.column_stack([right, down, forward])
    return Camera.pinhole(width, height, 1.0 * width, tuple(eye), tuple(rotation.ravel()))


def run_pipeline_segment(
    out: Path,
    fps: int,
    towel_name: str = DEMO_TOWEL,
    start_seed: int = DEMO_START_SEED,
    start: int = DEMO_START,
) -> dict:
    """Runs one trial and writes ``pipeline.gif`` (every third 60 Hz frame); returns the
    trial's log."""
    from clothlab.cloth.towels import towel
    from clothlab.perception.keypoints import KeypointDetector
    from clothlab.pipeline.towel_trial import crumpled_starts, run_trial

    item = towel(towel_name)
    positions = crumpled_starts(item, start + 1, start_seed)[start]
    camera = front_view()
    frames: list[np.ndarray] = []
    state = {"stage": "crumpled", "count": 0, "renderer": None}

    def caption(image: np.ndarray) -> np.ndarray:
        image = np.ascontiguousarray(image)
        cv2.rectangle(image, (0, 0), (image.shape[1], 18), (255, 255, 255), -1)
        cv2.putText(image, state["stage"], (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
        return image

    def record(cell) -> None:
        state["count"] += 1
        if state["count"] % 3:
            return
        if state["renderer"] is None:
            state["renderer"] = Renderer(camera, cell.sim.mesh)
        image = state["renderer"].render(cell.sim.positions).rgb[0].copy()
        pixels, depth = camera.project(cell.sim.gripper_positions[0])
        for (u, v), z, color in zip(pixels, depth, MARK_COLORS, strict=True):
            u, v = int(round(u)), int(round(v))
            if z > 0 and 3 <= u < image.shape[1] - 3 and 3 <= v < image.shape[0] - 3:
                image[v - 3 : v + 4, u - 3 : u + 4] = color
        frames.append(caption(image))

    def announce(stage: str) -> None:
        state["stage"] = stage.replace("_", " ")

    trial, cell = run_trial(
        item, positions, KeypointDetector.load(), on_stage=announce, on_frame=record
    )
    state["stage"] = "folded twice" if trial.success else f"stopped: {trial.failure}"
    record(cell)
    if frames:
        frames[-1] = caption(frames[-1])
        frames += [frames[-1]] * fps
    out.mkdir(parents=True, exist_ok=True)
    iio.imwrite(out / "pipeline.gif", np.stack(frames), duration=1000 / fps, loop=0)
    return {"towel": towel_name, "start_seed": start_seed, "start": start, **trial.to_json()}


def pipeline_lines(trial: dict, out: Path) -> str:
    """What ``clothlab demo --stage pipeline`` prints."""
    coverage = " -> ".join(
        f"{value:.2f}" for value in trial["coverage"].values() if value is not None
    )
    outcome = "folded twice" if trial["success"] else f"stopped at {trial['states'][-1]}"
    return "\n".join(
        [
            f"the towel pipeline on {trial['towel']}: {outcome} ({trial['failure'] or 'ok'}); "
            f"coverage {coverage}",
            *(f"  wrote {out / name}" for name in ("pipeline.gif", "metrics.json")),
        ]
    )
