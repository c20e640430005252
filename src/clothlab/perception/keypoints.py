"""The towel-corner keypoint detector's numpy side (seed ``003_6657a2c65b0f0622.txt``):
input preparation, inference of a trained network without torch, and heatmap peaks.

The network (:mod:`clothlab.learning.train_keypoints`: the U-Net-style encoder-decoder of
:class:`clothlab.learning.grasp_net.EncoderDecoder`, trained from scratch with pixel-wise
binary cross-entropy on Gaussian corner blobs) sees an RGB image scaled to ``input_size``
square and returns one corner heatmap logit per input pixel. All four corners of a towel are
one class: a towel's corners cannot be told apart, so the seed's "four corners" are the four
strongest peaks.
"""

from __future__ import annotations

import json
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


def network_input(rgb: np.ndarray, input_size: int) -> np.ndarray:
    """An RGB image (H, W, 3) uint8 as the network's input, shape (3, S, S) float32."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must have shape (H, W, 3), got {rgb.shape}")
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8, got {rgb.dtype}")
    scaled = cv2.resize(rgb, (input_size, input_size), interpolation=cv2.INTER_AREA)
    x = (scaled.astype(np.float32) / 255.0 - PIXEL_MEAN) / PIXEL_STD
    return np.ascontiguousarray(x.transpose(2, 0, 1))


def to_image_pixels(points: np.ndarray, input_size: int, shape: tuple[int, int]) -> np.ndarray:
    """Heatmap pixels ``(u, v)`` of a square input of ``input_size`` to pixels of an image of
    ``shape`` (H, W) (pixel centres map onto pixel centres)."""
    points = np.asarray(points, dtype=float)
    scale = np.array([shape[1] / input_size, shape[0] / input_size])
    return (points + 0.5) * scale - 0.5


def to_input_pixels(points: np.ndarray, input_size: int, shape: tuple[int, int]) -> np.ndarray:
    """The inverse of :func:`to_image_pixels`."""
    points = np.asarray(points, dtype=float)
    scale = np.array([shape[1] / input_size, shape[0] / input_size])
    return (points + 0.5) / scale - 0.5


@dataclass
class KeypointDetector:
    """A trained corner detector.

    Attributes:
        params: Network weights (``EncoderDecoder`` names), float32.
        width: Channels of its first level.
        input_size: Side of the square input [px].
        sigma: Blob standard deviation of its training targets [input px].
        info: What it was trained on (dataset, epochs, validation scores).
    """

    params: dict[str, np.ndarray]
    width: int = 16
    input_size: int = 128
    sigma: float = 1.5
    info: dict = field(default_factory=dict)

    def heatmap(self, rgb: np.ndarray) -> np.ndarray:
        """Corner probabilities of an image, shape (input_size, input_size) in [0, 1]."""
        logits = numpy_forward(self.params, LEVELS, network_input(rgb, self.input_size))[0]
        return 1.0 / (1.0 + np.exp(-np.clip(logits, -30.0, 30.0)))

    def detect(
        self, rgb: np.ndarray, threshold: float = 0.3, max_keypoints: int | None = 4
    ) -> np.ndarray:
        """Corner keypoints of an image: rows ``(u, v, score)`` in the image's pixels,
        strongest first, shape (K, 3)."""
        peaks = heatmap_peaks(self.heatmap(rgb), threshold, 2, max_keypoints)
        peaks[:, :2] = to_image_pixels(peaks[:, :2], self.input_size, rgb.shape[:2])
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
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise ValueError(f"{path} is not a keypoint detector ({error}); {hint}") from None
        expected = encoder_decoder_layers(LEVELS)
        if set(arrays) != expected or arrays["head.weight"].shape[0] != 1:
            raise ValueError(f"{path} has the wrong layers for a keypoint detector; {hint}")
        if not all(np.all(np.isfinite(v)) for v in arrays.values()):
            raise ValueError(f"{path} has non-finite weights; {hint}")
        params = {k: v.astype(np.float32) for k, v in arrays.items()}
        return cls(params, width, size, sigma, meta.get("info", {}))

    def save(self, path: str | Path) -> None:
        """Writes the detector: float16 weights and its settings as JSON."""
        meta = {
            "format": FORMAT,
            "width": self.width,
            "input_size": self.input_size,
            "sigma": self.sigma,
            "info": self.info,
        }
        arrays = {k: v.astype(np.float16) for k, v in self.params.items()}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
