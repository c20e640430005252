"""The task contract: what every clothlab task implements, and the checks they share.

A *task* simulates ``num_envs`` episodes on one batched simulator. The generic Gymnasium
environments (:mod:`clothlab.tasks.gym_env`) drive any task through this contract, so a new
task is one file (its config dataclass and its task class) plus one registry entry
(:mod:`clothlab.tasks.registry`). The episode runner (:mod:`clothlab.tasks.rollout`), the
recorder and the benchmarks use nothing else.

Conventions:

- ``reset(env_ids, seeds)`` starts episodes of some environments; an episode depends only on
  its seed, never on the other environments of the batch.
- ``step(actions, active, on_frame)`` acts in the ``active`` environments (the others are not
  simulated) and returns a :class:`StepResult`. Actions are normalized to [-1, 1]; values
  outside are clipped (documented clipping), NaN, wrong shapes and non-numbers raise
  (:func:`check_actions`). ``on_frame()`` is called with no arguments after every simulated
  frame.
- Reward terms are named and logged as ``info["reward/<term>"]``; the reward is their
  weighted sum.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces

#: Seeds are integers in [0, MAX_SEED] (single and vector environments alike).
MAX_SEED = 2**31 - 1


@dataclass(frozen=True, eq=False)
class StepResult:
    """What one batched step did, per environment.

    Attributes:
        reward: Reward of the step, shape (num_envs,); 0 for inactive environments.
        terminated: Episode ended by the task (success, divergence, a one-decision episode),
            shape (num_envs,).
        truncated: Episode cut off by a time limit, shape (num_envs,).
        info: Per-environment arrays, each with leading dimension num_envs: the reward terms
            (``reward/<term>``) and task-specific measurements.
    """

    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def done(self) -> np.ndarray:
        """Terminated or truncated, shape (num_envs,)."""
        return self.terminated | self.truncated


@runtime_checkable
class Task(Protocol):
    """A batch of ``num_envs`` episodes of one task on one simulator.

    Attributes:
        name: Short name (``"flatten"``): the key of its policies and benchmark.
        Config: The frozen config dataclass whose fields are the environment's keyword
            arguments.
        config: This task's settings.
        num_envs: Number of environments.
        observation_space: Space of one environment's observation.
        action_space: ``Box`` of one environment's action, in [-1, 1].
    """

    name: ClassVar[str]
    Config: ClassVar[type]
    config: Any
    num_envs: int
    observation_space: spaces.Space
    action_space: spaces.Box

    def reset(self, env_ids: np.ndarray, seeds: np.ndarray) -> None:
        """Starts the episodes of ``env_ids`` (int array) from ``seeds`` (same length)."""

    def step(
        self,
        actions: np.ndarray,
        active: np.ndarray | None = None,
        on_frame: Callable[[], None] | None = None,
    ) -> StepResult:
        """Acts in the active environments; ``actions`` has shape (num_envs, action_dim)."""

    def observation(self, env_ids: np.ndarray | None = None) -> Any:
        """Batched observation of ``env_ids`` (default all): an array or a dict of arrays."""

    def episode_info(self) -> dict[str, np.ndarray]:
        """The info entries that a reset sets, per environment (leading dimension num_envs)."""

    def render(self) -> np.ndarray:
        """RGB images of all environments, shape (num_envs, H, W, 3), uint8."""

    def policy_context(self) -> Any:
        """What scripted policies may know besides the observation (``None`` if nothing)."""

    def frame_record(self) -> dict[str, np.ndarray]:
        """State worth recording after every simulated frame, per environment (the
        recorder stores it), e.g. ``{"gripper": (num_envs, 3)}``; ``{}`` if nothing."""


def check_actions(actions: Any, shape: tuple[int, ...], description: str = "") -> np.ndarray:
    """Validated actions as float64, clipped to [-1, 1].

    Args:
        actions: Candidate actions.
        shape: The exact shape they must have.
        description: What the numbers mean, appended to shape errors.

    Returns:
        The actions, shape ``shape``, float64, clipped to [-1, 1] (documented clipping).

    Raises:
        ValueError: For ``None``, strings, complex or other non-real dtypes, a wrong shape
            (nothing is reshaped) and NaN or infinite values.
    """
    if actions is None:
        raise ValueError(f"actions must be real numbers of shape {shape}, got None")
    array = np.asarray(actions)
    if array.dtype.kind not in "iuf":
        raise ValueError(
            f"actions must be real numbers (int or float), got dtype {array.dtype} "
            f"({type(actions).__name__})"
        )
    if array.shape != shape:
        detail = f": {description}" if description else ""
        raise ValueError(f"actions must have shape {shape}{detail}, got {array.shape}")
    array = array.astype(np.float64)
    if not np.all(np.isfinite(array)):
        raise ValueError("actions contain NaN or infinite values; expected numbers in [-1, 1]")
    return np.clip(array, -1.0, 1.0)


def check_seed(seed: Any) -> int:
    """A seed as an int in [0, MAX_SEED]; anything else raises ``ValueError``."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"seed must be an integer in [0, {MAX_SEED}], got {seed!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"seed must be an integer in [0, {MAX_SEED}], got {seed}")
    return int(seed)


def active_mask(active: np.ndarray | None, num_envs: int) -> np.ndarray:
    """``active`` as a bool array of shape (num_envs,) (all environments for ``None``)."""
    mask = np.ones(num_envs, bool) if active is None else np.asarray(active, dtype=bool)
    if mask.shape != (num_envs,):
        raise ValueError(f"active must have shape ({num_envs},), got {mask.shape}")
    return mask


def observation_row(observation: Any, env: int, copy: bool = False) -> Any:
    """Environment ``env``'s observation from a batched one (dict or array observations);
    ``copy=True`` detaches it from the batch's arrays."""
    if isinstance(observation, dict):
        return {k: np.array(v[env]) if copy else v[env] for k, v in observation.items()}
    return np.array(observation[env]) if copy else observation[env]


def info_value(value: Any) -> Any:
    """One environment's info entry as a Python scalar where it is one (arrays stay arrays)."""
    if isinstance(value, np.generic) or (isinstance(value, np.ndarray) and value.ndim == 0):
        return value.item()
    return value
