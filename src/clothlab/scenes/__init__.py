"""Initial-state generators and cached start sets."""

from clothlab.scenes.generators import (
    START_KINDS,
    StartConfig,
    generate_batch,
    start_config_for,
)
from clothlab.scenes.starts import StartCache, StartSet, cache_dir, generate_starts, load_starts

__all__ = [
    "START_KINDS",
    "StartConfig",
    "start_config_for",
    "StartCache",
    "StartSet",
    "cache_dir",
    "generate_batch",
    "generate_starts",
    "load_starts",
]
