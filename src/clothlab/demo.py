"""``clothlab demo``: one flattening episode (wrapped pentagon, the learned policy of seed 002),
shown and measured."""

from __future__ import annotations

import base64
import html
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from clothlab.checks import CommandConfig, require_flag
from clothlab.policies import POLICIES, make_policy, policy_class
from clothlab.progress import progress_bar
from clothlab.tasks.flatten import FlattenConfig, FlattenTask


@dataclass
class DemoConfig(CommandConfig):
    """Unfold a wrapped pentagon with the shipped behaviour-cloning policy of seed 002 (MDN pick
    and place from the marked fabric's corners and edge, DMP carry motion), and write a GIF of
    the top-down view, a coverage-per-action plot and a self-contained HTML report."""

    out: Path = Path("runs/demo")
    """Output directory."""
    cloth: str = "pentagon-0.35"
    """Registered cloth (square-0.5, square-0.35, towel-0.5x0.7, pentagon-0.35, tshirt)."""
    init: str = "wrapped"
    """Start kind: wrapped, crumpled, folded or flat."""
    policy: str = "bc"
    """bc, bc-single, bc-straight (learned; pentagon-0.35 or tshirt), oracle, demonstrator, kp
    or random."""
    seed: int = 0
    """Episode seed (selects the start)."""
    fling: bool = True
    """Also fling a cloth with two UR5 arms and the shipped Fling-v1 PPO policy (fling.gif)."""
    stage: str = "flatten"
    """flatten (the flattening episode, and the fling unless --no-fling), unfold-air (one
    unfolding-in-the-air trial with the grasp-point network: unfold_air.gif, metrics.json) or
    pick (the PPO policies pick a held-out bottle, with the jaw and the five-finger hand, and a
    crumpled cloth from the moving belt: pick.gif, pick_hand.gif, pick_textile.gif) or
    pipeline (seed 003's towel pipeline, crumpled to folded twice: pipeline.gif)."""
    item: int = 0
    """--stage unfold-air: the item (0-3 towels, 4-7 T-shirts; 2, 3, 6, 7 unseen in training)."""
    fps: int = 20
    """Frame rate of the GIF; the simulation runs at 60 Hz and every third frame is kept."""
    progress: bool = True
    """Show a progress bar."""

    def validate(self) -> None:
        names = sorted(POLICIES["flatten"])
        require_flag("policy", self.policy in names, f"must be one of {names}", self.policy)
        require_flag("seed", self.seed >= 0, "must be >= 0", self.seed)
        require_flag("fps", self.fps > 0, "must be > 0", self.fps)
        stages = ("flatten", "unfold-air", "pick", "pipeline")
        require_flag("stage", self.stage in stages, f"must be one of {stages}", self.stage)
        require_flag("item", 0 <= self.item < 8, "must lie in [0, 8)", self.item)


