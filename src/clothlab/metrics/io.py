"""Reading and writing masks and millimetre depth images (PNG), as RGB-D cameras save them."""

from __future__ import annotations

import json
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
    """A binary mask from a mask image file (white = cloth): pixels brighter than half the
    range, shape (H, W). For a photo of a cloth, use
    :func:`clothlab.perception.real.segment_cloth` instead."""
    image = _read(path)
    if image.ndim == 3:
        image = image[..., :3].max(axis=2)
    limit = np.iinfo(image.dtype).max if np.issubdtype(image.dtype, np.integer) else 1.0
    return image > limit / 2


def save_mask(path, mask) -> None:
    """Writes a mask as an 8-bit PNG (0 or 255)."""
    iio.imwrite(path, np.asarray(mask, dtype=bool).astype(np.uint8) * 255)


def load_depth(path, scale: float | None = None) -> np.ndarray:
    """A depth image in metres from a file, as RGB-D cameras and tools save them.

    Formats: a 16-bit PNG of integer units (millimetres unless ``scale`` says otherwise);
    ``.npy`` (floats in metres, or integers in millimetres); a text matrix (``.txt``,
    ``.csv``, ``.tsv``; whitespace or commas; metres, or millimetres if every value is an
    integer above 20). ``scale`` [m per stored unit] overrides the guess.

    Returns:
        Depth [m], shape (H, W), float32; **NaN where the camera measured nothing** (stored
        0, NaN or negative values), so that missing readings are never taken for 0 m.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        if not path.is_file():
            raise FileNotFoundError(f"no depth file at {path}")
        try:
            raw = np.load(path, allow_pickle=False)
        except Exception as error:
            raise ValueError(f"cannot read {path} as a .npy depth array: {error}") from error
        default = 0.001 if np.issubdtype(raw.dtype, np.integer) else 1.0
    elif suffix in (".txt", ".csv", ".tsv"):
        if not path.is_file():
            raise FileNotFoundError(f"no depth file at {path}")
        try:
            text = path.read_text().replace(",", " ").replace("\t", " ")
            raw = np.array(
                [[float(x) for x in line.split()] for line in text.splitlines() if line.strip()]
            )
        except (ValueError, UnicodeDecodeError) as error:
            raise ValueError(f"cannot read {path} as a text depth matrix: {error}") from error
        finite = raw[np.isfinite(raw) & (raw > 0)]
        millimetres = finite.size and np.all(finite == np.round(finite)) and finite.min() > 20
        default = 0.001 if millimetres else 1.0
    else:
        raw = _read(path)
        default = 0.001
    raw = np.asarray(raw)
    if raw.ndim != 2 or raw.size == 0:
        raise ValueError(f"{path} is not a single-channel depth image (shape {raw.shape})")
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"{path} holds {raw.dtype} values, not depth numbers")
    depth = raw.astype(np.float64) * (default if scale is None else float(scale))
    return np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).astype(np.float32)


def load_intrinsics(path, width: int, height: int):
    """A pinhole :class:`clothlab.render.Camera` (camera at the origin, OpenCV axes) from a
    JSON file: ``{"fx", "fy", "cx", "cy"}`` [px], or ``{"K": 3x3 matrix}``, optionally
    under an ``"intrinsics"`` key (a RealSense-style dump); the image size comes from the
    image."""
    from clothlab.render.camera import Camera

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no camera intrinsics at {path}")
    try:
        data = json.loads(path.read_text())
        data = data.get("intrinsics", data)
        if "K" in data:
            k = np.asarray(data["K"], dtype=float).reshape(3, 3)
            fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
        else:
            fx, fy, cx, cy = (float(data[key]) for key in ("fx", "fy", "cx", "cy"))
        return Camera(
            width=int(width),
            height=int(height),
            fx=float(fx),
            fy=float(fy),
            cx=float(cx),
            cy=float(cy),
            position=(0.0, 0.0, 0.0),
            rotation=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            projection="pinhole",
        )
    except (ValueError, KeyError, TypeError, AttributeError) as error:
        raise ValueError(
            f"{path} does not hold pinhole intrinsics ({error}); expected JSON with fx, fy, "
            "cx, cy in pixels or a 3x3 K"
        ) from error


def save_depth(path, depth, scale: float = 0.001) -> None:
    """Writes depth [m] as a 16-bit PNG in units of ``scale`` metres (millimetres)."""
    depth = np.asarray(depth, dtype=float)
    units = np.rint(np.where(np.isfinite(depth) & (depth > 0), depth, 0.0) / scale)
    if units.max(initial=0) > np.iinfo(np.uint16).max:
        raise ValueError("depth exceeds the 16-bit range at this scale")
    iio.imwrite(path, units.astype(np.uint16))
