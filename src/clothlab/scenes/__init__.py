"""Initial-state generators and cached start sets."""

from clothlab.scenes.generators import START_KINDS, StartConfig, generate_batch
from clothlab.scenes.starts import StartSet, cache_dir, generate_starts, load_starts

__all__ = [
    "START_KINDS",
    "StartConfig",
    "StartSet",
    "cache_dir",
    "generate_batch",
    "generate_starts",
    "load_starts",
]