def run_demo(config: DemoConfig) -> dict:
    """Runs the episode; returns the summary also written to ``metrics.json``."""
    if config.stage == "pick":
        from clothlab.demo_pick import run_pick_segment

        summary = {
            "pick": run_pick_segment(config.out, config.seed, config.fps),
            "pick_hand": run_pick_segment(config.out, config.seed, config.fps, gripper="hand"),
            "pick_textile": run_pick_segment(config.out, config.seed, config.fps, "textile"),
        }
        (config.out / "metrics.json").write_text(json.dumps(summary, indent=2))
        return summary
    if config.stage == "pipeline":
        from clothlab.demo_pipeline import run_pipeline_segment

        summary = {"pipeline": run_pipeline_segment(config.out, config.fps)}
        (config.out / "metrics.json").write_text(json.dumps(summary, indent=2))
        return summary
    if config.stage == "unfold-air":
        from clothlab.demo_unfold import run_unfold_air_segment

        summary = {
            "unfold_air": run_unfold_air_segment(
                config.out, config.seed, config.fps, item=config.item
            )
        }
        (config.out / "metrics.json").write_text(json.dumps(summary, indent=2))
        return summary
    flatten = FlattenConfig(
        cloth=config.cloth,
        init=config.init,
        obs_mode="rgbd+state",
        start_pool=None,
        markers=True,
        motion=policy_class("flatten", config.policy).motion,
    )
    task = FlattenTask(flatten, 1)
    task.prepare_starts([config.seed])
    policy = make_policy(task, config.policy)
    task.reset(np.array([0]), np.array([config.seed]))
    policy.reset(np.array([0]), np.array([config.seed]))
    frames = [task.observation()["rgb"][0]]
    snapshots = [frames[0]]  # the observation before the first and after every action
    steps: list[dict] = [{"action": 0, "coverage": float(task.coverage[0]), "grasped": None}]
    counter = {"frame": 0}

    def record() -> None:
        counter["frame"] += 1
        if counter["frame"] % 3 == 0:
            frames.append(task.renderer.render(task.sim.positions).rgb[0])

    with progress_bar(
        config.progress, "flattening (the first run also compiles the kernels)", flatten.max_actions
    ) as advance:
        for _ in range(flatten.max_actions):
            action = policy.act(task.observation(), np.array([0]))
            out = task.step(action, on_frame=record)
            snapshots.append(task.observation()["rgb"][0])
            steps.append(
                {
                    "action": int(out.info["actions"][0]),
                    "coverage": float(out.info["coverage"][0]),
                    "grasped": int(out.info["grasped_particles"][0]),
                }
            )
            advance(1)
            if out.done[0]:
                break
    config.out.mkdir(parents=True, exist_ok=True)
    frames += [frames[-1]] * config.fps  # hold the result for a second
    video = np.stack(frames).repeat(2, axis=1).repeat(2, axis=2)  # 2x, crisp pixels
    iio.imwrite(config.out / "demo.gif", video, duration=1000 / config.fps, loop=0)
    iio.imwrite(config.out / "final_rgb.png", task.observation()["rgb"][0])
    gap = np.full((snapshots[0].shape[0], 4, 3), 255, dtype=np.uint8)
    strip = [part for image in snapshots for part in (image, gap)][:-1]
    iio.imwrite(config.out / "steps.png", np.concatenate(strip, axis=1))
    _plot(steps, flatten.success_coverage, config.out / "coverage.png")
    summary = {
        "policy": config.policy,
        "cloth": config.cloth,
        "init": config.init,
        "initial_coverage": steps[0]["coverage"],
        "final_coverage": steps[-1]["coverage"],
        "actions": steps[-1]["action"],
        "success": steps[-1]["coverage"] >= flatten.success_coverage,
        "steps": steps,
        "config": {k: str(v) for k, v in asdict(config).items()},
    }
    if config.fling:
        summary["fling"] = run_fling_segment(config.out, config.seed, config.fps)
    (config.out / "metrics.json").write_text(json.dumps(summary, indent=2))
    (config.out / "report.html").write_text(_report(summary, config.out))
    return summary


