"""The grasp-point network's numpy side (after CeDiRNet / CeDiRNet-6DoF; facts from
``../shared/specs/grasp-point-net.md``): input preparation, the hand-crafted direction-field
kernels that turn its output into points, and inference of a trained model without torch.

The network (:mod:`clothlab.learning.grasp_net`) sees the front camera's image (RGB, optionally
depth and the cloth mask from depth), either whole (padded to a multiple of 8) or cropped
around the holding gripper. Per pixel it predicts the unit direction to the nearest grasp point
(cos, sin), ``log(1 + R)`` of the distance R [px], the grasp's orientation (6-DoF: sin/cos of
three Euler angles in the camera frame; 3-DoF: sin/cos of twice the in-plane jaw angle) and a
cloth segmentation logit.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from clothlab.perception.hanging import cloth_mask, holding_gripper, project

#: Scales of the direction-field kernels [px] (the spec's w).
KERNEL_WIDTHS = (3, 9, 15, 21, 31, 51, 65)
#: Window of the local-maximum test [px].
PEAK_WINDOW = 11
#: Input mode "crop": a window of this size [px] of the observation image around the holding
#: gripper, which sits this many pixels below its top edge, centred sideways.
CROP_SIZE, CROP_TOP = (128, 128), 12
#: Input mode "full": the workspace window [px] of the observation image, from this far left
#: of and above the hang pose's image position, seen at half resolution (2 x 2 pixel means).
WORKSPACE_SIZE, WORKSPACE_OFFSET, WORKSPACE_STRIDE = (256, 192), (128, 40), 2
#: The workspace window's anchor [m]: UnfoldAir-v0's hang pose (``HANG_POSE`` of
#: ``clothlab.tasks.unfold_air_config``, a layer above; a test keeps them equal).
WORKSPACE_CENTER = (0.0, 0.0, 0.9)
#: Depth normalization [m]: (depth - mean) / std (the cloth hangs about 1.5 m away).
DEPTH_MEAN, DEPTH_STD = 1.5, 0.3


@dataclass(frozen=True)
class GraspNetSpec:
    """What a grasp-point network was trained on.

    Attributes:
        dof: 6 (three Euler angles) or 3 (in-plane angle, approach along the optical axis).
        depth: Depth is an input channel (RGB-D).
        segmentation: The cloth mask from depth is an input channel.
        crop: The input is the full-resolution crop around the holding gripper (else the
            workspace window at half resolution).
        width: Channels of the first encoder level.
    """

    dof: int = 6
    depth: bool = True
    segmentation: bool = False
    crop: bool = False
    width: int = 16

    @property
    def in_channels(self) -> int:
        return 3 + int(self.depth) + int(self.segmentation)

    @property
    def angle_channels(self) -> int:
        return 6 if self.dof == 6 else 2

    @property
    def out_channels(self) -> int:
        """direction (2) + log-distance (1) + angles + segmentation (1)."""
        return 3 + self.angle_channels + 1


@dataclass(frozen=True)
class Window:
    """The part of the observation image the network sees: ``left``, ``top``, ``width``,
    ``height`` [image px] (it may extend past the image: missing pixels are zeros), seen at
    1/``stride`` resolution."""

    left: int
    top: int
    width: int
    height: int
    stride: int = 1

    def to_input(self, pixels: np.ndarray) -> np.ndarray:
        """Image pixels (u, v) -> input pixels, shape (..., 2)."""
        offset = np.array([self.left, self.top], dtype=float)
        return (np.asarray(pixels, dtype=float) - offset + 0.5) / self.stride - 0.5

    def to_image(self, pixels: np.ndarray) -> np.ndarray:
        """Input pixels (u, v) -> image pixels, shape (..., 2)."""
        offset = np.array([self.left, self.top], dtype=float)
        return (np.asarray(pixels, dtype=float) + 0.5) * self.stride - 0.5 + offset

    def contains(self, pixels: np.ndarray) -> np.ndarray:
        """Whether image pixels (u, v) fall in the window, shape (...)."""
        local = self.to_input(pixels)
        shape = np.array([self.width // self.stride, self.height // self.stride])
        return np.all((local >= -0.5) & (local < shape - 0.5), axis=-1)

    def extract(self, image: np.ndarray, pool: str = "mean") -> np.ndarray:
        """The window of an image (H, W, ...), zeros outside, pooled to 1/stride (``mean`` or
        ``max``)."""
        out = np.zeros((self.height, self.width) + image.shape[2:], dtype=np.float32)
        h, w = image.shape[:2]
        x0, y0 = max(self.left, 0), max(self.top, 0)
        x1, y1 = min(self.left + self.width, w), min(self.top + self.height, h)
        if x1 > x0 and y1 > y0:
            out[y0 - self.top : y1 - self.top, x0 - self.left : x1 - self.left] = image[
                y0:y1, x0:x1
            ]
        if self.stride == 1:
            return out
        k = self.stride
        blocks = out.reshape(self.height // k, k, self.width // k, k, *out.shape[2:])
        return blocks.max(axis=(1, 3)) if pool == "max" else blocks.mean(axis=(1, 3))


def input_window(spec: GraspNetSpec, observation: dict) -> Window:
    """The window of the observation image that the network sees."""
    if not spec.crop:
        u, v = project(observation, np.asarray(WORKSPACE_CENTER))
        width, height = WORKSPACE_SIZE
        left = int(round(u)) - WORKSPACE_OFFSET[0]
        top = int(round(v)) - WORKSPACE_OFFSET[1]
        return Window(left, top, width, height, WORKSPACE_STRIDE)
    u, v = project(observation, holding_gripper(observation))
    width, height = CROP_SIZE
    return Window(int(round(u)) - width // 2, int(round(v)) - CROP_TOP, width, height)


def network_input(
    spec: GraspNetSpec, observation: dict, rgb: np.ndarray | None = None
) -> tuple[np.ndarray, Window]:
    """The network's input, float32 shape (C, H, W), and its window in the image.

    Args:
        spec: The network's inputs.
        observation: An UnfoldAir observation (``rgb`` may be replaced by ``rgb``).
        rgb: Another RGB image of the same view (training augmentations), (H, W, 3) uint8.
    """
    window = input_window(spec, observation)
    image = np.asarray(observation["rgb"] if rgb is None else rgb, dtype=np.float32) / 255.0
    channels = [np.moveaxis(window.extract(image), -1, 0) - 0.5]
    depth = np.asarray(observation["depth"], dtype=np.float32)
    if spec.depth:
        normalized = np.where(depth > 0, (depth - DEPTH_MEAN) / DEPTH_STD, 0.0)
        channels.append(np.clip(window.extract(normalized), -3.0, 3.0)[None])
    if spec.segmentation:
        mask = cloth_mask(observation).astype(np.float32)
        channels.append(window.extract(mask, pool="max")[None])
    return np.concatenate(channels).astype(np.float32), window


def direction_response(cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """Centre response of a direction field, shape (H, W): the spec's 1-D kernels
    ``[+1 ... +1, 0, -1 ... -1] / (w - 1)`` on cos along rows and sin along columns, summed,
    maximum over :data:`KERNEL_WIDTHS` (2 at a perfect centre)."""
    best = np.full(cos.shape, -np.inf, dtype=np.float32)
    for width in KERNEL_WIDTHS:
        half = width // 2
        kernel = np.concatenate([np.ones(half), [0.0], -np.ones(half)]) / (width - 1)
        kernel = kernel.astype(np.float32)
        along_u = cv2.filter2D(
            cos.astype(np.float32), -1, kernel[None], borderType=cv2.BORDER_CONSTANT
        )
        along_v = cv2.filter2D(
            sin.astype(np.float32), -1, kernel[:, None], borderType=cv2.BORDER_CONSTANT
        )
        best = np.maximum(best, along_u + along_v)
    return best


def find_peaks(response: np.ndarray, threshold: float) -> np.ndarray:
    """Local maxima of ``response`` in a :data:`PEAK_WINDOW` window above ``threshold``,
    strongest first: ``(u, v, value)`` rows, shape (K, 3)."""
    kernel = np.ones((PEAK_WINDOW, PEAK_WINDOW), np.uint8)
    dilated = cv2.dilate(response.astype(np.float32), kernel)
    peaks = (response >= dilated) & (response > threshold)
    vs, us = np.nonzero(peaks)
    values = response[vs, us]
    order = np.argsort(-values, kind="stable")
    return np.column_stack([us[order], vs[order], values[order]]).astype(float)


# ----------------------------------------------------------------------- numpy inference
def _conv(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, stride: int) -> np.ndarray:
    """3x3 (or 1x1) convolution with zero padding, (C, H, W) -> (O, H', W')."""
    out_c, in_c, k, _ = weight.shape
    if k == 1:
        y = np.tensordot(weight[:, :, 0, 0], x[:, ::stride, ::stride], axes=(1, 0))
        return y + bias[:, None, None]
    padded = np.pad(x, ((0, 0), (1, 1), (1, 1)))
    windows = np.lib.stride_tricks.sliding_window_view(padded, (k, k), axis=(1, 2))
    windows = windows[:, ::stride, ::stride]  # (C, H', W', k, k)
    h, w = windows.shape[1:3]
    columns = windows.transpose(1, 2, 0, 3, 4).reshape(h * w, in_c * k * k)
    y = columns @ weight.reshape(out_c, -1).T + bias
    return y.T.reshape(out_c, h, w)


def encoder_decoder_layers(levels: int) -> set[str]:
    """The parameter names of an encoder-decoder of ``levels`` levels (those
    :func:`numpy_forward` reads), to check a model file against."""
    names = {f"enc{i}{p}.{t}" for i in range(levels) for p in "ab" for t in ("weight", "bias")}
    names |= {f"dec{i}.{t}" for i in range(levels - 1) for t in ("weight", "bias")}
    return names | {"head.weight", "head.bias"}


def numpy_forward(params: dict[str, np.ndarray], levels: int, x: np.ndarray) -> np.ndarray:
    """The network of :mod:`clothlab.learning.grasp_net` in numpy, (C, H, W) -> (O, H, W)."""

    def block(name: str, value: np.ndarray, stride: int = 1) -> np.ndarray:
        return np.maximum(
            _conv(value, params[f"{name}.weight"], params[f"{name}.bias"], stride), 0.0
        )

    skips = []
    y = x
    for level in range(levels):
        y = block(f"enc{level}a", y, 1 if level == 0 else 2)
        y = block(f"enc{level}b", y)
        skips.append(y)
    for level in reversed(range(levels - 1)):
        y = y.repeat(2, axis=1).repeat(2, axis=2)
        y = block(f"dec{level}", np.concatenate([y, skips[level]], axis=0))
    return _conv(y, params["head.weight"], params["head.bias"], 1)
