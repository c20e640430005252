"""Kinematic pinch grippers: closing attaches the particles within reach of the fingertip."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb


@dataclass(frozen=True)
class GripperSpec:
    """A pinch gripper reduced to its fingertip.

    Attributes:
        radius: Reach of the fingertip [m]; closing grasps free particles within it.
        top_layer_only: Grasp like a top-down pinch: only the layer the fingertip touches first
            (the highest particle in reach and the particles near it *in the cloth*, not in
            space). Grasping a folded cloth from above then lifts the top layer, not the stack.
        layer_reach: In top-layer mode, particles farther than ``layer_reach * radius`` from the
            highest grasped particle in the flat rest shape belong to another layer [-].
        layers: In top-layer mode, how many layers to take from the top: the pinch takes the
            top layer, then the highest particle left in reach seeds the next layer, and so on
            (a pinch through a folded stack of N layers takes N).
    """

    radius: float = 0.015
    top_layer_only: bool = True
    layer_reach: float = 2.0
    layers: int = 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius must be positive, got {self.radius}")
        if not (math.isfinite(self.layer_reach) and self.layer_reach >= 1.0):
            raise ValueError(f"layer_reach must be >= 1, got {self.layer_reach}")
        if int(self.layers) != self.layers or self.layers < 1:
            raise ValueError(f"layers must be an integer >= 1, got {self.layers}")


@nb.njit(cache=True)
def grasp_particles(
    x, rest_uv, attached_to, attach_offset, tip, gripper, radius, layers, material_radius
):
    """Attaches the particles of one environment that gripper ``gripper`` can grasp.

    Args:
        x: Particle positions [m], shape (P, 3).
        rest_uv: Flat rest positions [m], shape (P, 2).
        attached_to: Gripper index per particle or -1, shape (P,), modified in place.
        attach_offset: Offset from the fingertip per particle [m], shape (P, 3), modified.
        tip: Fingertip position [m], shape (3,).
        gripper: Index of the gripper.
        radius: Reach [m].
        layers: How many layers to take from the top (see :class:`GripperSpec`); 0 takes
            every particle in reach.
        material_radius: Rest-shape radius of a grasped layer [m].

    Returns:
        ``(count, seed)``: the number of particles grasped (0 for an empty grasp) and the first
        particle grasped (the top one when taking layers), or -1.
    """
    radius_sq = radius * radius
    material_radius_sq = material_radius * material_radius
    first_seed = -1
    count = 0
    rounds = layers if layers > 0 else 1
    for _ in range(rounds):
        seed = -1
        seed_key = -1e300
        for i in range(x.shape[0]):
            if attached_to[i] >= 0:
                continue
            d_sq = (x[i, 0] - tip[0]) ** 2 + (x[i, 1] - tip[1]) ** 2 + (x[i, 2] - tip[2]) ** 2
            if d_sq >= radius_sq:
                continue
            key = x[i, 2] if layers > 0 else -d_sq
            if key > seed_key:
                seed, seed_key = i, key
        if seed < 0:
            break
        if first_seed < 0:
            first_seed = seed
        for i in range(x.shape[0]):
            if attached_to[i] >= 0:
                continue
            d_sq = (x[i, 0] - tip[0]) ** 2 + (x[i, 1] - tip[1]) ** 2 + (x[i, 2] - tip[2]) ** 2
            if d_sq >= radius_sq:
                continue
            if layers > 0:
                du = rest_uv[i, 0] - rest_uv[seed, 0]
                dv = rest_uv[i, 1] - rest_uv[seed, 1]
                if du * du + dv * dv > material_radius_sq:
                    continue
            attached_to[i] = gripper
            for k in range(3):
                attach_offset[i, k] = x[i, k] - tip[k]
            count += 1
    return count, first_seed
