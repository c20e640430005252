"""Entry points that Gymnasium calls: keyword arguments become the task's config."""

from __future__ import annotations

from clothlab.tasks.flatten import FlattenConfig, FlattenTask
from clothlab.tasks.gym_env import ClothEnv, ClothVectorEnv


def make_flatten(render_mode: str | None = None, **config) -> ClothEnv:
    """``clothlab/Flatten-v0``; keyword arguments are :class:`FlattenConfig` fields."""
    settings = FlattenConfig(**config)
    return ClothEnv(lambda n: FlattenTask(settings, n), render_mode=render_mode)


def make_flatten_vec(
    num_envs: int = 1, render_mode: str | None = None, autoreset_mode="NextStep", **config
) -> ClothVectorEnv:
    """Vector ``clothlab/Flatten-v0``: all environments in one batched simulator."""
    settings = FlattenConfig(**config)
    return ClothVectorEnv(
        lambda n: FlattenTask(settings, n),
        num_envs,
        autoreset_mode=autoreset_mode,
        render_mode=render_mode,
    )


def make_fling(render_mode: str | None = None, **config) -> ClothEnv:
    """``clothlab/Fling-v0``; keyword arguments are :class:`FlingConfig` fields."""
    from clothlab.tasks.fling import FlingConfig, FlingTask

    settings = FlingConfig(**config)
    return ClothEnv(lambda n: FlingTask(settings, n), render_mode=render_mode)


def make_fling_vec(
    num_envs: int = 1, render_mode: str | None = None, autoreset_mode="NextStep", **config
) -> ClothVectorEnv:
    """Vector ``clothlab/Fling-v0``: every fling of the batch in one solver call per frame."""
    from clothlab.tasks.fling import FlingConfig, FlingTask

    settings = FlingConfig(**config)
    return ClothVectorEnv(
        lambda n: FlingTask(settings, n),
        num_envs,
        autoreset_mode=autoreset_mode,
        render_mode=render_mode,
    )
