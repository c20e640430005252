"""The image-to-motion policy of seed ``000_d62a6d0bedc103ee.txt`` ("Autonomous flattening",
after Pahič et al. 2020 and Nimac & Gams 2023): a ResNet-18 maps the top-down RGB image to the
80 parameters of one grab-move-drop DMP motion (:mod:`clothlab.dmp.grab_drop`), run in numpy.

``clothlab train motion-net`` (:mod:`clothlab.learning.train_motion_net`) trains it in torch
and exports it with every batch norm folded into the convolution before it (inference
statistics), so the numpy forward pass here is convolutions, ReLUs, one max pool and a head:
``pool`` (the seed's global average pool and linear layer) or ``spatial`` (a pyramid decoder,
a grab map and the motion of its peak cell, :mod:`clothlab.learning.spatial_motion_net`),
named by the file's ``head``. Outputs are rounded to 1e-4 (0.05 mm of grab point, far below
the 1 cm a pixel covers): the last bits of a BLAS product depend on the CPU's vector width, and
a rollout must not.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from clothlab.dmp.grab_drop import ACTION_DIM
from clothlab.policies.base import Policy
from clothlab.policies.pick_visual import conv2d

FORMAT = "clothlab-motion-net-1"
ASSETS = Path(__file__).resolve().parent.parent / "assets"
SHIPPED = ASSETS / "motion_net.npz"
COMMAND = "clothlab train motion-net"
#: Rounding of the network's outputs (see the module docstring).
OUTPUT_QUANTUM = 1e-4
#: Cells (in rows or columns) within which a lower grab-map peak is the same candidate as a
#: higher one: 2 cells of the 24-cell map are 8 cm of the 1 m view of the 0.5 m towel.
PEAK_SEPARATION = 2
#: A motion "changed nothing" when the cloth mask before the next one differs from the mask
#: before it in fewer than this fraction of the union of both masks' pixels.
UNCHANGED_FRACTION = 0.02
#: Grab-map peaks a retrying policy cycles through.
RETRY_PEAKS = 4
#: ImageNet's channel statistics (RGB), the seed's input normalization.
IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], np.float32)


def imagenet_normalize(images: np.ndarray) -> np.ndarray:
    """uint8 images (N, H, W, 3) -> float32 (N, 3, H, W) with ImageNet's statistics."""
    x = np.asarray(images, np.float32) / 255.0
    return ((x - IMAGENET_MEAN) / IMAGENET_STD).transpose(0, 3, 1, 2)


def block_names() -> list[str]:
    """The exported layers' names in forward order: ``stem``, then ``stage{s}.{b}.conv1``,
    ``...conv2`` and ``...shortcut`` (a projection, only where the block changes shape)."""
    names = ["stem"]
    for stage in range(4):
        for block in range(2):
            names += [f"stage{stage}.{block}.conv1", f"stage{stage}.{block}.conv2"]
            if block == 0 and stage > 0:
                names.append(f"stage{stage}.{block}.shortcut")
    return names


def max_pool_3x3_s2(x: np.ndarray) -> np.ndarray:
    """torch's ``MaxPool2d(3, 2, 1)`` on (B, C, H, W) (padding never wins a maximum)."""
    padded = np.pad(x, ((0, 0), (0, 0), (1, 1), (1, 1)), constant_values=-np.inf)
    windows = np.lib.stride_tricks.sliding_window_view(padded, (3, 3), axis=(2, 3))
    return windows[:, :, ::2, ::2].max(axis=(4, 5))


def cell_centres(size: int) -> np.ndarray:
    """Normalized image coordinates (u, v) of the centres of a size x size grid's cells in
    row-major order, shape (size * size, 2) float32: where a spatial soft-argmax's cells lie."""
    centres = (np.arange(size, dtype=np.float32) * 2.0 + 1.0) / size - 1.0
    rows, columns = np.meshgrid(centres, centres, indexing="ij")
    return np.stack([columns.ravel(), rows.ravel()], axis=1).astype(np.float32)


def ranked_peaks(scores: np.ndarray, size: int, count: int) -> list[int]:
    """The best ``count`` cells of a size x size grab map (scores in row-major order, shape
    (size * size,)), greedily, each the highest cell more than ``PEAK_SEPARATION`` cells (in
    rows or columns) from those before it: separate grasp candidates, not one corner's
    neighbours. Fewer if the map runs out; the first is ``argmax`` (first of equal ones)."""
    rows, columns = np.divmod(np.arange(size * size), size)
    free = np.ones(size * size, dtype=bool)
    peaks: list[int] = []
    while len(peaks) < count and free.any():
        cell = int(np.flatnonzero(free)[np.argmax(scores[free])])
        peaks.append(cell)
        near = (np.abs(rows - rows[cell]) <= PEAK_SEPARATION) & (
            np.abs(columns - columns[cell]) <= PEAK_SEPARATION
        )
        free &= ~near
    return peaks


