"""The batched XPBD cloth solver: the only package that touches compiled kernels."""

from clothlab.sim import _numba_cache  # noqa: F401  (numba's cache folder, before any kernel)
from clothlab.sim.colliders import Box, Capsule, Collider, Sphere
from clothlab.sim.config import SimConfig
from clothlab.sim.grippers import GripperSpec
from clothlab.sim.simulator import DIVERGENCE_REASONS, ClothSim

__all__ = [
    "DIVERGENCE_REASONS",
    "Box",
    "Capsule",
    "ClothSim",
    "Collider",
    "GripperSpec",
    "SimConfig",
    "Sphere",
]
