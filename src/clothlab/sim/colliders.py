"""Rigid colliders the cloth rests on or drapes over: spheres, capsules and boxes.

Colliders are kinematic: their pose is set per frame (:meth:`ClothSim.set_collider_poses`) and
the cloth feels friction relative to their motion. Fingers, table edges and obstacles are all
built from these three shapes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clothlab.checks import require_positive

SPHERE, CAPSULE, BOX = 0, 1, 2


def _check_vector(name: str, value, length: int) -> None:
    if len(value) != length or not all(math.isfinite(float(c)) for c in value):
        raise ValueError(f"{name} must be {length} finite numbers, got {value!r}")


@dataclass(frozen=True)
class Sphere:
    """A sphere of ``radius`` [m] centred at ``position`` [m]."""

    radius: float
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: float = 0.5

    def __post_init__(self) -> None:
        require_positive("radius", self.radius)
        _check_vector("position", self.position, 3)


@dataclass(frozen=True)
class Capsule:
    """A capsule along its local x axis: ``half_length`` [m] of segment, ``radius`` [m]."""

    radius: float
    half_length: float
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    friction: float = 0.5

    def __post_init__(self) -> None:
        require_positive("radius", self.radius)
        require_positive("half_length", self.half_length)
        _check_vector("position", self.position, 3)
        _check_rotation(self.rotation)


@dataclass(frozen=True)
class Box:
    """An oriented box with ``half_extents`` [m] along its local axes."""

    half_extents: tuple[float, float, float]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    friction: float = 0.5

    def __post_init__(self) -> None:
        _check_vector("half_extents", self.half_extents, 3)
        if min(self.half_extents) <= 0:
            raise ValueError(f"half_extents must be positive, got {self.half_extents}")
        _check_vector("position", self.position, 3)
        _check_rotation(self.rotation)


Collider = Sphere | Capsule | Box


def _check_rotation(rotation) -> None:
    _check_vector("rotation", rotation, 9)
    matrix = np.asarray(rotation, dtype=float).reshape(3, 3)
    if not np.allclose(matrix @ matrix.T, np.eye(3), atol=1e-6) or np.linalg.det(matrix) < 0:
        raise ValueError("rotation must be a proper rotation matrix given row by row (9 numbers)")


def pack_colliders(colliders: tuple[Collider, ...]):
    """Arrays the kernels read.

    Returns:
        ``(types, shapes, positions, rotations, frictions)`` with shapes (K,), (K, 3), (K, 3),
        (K, 3, 3) and (K,).
    """
    count = len(colliders)
    types = np.zeros(count, dtype=np.int32)
    shapes = np.zeros((count, 3))
    positions = np.zeros((count, 3))
    rotations = np.tile(np.eye(3), (count, 1, 1))
    frictions = np.zeros(count)
    for k, collider in enumerate(colliders):
        positions[k] = collider.position
        frictions[k] = collider.friction
        if isinstance(collider, Sphere):
            types[k], shapes[k, 0] = SPHERE, collider.radius
        elif isinstance(collider, Capsule):
            types[k] = CAPSULE
            shapes[k, :2] = collider.radius, collider.half_length
            rotations[k] = np.asarray(collider.rotation).reshape(3, 3)
        elif isinstance(collider, Box):
            types[k], shapes[k] = BOX, collider.half_extents
            rotations[k] = np.asarray(collider.rotation).reshape(3, 3)
        else:
            raise ValueError(f"colliders[{k}] must be a Sphere, Capsule or Box, got {collider!r}")
    return types, shapes, positions, rotations, frictions