def cell_channels(outputs: int, drop_modes: int) -> int:
    """Motion channels of a ``spatial`` head's cell for an encoding of ``outputs`` values: the
    grab offset (2), ``drop_modes`` candidate drop points (2 each) and their scores (1 each),
    then the encoding's values after the drop point."""
    return 2 + 3 * drop_modes + outputs - 4


def spatial_head_names() -> list[str]:
    """The layers of the ``spatial`` head: four lateral convolutions, the hidden convolution
    (its batch norm folded in) and the output convolution."""
    return [*(f"lateral{k}" for k in range(4)), "head_conv", "head_out"]


def with_coordinates(x: np.ndarray) -> np.ndarray:
    """Inputs (B, C, S, S) with two channels more: the normalized column and row of each pixel
    in [-1, 1] (CoordConv, Liu et al. 2018: convolutions and a global average pool are
    translation invariant, so without them the network must infer where a mark is from the
    zero padding)."""
    size = x.shape[2]
    ramp = np.linspace(-1.0, 1.0, size, dtype=np.float32)
    grid = np.stack(np.broadcast_arrays(ramp[None, :], ramp[:, None]))  # (2, S, S): u, v
    return np.concatenate([x, np.broadcast_to(grid, (len(x), 2, size, size))], axis=1)


def network_inputs(images: np.ndarray, size: int, coordinates: bool = False) -> np.ndarray:
    """Network inputs (B, 3, S, S) float32 of images (B, H, H, 3) uint8: resized to the trained
    side ``size`` (area averaging), ImageNet-normalized; (B, 5, S, S) with the coordinate
    channels of :func:`with_coordinates`."""
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[3] != 3 or images.shape[1] != images.shape[2]:
        raise ValueError(f"images must have shape (B, H, H, 3), got {images.shape}")
    resized = [
        image
        if image.shape[0] == size
        else cv2.resize(np.ascontiguousarray(image), (size, size), interpolation=cv2.INTER_AREA)
        for image in images.astype(np.uint8)
    ]
    x = imagenet_normalize(np.stack(resized))
    return with_coordinates(x) if coordinates else x


