"""``clothlab train grasp-net``: the grasp-point network of unfolding in the air (seed 000's
CeDiRNet-6DoF, from scratch; ``../shared/specs/grasp-point-net.md``).

Ground truth comes from ``clothlab record unfold-air``: of the edge grasps tried on a state,
the successful ones within :data:`GOOD_MARGIN` of the best coverage are the grasp points. The
network (a small encoder-decoder of 3x3 convolutions, written to match the numpy inference of
:mod:`clothlab.perception.grasp_points`) regresses, per pixel, the direction to the nearest
grasp point (cos, sin) and ``log(1 + R)`` over the whole image, the grasp's orientation only
within :data:`BOX` px of each point, and the cloth mask (BCE, cloth and background pixels
weighted half each). Losses are L1 with the spec's
weights (background 1/(2 N_bg), each point's box 1/(2 n_k K), localisation 0.1), combined
with learned uncertainty weights ``sum 1/2 (exp(-s) L + s)``. Adam with a poly schedule.

Augmentations (training only): horizontal flip (image and labels: the grasp is mirrored),
random backgrounds (non-cloth pixels replaced by random colour fields and noise; optional, an
ablation of the seed), colour jitter, depth noise (3 mm) and image shifts (camera pose noise).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from clothlab.perception.grasp_points import GraspNetSpec
from clothlab.tasks.unfold_air_config import NOMINAL_GRASP_ROTATION, matrix_euler

#: Successful grasps within this much coverage of the state's best are grasp points [-].
GOOD_MARGIN = 0.05
#: Half side of the box around a point where orientation is trained [input px]: 13 x 13 px
#: here, for the spec's 30 x 30 px at the paper's larger input images.
BOX = 6
#: Pixels this close to a point are left out of the direction loss [px] (spec: 3).
IGNORE_RADIUS = 3.0
LEVELS = 4
ASSETS = Path(__file__).resolve().parents[1] / "assets"


class EncoderDecoder(nn.Module):
    """U-Net-style encoder-decoder of 3x3 convolutions and nearest upsampling with skip
    connections (names match the numpy inference,
    :func:`clothlab.perception.grasp_points.numpy_forward`).

    Args:
        in_channels: Input channels.
        out_channels: Output channels of the 1x1 head.
        width: Channels of the first level (then 2, 4 and 4 times as many).
    """

    def __init__(self, in_channels: int, out_channels: int, width: int) -> None:
        super().__init__()
        channels = [width, 2 * width, 4 * width, 4 * width][:LEVELS]
        previous = in_channels
        for level, c in enumerate(channels):
            stride = 1 if level == 0 else 2
            setattr(self, f"enc{level}a", nn.Conv2d(previous, c, 3, stride, 1))
            setattr(self, f"enc{level}b", nn.Conv2d(c, c, 3, 1, 1))
            previous = c
        for level in reversed(range(LEVELS - 1)):
            setattr(
                self, f"dec{level}", nn.Conv2d(previous + channels[level], channels[level], 3, 1, 1)
            )
            previous = channels[level]
        self.head = nn.Conv2d(previous, out_channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = []
        for level in range(LEVELS):
            x = torch.relu(getattr(self, f"enc{level}a")(x))
            x = torch.relu(getattr(self, f"enc{level}b")(x))
            skips.append(x)
        for level in reversed(range(LEVELS - 1)):
            x = nn.functional.interpolate(x, scale_factor=2, mode="nearest")
            x = torch.relu(getattr(self, f"dec{level}")(torch.cat([x, skips[level]], dim=1)))
        return self.head(x)


class GraspNet(EncoderDecoder):
    """The grasp-point network: an :class:`EncoderDecoder` with the spec's outputs and four
    learned loss weights."""

    def __init__(self, spec: GraspNetSpec) -> None:
        super().__init__(spec.in_channels, spec.out_channels, spec.width)
        self.log_vars = nn.Parameter(torch.zeros(4))  # direction, distance, angles, mask


def canonical(rotation: np.ndarray) -> np.ndarray:
    """Of a parallel gripper's two equal poses (closing and width axes negated), the one
    nearer the front camera's axes."""
    other = rotation * np.array([-1.0, -1.0, 1.0])
    nominal = NOMINAL_GRASP_ROTATION
    return rotation if np.trace(nominal.T @ rotation) >= np.trace(nominal.T @ other) else other


