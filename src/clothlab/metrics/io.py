"""Reading and writing masks and millimetre depth images (PNG), as RGB-D cameras save them."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np


def _read(path) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no image at {path}")
    try:
        return np.asarray(iio.imread(path, plugin="pillow"))
    except Exception as error:  # imageio raises several types for unreadable files
        raise ValueError(f"cannot read {path} as an image: {error}") from error


def load_mask(path) -> np.ndarray:
    """A binary mask from an image file: pixels brighter than half the range, shape (H, W)."""
    image = _read(path)
    if image.ndim == 3:
        image = image[..., :3].max(axis=2)
    limit = np.iinfo(image.dtype).max if np.issubdtype(image.dtype, np.integer) else 1.0
    return image > limit / 2


def save_mask(path, mask) -> None:
    """Writes a mask as an 8-bit PNG (0 or 255)."""
    iio.imwrite(path, np.asarray(mask, dtype=bool).astype(np.uint8) * 255)


def load_depth(path, scale: float = 0.001) -> np.ndarray:
    """A depth image in metres from a 16-bit PNG of integer units (millimetres by default).

    Returns:
        Depth [m], shape (H, W), float32; 0 where the camera measured nothing.
    """
    image = _read(path)
    if image.ndim != 2:
        raise ValueError(f"{path} is not a single-channel depth image (shape {image.shape})")
    return (image.astype(np.float64) * scale).astype(np.float32)


def save_depth(path, depth, scale: float = 0.001) -> None:
    """Writes depth [m] as a 16-bit PNG in units of ``scale`` metres (millimetres)."""
    depth = np.asarray(depth, dtype=float)
    units = np.rint(np.where(np.isfinite(depth), depth, 0.0) / scale)
    if units.max(initial=0) > np.iinfo(np.uint16).max:
        raise ValueError("depth exceeds the 16-bit range at this scale")
    iio.imwrite(path, units.astype(np.uint16))
