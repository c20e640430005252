"""The towel-corner keypoint detector's numpy side (seed ``003_6657a2c65b0f0622.txt``):
input preparation, inference of a trained network without torch, and heatmap peaks.

The network (:mod:`clothlab.learning.train_keypoints`: the U-Net-style encoder-decoder of
:class:`clothlab.learning.grasp_net.EncoderDecoder`, trained from scratch with pixel-wise
binary cross-entropy on Gaussian corner blobs) sees an RGB image scaled to ``input_size``
square and returns one corner heatmap logit per input pixel. All four corners of a towel are
one class: a towel's corners cannot be told apart, so the seed's "four corners" are the four
strongest peaks.

A detector may look at a square crop around the cloth instead of the whole image
(``crop_margin``): the top camera sees a 1.3 m table, so a 30 cm towel laid down after tracing
is about 30 px wide in a 128 px view of it, and a crop of it is 100 px wide or more.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from clothlab.perception.grasp_points import encoder_decoder_layers, numpy_forward
from clothlab.perception.heatmaps import heatmap_peaks

ASSETS = Path(__file__).resolve().parents[1] / "assets"
DEFAULT_WEIGHTS = ASSETS / "keypoint_net.npz"
LEVELS = 4
FORMAT = "clothlab-keypoint-net-1"
#: Image normalization: (rgb / 255 - mean) / std.
PIXEL_MEAN, PIXEL_STD = 0.5, 0.25


@dataclass(frozen=True)
class CropBox:
    """A square window of an image [px]: columns ``left`` to ``left + side``, rows ``top`` to
    ``top + side`` (it may reach past the image's border, which is then repeated)."""

    left: int
    top: int
    side: int


def cloth_crop(mask: np.ndarray, margin: float, min_side: int = 32) -> CropBox | None:
    """The square around an image's cloth pixels, ``margin`` of its side wider on each side
    (a corner is the mask's tip, so its blob must not touch the border) and at least
    ``min_side`` [px]; ``None`` if the mask is empty.

    Args:
        mask: Cloth pixels, shape (H, W) bool.
        margin: Extra width on each side, as a fraction of the cloth's larger extent [-].
        min_side: Smallest side of the window [px].
    """
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise ValueError(f"mask must have shape (H, W), got {mask.shape}")
    rows, columns = np.nonzero(mask)
    if len(rows) == 0:
        return None
    extent = max(columns.max() - columns.min(), rows.max() - rows.min()) + 1
    side = max(int(math.ceil(extent * (1.0 + 2.0 * margin))), int(min_side))
    centre_u = 0.5 * (columns.min() + columns.max() + 1)
    centre_v = 0.5 * (rows.min() + rows.max() + 1)
    return CropBox(int(round(centre_u - 0.5 * side)), int(round(centre_v - 0.5 * side)), side)


def crop_image(image: np.ndarray, box: CropBox) -> np.ndarray:
    """The window ``box`` of an image (H, W, ...), border pixels repeated past its edges."""
    height, width = image.shape[:2]
    pad = max(0, -box.left, -box.top, box.left + box.side - width, box.top + box.side - height)
    if pad:
        image = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    left, top = box.left + pad, box.top + pad
    return image[top : top + box.side, left : left + box.side]


def network_input(rgb: np.ndarray, input_size: int, box: CropBox | None = None) -> np.ndarray:
    """An RGB image (H, W, 3) uint8, or its window ``box``, as the network's input, shape
    (3, S, S) float32."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must have shape (H, W, 3), got {rgb.shape}")
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8, got {rgb.dtype}")
    if box is not None:
        rgb = crop_image(rgb, box)
    shrink = rgb.shape[0] >= input_size and rgb.shape[1] >= input_size
    interpolation = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    scaled = cv2.resize(rgb, (input_size, input_size), interpolation=interpolation)
    x = (scaled.astype(np.float32) / 255.0 - PIXEL_MEAN) / PIXEL_STD
    return np.ascontiguousarray(x.transpose(2, 0, 1))


def _window(shape: tuple[int, int], box: CropBox | None) -> tuple[np.ndarray, np.ndarray]:
    """Offset ``(u, v)`` and size ``(W, H)`` [px] of the part of the image the input shows."""
    if box is None:
        return np.zeros(2), np.array([shape[1], shape[0]], dtype=float)
    return np.array([box.left, box.top], dtype=float), np.full(2, float(box.side))


def to_image_pixels(
    points: np.ndarray, input_size: int, shape: tuple[int, int], box: CropBox | None = None
) -> np.ndarray:
    """Heatmap pixels ``(u, v)`` of a square input of ``input_size`` to pixels of an image of
    ``shape`` (H, W), of which the input shows the window ``box`` (the whole image if
    ``None``); pixel centres map onto pixel centres."""
    offset, size = _window(shape, box)
    return (np.asarray(points, dtype=float) + 0.5) * (size / input_size) - 0.5 + offset


def to_input_pixels(
    points: np.ndarray, input_size: int, shape: tuple[int, int], box: CropBox | None = None
) -> np.ndarray:
    """The inverse of :func:`to_image_pixels`."""
    offset, size = _window(shape, box)
    return (np.asarray(points, dtype=float) - offset + 0.5) / (size / input_size) - 0.5


@dataclass
class KeypointDetector:
    """A trained corner detector.

    Attributes:
        params: Network weights (``EncoderDecoder`` names), float32.
        width: Channels of its first level.
        input_size: Side of the square input [px].
        sigma: Blob standard deviation of its training targets [input px].
        info: What it was trained on (dataset, epochs, validation scores).
        crop_margin: If set, the detector sees the square around the cloth, this fraction
            of the cloth's extent wider on each side (:func:`cloth_crop`), not the whole
            image; ``None``: the whole image.
    """

    params: dict[str, np.ndarray]
    width: int = 16
    input_size: int = 128
    sigma: float = 1.5
    info: dict = field(default_factory=dict)
    crop_margin: float | None = None

    def window(self, mask: np.ndarray | None, shape: tuple[int, ...]) -> CropBox | None:
        """The part of an image of ``shape`` (H, W, ...) the network looks at, given the
        image's cloth pixels ``mask`` (H, W) bool: ``None`` (all of it) for a whole-image
        detector or an empty mask."""
        if mask is not None and np.shape(mask) != tuple(shape[:2]):
            raise ValueError(f"mask shape {np.shape(mask)} differs from the image's {shape[:2]}")
        if self.crop_margin is None:
            return None
        if mask is None:
            raise ValueError(
                "this keypoint detector looks at a crop around the cloth: pass the image's "
                "cloth mask (mask=...)"
            )
        return cloth_crop(mask, self.crop_margin)

    def heatmap(self, rgb: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Corner probabilities of an image (of the window :meth:`window` of it), shape
        (input_size, input_size) in [0, 1]."""
        return self._probabilities(rgb, self.window(mask, np.shape(rgb)))

    def _probabilities(self, rgb: np.ndarray, box: CropBox | None) -> np.ndarray:
        logits = numpy_forward(self.params, LEVELS, network_input(rgb, self.input_size, box))[0]
        return 1.0 / (1.0 + np.exp(-np.clip(logits, -30.0, 30.0)))

    def detect(
        self,
        rgb: np.ndarray,
        threshold: float = 0.3,
        max_keypoints: int | None = 4,
        mask: np.ndarray | None = None,
    ) -> np.ndarray:
        """Corner keypoints of an image: rows ``(u, v, score)`` in the image's pixels,
        strongest first, shape (K, 3). ``mask`` (H, W) bool, the image's cloth pixels, is
        needed by a detector with a ``crop_margin``."""
        box = self.window(mask, np.shape(rgb))
        peaks = heatmap_peaks(self._probabilities(rgb, box), threshold, 2, max_keypoints)
        peaks[:, :2] = to_image_pixels(peaks[:, :2], self.input_size, rgb.shape[:2], box)
        return peaks

    @classmethod
    def load(cls, path: str | Path = DEFAULT_WEIGHTS) -> KeypointDetector:
        """Reads a detector file; a missing or corrupt file raises ``FileNotFoundError`` /
        ``ValueError`` naming the file and the command that writes one."""
        path = Path(path)
        hint = "re-create it with `clothlab train keypoints`"
        if not path.is_file():
            raise FileNotFoundError(f"keypoint detector {path} does not exist; {hint}")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            meta = json.loads(str(arrays.pop("meta")))
            if meta.get("format") != FORMAT:
                raise ValueError(f"format {meta.get('format')!r}, expected {FORMAT!r}")
            width, size, sigma = int(meta["width"]), int(meta["input_size"]), float(meta["sigma"])
            margin = meta.get("crop_margin")
            margin = None if margin is None else float(margin)
            if margin is not None and not 0.0 <= margin <= 1.0:
                raise ValueError(f"crop_margin {margin} outside [0, 1]")
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise ValueError(f"{path} is not a keypoint detector ({error}); {hint}") from None
        expected = encoder_decoder_layers(LEVELS)
        if set(arrays) != expected or arrays["head.weight"].shape[0] != 1:
            raise ValueError(f"{path} has the wrong layers for a keypoint detector; {hint}")
        if not all(np.all(np.isfinite(v)) for v in arrays.values()):
            raise ValueError(f"{path} has non-finite weights; {hint}")
        params = {k: v.astype(np.float32) for k, v in arrays.items()}
        return cls(params, width, size, sigma, meta.get("info", {}), margin)

    def save(self, path: str | Path) -> None:
        """Writes the detector: float16 weights and its settings as JSON."""
        meta = {
            "format": FORMAT,
            "width": self.width,
            "input_size": self.input_size,
            "sigma": self.sigma,
            "crop_margin": self.crop_margin,
            "info": self.info,
        }
        arrays = {k: v.astype(np.float16) for k, v in self.params.items()}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