class MotionNet:
    """A trained image-to-motion network: images (B, H, W, 3) uint8 -> encodings
    (B, ACTION_DIM) in [-1, 1].

    Args:
        path: ``motion_net.npz`` written by ``clothlab train motion-net``.

    Raises:
        FileNotFoundError: No file at ``path``.
        ValueError: A file that is not a valid network of this format (named, with the
            command that re-creates it).
    """

    def __init__(self, path: Path | str = SHIPPED) -> None:
        self.path = Path(path)
        hint = f"re-create it with `{COMMAND}`"
        if not self.path.is_file():
            raise FileNotFoundError(f"no image-to-motion network at {self.path}; {hint}")
        try:
            with np.load(self.path, allow_pickle=False) as data:
                self.meta = json.loads(str(data["meta"]))
                arrays = {k: np.array(data[k], np.float32) for k in data.files if k != "meta"}
        except Exception as error:  # zip, key and JSON errors all mean "not a network file"
            raise ValueError(
                f"{self.path} is not a clothlab network file ({error}); {hint}"
            ) from error
        if self.meta.get("format") != FORMAT:
            raise ValueError(f"{self.path} has format {self.meta.get('format')!r}; {hint}")
        self.head = str(self.meta.get("head", "pool"))
        if self.head not in ("pool", "spatial"):
            raise ValueError(f"{self.path} has an unknown head {self.head!r}; {hint}")
        layers = block_names() + (["head"] if self.head == "pool" else spatial_head_names())
        names = [f"{n}.{p}" for n in layers for p in ("weight", "bias")]
        missing = [n for n in names if n not in arrays]
        if missing:
            raise ValueError(f"{self.path} lacks {missing[:3]}; {hint}")
        if not all(np.all(np.isfinite(v)) for v in arrays.values()):
            raise ValueError(f"{self.path} holds NaN or infinite weights; {hint}")
        self.drop_modes = int(self.meta.get("drop_modes") or 1)
        if self.head == "pool":
            ok = arrays["head.weight"].shape[0] == ACTION_DIM
        else:
            ok = arrays["head_out.weight"].shape[0] == 1 + cell_channels(
                ACTION_DIM, self.drop_modes
            )
        if not ok:
            raise ValueError(f"{self.path}: the head has not {ACTION_DIM} outputs; {hint}")
        self.arrays = arrays
        self.input_size = int(self.meta["input_size"])
        if self.head == "spatial" and self.input_size % 32:
            raise ValueError(f"{self.path}: a spatial head needs an input side divisible by 32")
        self.coordinates = bool(self.meta.get("coordinates", False))

    def _conv(self, x: np.ndarray, name: str, stride: int) -> np.ndarray:
        weight, bias = self.arrays[f"{name}.weight"], self.arrays[f"{name}.bias"]
        return conv2d(x, weight, bias, stride, weight.shape[2] // 2)

    def _stages(self, images: np.ndarray) -> list[np.ndarray]:
        """The encoder's four stage outputs, (B, C_k, S_k, S_k) each."""
        x = max_pool_3x3_s2(
            np.maximum(
                self._conv(network_inputs(images, self.input_size, self.coordinates), "stem", 2),
                0.0,
            )
        )
        features = []
        for stage in range(4):
            for block in range(2):
                name = f"stage{stage}.{block}"
                stride = 2 if stage > 0 and block == 0 else 1
                out = np.maximum(self._conv(x, f"{name}.conv1", stride), 0.0)
                out = self._conv(out, f"{name}.conv2", 1)
                shortcut = x
                if f"{name}.shortcut.weight" in self.arrays:
                    shortcut = self._conv(x, f"{name}.shortcut", stride)
                x = np.maximum(out + shortcut, 0.0)
            features.append(x)
        return features

    def _spatial_head(self, features: list[np.ndarray], ranks: np.ndarray) -> np.ndarray:
        """The ``spatial`` head's encodings (B, ACTION_DIM) of the stage outputs, each read at
        its image's peak of rank ``ranks[b]`` (0: the highest; see ``ranked_peaks``)."""
        top = self._conv(features[3], "lateral3", 1)
        for k in (2, 1, 0):
            top = self._conv(features[k], f"lateral{k}", 1) + top.repeat(2, 2).repeat(2, 3)
        hidden = np.maximum(self._conv(with_coordinates(top), "head_conv", 1), 0.0)
        out = self._conv(hidden, "head_out", 1)
        out = out.reshape(out.shape[0], out.shape[1], -1)
        # the peak of the map rounded as the outputs are (first of equal ones, as torch)
        scores = np.round(out[:, 0] / OUTPUT_QUANTUM)
        size = top.shape[-1]
        cells = np.array(
            [ranked_peaks(m, size, int(r) + 1)[-1] for m, r in zip(scores, ranks, strict=True)]
        )
        motion = out[np.arange(len(out)), 1:, cells]  # (B, cell_channels)
        k = self.drop_modes
        drops = motion[:, 2 : 2 + 2 * k].reshape(len(motion), k, 2)
        mode = np.round(motion[:, 2 + 2 * k : 2 + 3 * k] / OUTPUT_QUANTUM).argmax(axis=1)
        grab = cell_centres(size)[cells] + motion[:, :2] / size
        drop = drops[np.arange(len(motion)), mode]
        return np.concatenate([grab, drop, motion[:, 2 + 3 * k :]], axis=1)

    def __call__(self, images: np.ndarray, ranks: np.ndarray | None = None) -> np.ndarray:
        """Motions (B, ACTION_DIM) of RGB images (B, H, W, 3) uint8.

        Args:
            images: The observations' RGB images.
            ranks: Per image, which grab-map peak to read (0, the default: the best; k: the
                k-th next best at least ``PEAK_SEPARATION`` cells from the better ones).
                Spatial head only.
        """
        features = self._stages(images)
        ranks = np.zeros(len(images), dtype=int) if ranks is None else np.asarray(ranks)
        if ranks.shape != (len(images),) or np.any(ranks < 0):
            raise ValueError(f"ranks must be one integer >= 0 per image, got {ranks}")
        if self.head == "spatial":
            out = self._spatial_head(features, ranks)
        else:
            if np.any(ranks > 0):
                raise ValueError(f"{self.path} has a pool head: it has one motion, no ranks")
            pooled = features[3].mean(axis=(2, 3))
            out = pooled @ self.arrays["head.weight"].T + self.arrays["head.bias"]
        return np.clip(np.round(out / OUTPUT_QUANTUM) * OUTPUT_QUANTUM, -1.0, 1.0)


class MotionNetPolicy(Policy):
    """``motion-net``: the shipped (or a given) network's motion for each env's RGB image.

    Args:
        context: ``FlattenMotionTask.policy_context()``.
        num_envs: Batch size.
        weights: A network file; default: the shipped ``assets/motion_net.npz``.
    """

    name = "motion-net"

    def __init__(self, context, num_envs: int, weights: Path | str | None = None) -> None:
        super().__init__(context, num_envs)
        self.network = MotionNet(weights or SHIPPED)

    def act(self, observation, env_ids):
        return self.network(np.asarray(observation["rgb"])[np.asarray(env_ids)])


def grab_on_cloth(actions: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """Motions (B, ACTION_DIM) with every grab point that falls off the cloth moved to the
    nearest cloth pixel of its mask (B, H, H) (ties: the first in row-major order); motions
    whose grab is on the cloth, or whose mask is empty, are returned unchanged."""
    out = np.array(actions, dtype=float)
    side = masks.shape[1]
    for k, mask in enumerate(np.asarray(masks) > 0):
        u, v = np.clip(np.round((out[k, :2] + 1.0) * 0.5 * (side - 1)), 0, side - 1).astype(int)
        cloth = np.argwhere(mask)  # (N, 2): rows, columns
        if mask[v, u] or not len(cloth):
            continue
        row, column = cloth[np.argmin((cloth[:, 0] - v) ** 2 + (cloth[:, 1] - u) ** 2)]
        out[k, :2] = np.array([column, row]) / (side - 1) * 2.0 - 1.0
    return out


class MotionNetOnClothPolicy(MotionNetPolicy):
    """``motion-net-on-cloth``: ``motion-net`` with a grab point that misses the cloth moved to
    the nearest cloth pixel of the observation's mask (a network 2 cm off a corner, outwards,
    grasps the table and then repeats the same motion on the unchanged image)."""

    name = "motion-net-on-cloth"

    def act(self, observation, env_ids):
        ids = np.asarray(env_ids)
        return grab_on_cloth(
            super().act(observation, env_ids), np.asarray(observation["mask"])[ids]
        )


class MotionNetRetryPolicy(MotionNetOnClothPolicy):
    """``motion-net-retry``: ``motion-net-on-cloth`` that, like ``bc``, does not repeat a motion
    that changed nothing: when the cloth mask barely changed (``UNCHANGED_FRACTION``) since
    the last motion it reads the next of the grab map's ``RETRY_PEAKS`` separate peaks, and
    goes back to the best one once the cloth moves. Without it a network that grabs a corner
    already at its drop point repeats that motion to the end of the episode."""

    name = "motion-net-retry"

    def __init__(self, context, num_envs: int, weights: Path | str | None = None) -> None:
        super().__init__(context, num_envs, weights)
        if self.network.head != "spatial":
            raise ValueError(f"{self.network.path}: {self.name} needs a spatial-head network")
        self._last_mask: list[np.ndarray | None] = [None] * num_envs
        self._rank = np.zeros(num_envs, dtype=int)

    def reset(self, env_ids, seeds) -> None:
        super().reset(env_ids, seeds)
        for env in env_ids:
            self._last_mask[int(env)] = None
            self._rank[int(env)] = 0

    def act(self, observation, env_ids):
        ids = np.asarray(env_ids)
        masks = np.asarray(observation["mask"])[ids] > 0
        for env, mask in zip(ids, masks, strict=True):
            last = self._last_mask[int(env)]
            unchanged = last is not None and mask_change(last, mask) < UNCHANGED_FRACTION
            self._rank[env] = (self._rank[env] + 1) % RETRY_PEAKS if unchanged else 0
            self._last_mask[int(env)] = mask
        motions = self.network(np.asarray(observation["rgb"])[ids], self._rank[ids])
        return grab_on_cloth(motions, masks)


def mask_change(before: np.ndarray, after: np.ndarray) -> float:
    """Pixels in exactly one of two boolean masks over pixels in either (0: the same)."""
    union = np.count_nonzero(before | after)
    return float(np.count_nonzero(before ^ after) / union) if union else 0.0


__all__ = [
    "MotionNetRetryPolicy",
    "PEAK_SEPARATION",
    "mask_change",
    "ranked_peaks",
    "FORMAT",
    "MotionNet",
    "MotionNetOnClothPolicy",
    "MotionNetPolicy",
    "grab_on_cloth",
    "block_names",
    "cell_centres",
    "cell_channels",
    "imagenet_normalize",
    "max_pool_3x3_s2",
    "network_inputs",
    "spatial_head_names",
    "with_coordinates",
]
