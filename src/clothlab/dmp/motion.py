"""The unfolding motion of seed ``002_6fc9697f4ebe333d.txt``: task-weighted DMPs mapped onto a
pick and a place.

``UnfoldMotion`` holds DMPs learned in the unfolding frame (origin at the grasp, x toward the
place point, z up) and the task parameter of each (its demonstrated distance). For a batch of
grasp and release points it rolls out the task-weighted DMP (eqs. 10-11) from (0, 0, 0) to
(d*, 0, dz) and rotates it onto each pick-to-place line; ``carry`` plugs into
``clothlab.primitives.pick_and_place``.

Saved as ``.npz`` (arrays only, no pickle): ``weights`` (N, 3, K), ``starts``, ``goals``
(N, 3), ``durations`` (N,), ``task_parameters`` (N,) and ``config`` (a JSON string of the
``DMPConfig``).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clothlab.dmp.dmp import DMP, DMPConfig
from clothlab.dmp.smoothing import gmr_mean_trajectory
from clothlab.dmp.task_weighting import TaskWeightedDMP, task_weights

DEFAULT_MOTION = Path(__file__).resolve().parents[1] / "assets" / "unfold_motion.npz"


@dataclass
class TrainMotion:
    """Learn the unfolding motion from scripted human-like demonstrations (seed 002, III.E):
    five noisy demonstrations at each of 17.5, 26.25 and 35 cm, GMM/GMR-fused, one DMP each."""

    out: Path = DEFAULT_MOTION
    """Where the DMPs go (default: the shipped file)."""
    per_distance: int = 5
    """Demonstrations per distance."""
    seed: int = 0
    """Seed of the demonstrators' variation."""


def train_motion(args: TrainMotion) -> UnfoldMotion:
    """Records the action demonstrations, fuses and learns them, saves the motion."""
    from clothlab.dmp.action_demos import record_action_demos

    motion = UnfoldMotion.from_demonstrations(
        record_action_demos(per_distance=args.per_distance, seed=args.seed)
    )
    motion.save(args.out)
    return motion


class UnfoldMotion:
    """Task-weighted unfolding DMPs (or one DMP, for the seed's single-demo ablation).

    Args:
        dmps: DMPs in the unfolding frame.
        task_parameters: Demonstrated pick-to-place distance of each [m], shape (N,).
    """

    def __init__(self, dmps: list[DMP], task_parameters: np.ndarray) -> None:
        self.tp = TaskWeightedDMP(dmps, task_parameters)
        self.durations = np.array([d.duration for d in dmps])

    @classmethod
    def from_demonstrations(
        cls, demos: dict[float, list[np.ndarray]], config: DMPConfig | None = None
    ) -> UnfoldMotion:
        """GMM/GMR-fuses the demonstrations of each distance and learns one DMP from each mean
        (seed 002, III.E)."""
        dmps, distances = [], []
        for distance, trajectories in sorted(demos.items()):
            times, mean = gmr_mean_trajectory(trajectories)
            dmps.append(DMP.fit(times, mean, config))
            distances.append(distance)
        return cls(dmps, np.array(distances))

    def single(self, index: int) -> UnfoldMotion:
        """Only demonstration ``index``: the plain single-task DMP of the seed's ablation."""
        return UnfoldMotion([self.tp.dmps[index]], self.tp.task_parameters[index : index + 1])

    def carry(self, grasp: np.ndarray, release: np.ndarray, frame_dt: float) -> np.ndarray:
        """Waypoints from the grasp points to the release points [m], shape (F, E, 3).

        Each move lasts its own task-weighted duration (people take longer for longer moves);
        every move gets the same number of frames, those of the longest demonstration, and a
        shorter one waits at its release point for the rest, so that a move's timing never
        depends on the other environments of the batch.

        Args:
            grasp: Grasp points [m], shape (E, 3).
            release: Release points [m], shape (E, 3).
            frame_dt: Waypoint period (the simulator's frame) [s].
        """
        grasp, release = np.asarray(grasp, float), np.asarray(release, float)
        offset = release - grasp
        distance = np.linalg.norm(offset[:, :2], axis=1)
        heading = np.where(distance[:, None] > 1e-9, offset[:, :2], [[1.0, 0.0]])
        heading = heading / np.linalg.norm(heading, axis=1, keepdims=True)
        goal = np.column_stack([distance, np.zeros_like(distance), offset[:, 2]])
        frames = int(np.ceil(self.durations.max() / frame_dt)) + 1
        local = np.empty((frames, len(grasp), 3))
        for e in range(len(grasp)):  # each move alone: no batched BLAS call mixes the rows
            weights = task_weights(distance[e : e + 1], self.tp.task_parameters, self.tp.epsilon)
            duration = float((weights @ self.durations)[0])
            _, path = self.tp.rollout(
                np.zeros((1, 3)), goal[e : e + 1], distance[e : e + 1], duration, frame_dt
            )
            path = path[1 : frames + 1, 0]  # sample 0 is the grasp itself
            local[: len(path), e] = path
            local[len(path) :, e] = goal[e]
        x, y = local[..., 0], local[..., 1]
        world = np.empty_like(local)
        world[..., 0] = grasp[:, 0] + heading[:, 0] * x - heading[:, 1] * y
        world[..., 1] = grasp[:, 1] + heading[:, 1] * x + heading[:, 0] * y
        world[..., 2] = grasp[:, 2] + local[..., 2]
        world[-1] = release  # the DMP converges to the goal; remove the last bit of lag
        return world

    def save(self, path: Path | str) -> None:
        dmps = self.tp.dmps
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(
            path,
            weights=np.stack([d.weights for d in dmps]),
            starts=np.stack([d.start for d in dmps]),
            goals=np.stack([d.goal for d in dmps]),
            durations=self.durations,
            task_parameters=self.tp.task_parameters,
            config=json.dumps(asdict(dmps[0].config)),
        )

    @classmethod
    def load(cls, path: Path | str = DEFAULT_MOTION) -> UnfoldMotion:
        """Loads a saved motion; a missing or corrupt file raises a clear error."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"no unfolding motion at {path}; create it with `clothlab train motion`"
            )
        try:
            with np.load(path, allow_pickle=False) as data:
                config = DMPConfig(**json.loads(str(data["config"])))
                dmps = [
                    DMP(w, s, g, float(t), config)
                    for w, s, g, t in zip(
                        data["weights"],
                        data["starts"],
                        data["goals"],
                        data["durations"],
                        strict=True,
                    )
                ]
                task_parameters = np.array(data["task_parameters"])
        except Exception as error:  # zip, key, JSON and shape errors all mean "corrupt"
            raise ValueError(
                f"{path} is not a valid unfolding motion file ({error}); re-create it with "
                "`clothlab train motion`"
            ) from error
        return cls(dmps, task_parameters)