def fling_side_camera(width: int = 320, height: int = 240):
    """An oblique view of the Fling-v1 rig from the front and the side, slightly above the
    grippers, so the release height and the landing area are both in the picture."""
    from clothlab.render import Camera

    position = np.array([2.0, -1.5, 1.05])
    target = np.array([0.15, 0.0, 0.4])
    forward = (target - position) / np.linalg.norm(target - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    focal = height / (2 * np.tan(np.radians(22)))
    return Camera(
        width=width,
        height=height,
        fx=focal,
        fy=focal,
        cx=width / 2,
        cy=height / 2,
        position=tuple(position),
        rotation=tuple(np.column_stack([right, down, forward]).ravel()),
        projection="pinhole",
    )


def run_fling_segment(out: Path, seed: int, fps: int) -> dict:
    """One Fling-v1 episode (two UR5 arms) of the shipped full-regime PPO policy on an unseen
    cloth -> fling.gif (side view, every third frame)."""
    from clothlab.robots.render import SceneRecorder
    from clothlab.tasks.fling_v1 import FlingV1Config, FlingV1Task

    task = FlingV1Task(FlingV1Config(), 1)
    policy = make_policy(task, "full")
    task.reset(np.array([0]), np.array([500_000 + seed]))
    recorder = SceneRecorder(task.scene, cameras=(fling_side_camera(),), every=3)
    recorder()
    release = {"height": None}
    held = task.sim.gripper_positions.copy()

    def record() -> None:
        recorder()
        if release["height"] is None and not np.any(task.sim.grasped_counts[0]):
            release["height"] = float(held[0, :, 2].min())
        held[:] = task.scene.tcp_positions()

    result = task.step(policy.act(task.observation(), np.array([0])), on_frame=record)
    recorder.frames += [recorder.frames[-1]] * fps
    recorder.save_gif(out / "fling.gif")
    return {
        "cloth_length": float(task.lengths[0]),
        "release_height": release["height"],
        "coverage": float(result.info["coverage"][0]),
        "reward": float(result.reward[0]),
        **{k: float(v[0]) for k, v in result.info.items() if k.startswith("reward/")},
    }


def _plot(steps: list[dict], threshold: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(5, 3.2), dpi=100)
    axes.plot([s["action"] for s in steps], [s["coverage"] for s in steps], "o-", color="C3")
    axes.axhline(threshold, color="0.5", linestyle="--", label=f"success ({threshold:.0%})")
    axes.set_xlabel("action")
    axes.set_ylabel("coverage")
    axes.set_ylim(0, 1.05)
    axes.set_title("coverage after each pick-and-place")
    axes.legend(loc="lower right")
    axes.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def _report(summary: dict, folder: Path) -> str:
    def embed(name: str, mime: str) -> str:
        data = base64.b64encode((folder / name).read_bytes()).decode()
        return f"data:{mime};base64,{data}"

    rows = "".join(
        f"<tr><td>{s['action']}</td><td>{s['coverage']:.3f}</td>"
        f"<td>{'' if s['grasped'] is None else s['grasped']}</td></tr>"
        for s in summary["steps"]
    )
    title = html.escape(
        f"clothlab demo: {summary['policy']} flattens a {summary['init']} {summary['cloth']}"
    )
    fling = ""
    if "fling" in summary:
        f = summary["fling"]
        fling = (
            f"<h2>Fling (seed 000): PPO policy, {f['cloth_length']:.2f} m cloth</h2>"
            f"<p>coverage after the fling: <b>{f['coverage']:.3f}</b></p>"
            f'<img src="{embed("fling.gif", "image/gif")}" width="384" alt="fling video">'
        )
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;max-width:900px;margin:2em auto;color:#222}}
img{{margin:0.5em}} table{{border-collapse:collapse}} td,th{{border:1px solid #ccc;padding:2px 8px}}
</style></head><body>
<h1>{title}</h1>
<p>Coverage {summary["initial_coverage"]:.3f} &rarr; <b>{summary["final_coverage"]:.3f}</b> in
{summary["actions"]} actions ({"success" if summary["success"] else "not flat yet"}).</p>
<img src="{embed("demo.gif", "image/gif")}" width="320" alt="top-down video">
<img src="{embed("coverage.png", "image/png")}" width="420" alt="coverage per action">
<p>Before the first action and after each one:</p>
<img src="{embed("steps.png", "image/png")}" style="max-width:100%" alt="observations">
<table><tr><th>action</th><th>coverage</th><th>particles grasped</th></tr>{rows}</table>
{fling}
</body></html>
"""


def print_summary(config: DemoConfig, summary: dict) -> None:
    """Prints what the demo did and the files it wrote."""
    from rich.console import Console

    from clothlab.demo_pick import pick_lines

    console = Console()
    if "pick" in summary or "pipeline" in summary:
        from clothlab.demo_pipeline import pipeline_lines

        pick = "pick" in summary
        values = list(summary.values())
        console.print(
            pick_lines(values, config.out) if pick else pipeline_lines(values[0], config.out)
        )
        return
    if "unfold_air" in summary:
        trial = summary["unfold_air"]
        outcome = "held by both grippers" if trial["grasp_success"] else trial["failure"]
        console.print(
            f"the {trial['policy']} grasp on {trial['item']}: {outcome}, stretched to coverage "
            f"[bold]{trial['coverage']:.3f}[/bold]"
        )
        for name in ("unfold_air.gif", "metrics.json"):
            console.print(f"  wrote {config.out / name}")
        return
    console.print(
        f"{summary['policy']} flattened a {summary['init']} {summary['cloth']}: coverage "
        f"{summary['initial_coverage']:.3f} -> [bold]{summary['final_coverage']:.3f}[/bold] in "
        f"{summary['actions']} actions"
    )
    if "fling" in summary:
        console.print(
            f"the fling policy spread a {summary['fling']['cloth_length']:.2f} m cloth to coverage "
            f"[bold]{summary['fling']['coverage']:.3f}[/bold]"
        )
    names = ["demo.gif", "steps.png", "coverage.png", "report.html", "metrics.json"]
    for name in names + (["fling.gif"] if "fling" in summary else []):
        console.print(f"  wrote {config.out / name}")