def grasp_labels(state: dict) -> tuple[np.ndarray, np.ndarray]:
    """Grasp points of one recorded state: pixels (u, v), shape (K, 2), and camera-frame
    rotations, shape (K, 3, 3); K = 0 if no tried grasp held."""
    from clothlab.perception.hanging import project

    good = state["valid"] & state["success"]
    if not good.any():
        return np.zeros((0, 2)), np.zeros((0, 3, 3))
    best = state["coverage"][good].max()
    good &= state["coverage"] >= best - GOOD_MARGIN
    pixels = project(state, state["tcp"][good])
    camera = NOMINAL_GRASP_ROTATION.T @ state["rotation"][good]
    return pixels, np.array([canonical(r) for r in camera])


def angle_targets(spec: GraspNetSpec, rotations: np.ndarray) -> np.ndarray:
    """Orientation channels of grasps, shape (K, angle_channels)."""
    if spec.dof == 6:
        angles = matrix_euler(rotations)
        return np.concatenate([np.sin(angles), np.cos(angles)], axis=1)
    closing = rotations[:, :, 0]
    doubled = 2.0 * np.arctan2(closing[:, 1], closing[:, 0])
    return np.column_stack([np.sin(doubled), np.cos(doubled)])


def make_targets(
    spec: GraspNetSpec, shape: tuple[int, int], points: np.ndarray, angles: np.ndarray, mask
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel targets (C, H, W) and loss weights (4, H, W) of direction, distance, angle
    and mask, for grasp points ``points`` [px] in the input window."""
    h, w = shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    du = points[:, 0, None, None] - u
    dv = points[:, 1, None, None] - v
    distance = np.sqrt(du**2 + dv**2)
    nearest = np.argmin(distance, axis=0)
    r = np.take_along_axis(distance, nearest[None], 0)[0]
    cos = np.take_along_axis(du, nearest[None], 0)[0] / np.maximum(r, 1e-6)
    sin = np.take_along_axis(dv, nearest[None], 0)[0] / np.maximum(r, 1e-6)
    targets = np.zeros((spec.out_channels, h, w), np.float32)
    targets[0], targets[1], targets[2] = cos, sin, np.log1p(r)
    in_box = np.zeros((len(points), h, w), bool)
    for k, (pu, pv) in enumerate(points):
        in_box[k] = (np.abs(u - pu) <= BOX) & (np.abs(v - pv) <= BOX)
    box_any = in_box.any(axis=0)
    weights = np.zeros((4, h, w), np.float32)
    background = ~box_any
    weights[0][background] = 0.5 / max(background.sum(), 1)
    for k in range(len(points)):
        n = in_box[k].sum()
        if n:
            weights[0][in_box[k]] += 0.5 / (n * len(points))
            targets[3 : 3 + spec.angle_channels, in_box[k]] = angles[k][:, None]
            weights[2][in_box[k]] = 1.0 / (n * len(points))
    weights[1] = 0.1 * weights[0]
    weights[0][r < IGNORE_RADIUS] = 0.0
    targets[-1] = mask
    # class-balanced: the cloth is a few percent of the window, and an unweighted BCE is
    # first minimized by calling everything background (then no peak survives the gating)
    cloth = mask > 0.5
    weights[3] = np.where(cloth, 0.5 / max(cloth.sum(), 1), 0.5 / max((~cloth).sum(), 1))
    return targets, weights
