"""Task-parameter-weighted DMP generalization (seed ``002_6fc9697f4ebe333d.txt``, eqs. 10-11).

N DMPs are learned from demonstrations recorded at task parameters ``d_i`` (the seed's
pick-to-place distance). For a new task ``d*`` every DMP is rolled out from the new start to
the new goal and the rollouts are averaged with weights ``k_i = 1 / (|d* - d_i| + eps)``::

    a_g(t) = sum_i k_i a_i(t) / sum_i k_i
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from clothlab.dmp.dmp import DMP, rollout_batch


def task_weights(task: np.ndarray, demo_tasks: np.ndarray, epsilon: float = 1e-9) -> np.ndarray:
    """Normalized weights ``k_i / sum_j k_j`` of eq. (10).

    Args:
        task: New task parameters, shape (B,) or (B, P).
        demo_tasks: Task parameters of the demonstrations, shape (N,) or (N, P).
        epsilon: The small positive constant of eq. (10).

    Returns:
        Weights summing to 1 over the demonstrations, shape (B, N).
    """
    task = np.asarray(task, dtype=float)
    demo_tasks = np.asarray(demo_tasks, dtype=float)
    task = task[:, None] if task.ndim == 1 else task
    demo_tasks = demo_tasks[:, None] if demo_tasks.ndim == 1 else demo_tasks
    if not np.all(np.isfinite(task)):
        raise ValueError("task parameters must be finite")
    if not epsilon > 0:
        raise ValueError(f"epsilon must be positive, got {epsilon}")
    distance = np.linalg.norm(task[:, None, :] - demo_tasks[None, :, :], axis=-1)
    k = 1.0 / (distance + epsilon)
    return k / k.sum(axis=1, keepdims=True)


class TaskWeightedDMP:
    """A set of DMPs indexed by task parameters, generalized by eqs. (10)-(11).

    Args:
        dmps: One DMP per demonstration (same dimensions and constants).
        task_parameters: Task parameter of each demonstration, shape (N,) or (N, P).
        epsilon: The constant of eq. (10).
    """

    def __init__(
        self, dmps: Sequence[DMP], task_parameters: np.ndarray, epsilon: float = 1e-9
    ) -> None:
        if not dmps:
            raise ValueError("need at least one DMP")
        self.dmps = tuple(dmps)
        self.task_parameters = np.asarray(task_parameters, dtype=float)
        if len(self.task_parameters) != len(self.dmps):
            raise ValueError(
                f"got {len(self.dmps)} DMPs but {len(self.task_parameters)} task parameters"
            )
        config = self.dmps[0].config
        if any(d.config != config or d.weights.shape != self.dmps[0].weights.shape for d in dmps):
            raise ValueError("all DMPs must share their constants and dimensions")
        self.config = config
        self.epsilon = float(epsilon)
        self._weights = np.stack([d.weights for d in self.dmps])  # (N, D, K)
        self._amplitudes = np.stack([d.goal - d.start for d in self.dmps])  # (N, D)

    def rollout(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        task: np.ndarray,
        duration: float,
        dt: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Generalized movements for a batch of tasks.

        Args:
            start: Start positions, shape (B, num_dims).
            goal: Goal positions, shape (B, num_dims).
            task: Task parameter of each movement, shape (B,) or (B, P).
            duration: Duration [s].
            dt: Output sample period [s].

        Returns:
            Times [s], shape (T,), and positions, shape (T, B, num_dims).
        """
        start, goal = np.atleast_2d(start), np.atleast_2d(goal)
        batch, n = len(start), len(self.dmps)
        weights = task_weights(task, self.task_parameters, self.epsilon)  # (B, N)
        times, paths = rollout_batch(
            self.config,
            np.broadcast_to(self._weights[None], (batch,) + self._weights.shape).reshape(
                (batch * n,) + self._weights.shape[1:]
            ),
            np.repeat(start, n, axis=0),
            np.repeat(goal, n, axis=0),
            duration,
            dt,
            demo_amplitude=np.tile(self._amplitudes, (batch, 1)),
        )
        paths = paths.reshape(len(times), batch, n, -1)
        return times, np.einsum("tbnd,bn->tbd", paths, weights)
