"""Layer and wrinkle statistics from layer-count maps and depth images."""

from __future__ import annotations

import numpy as np


def layer_statistics(layers, mask=None) -> dict[str, float]:
    """Summary of a layer-count map (the renderer's ``layers`` image).

    Args:
        layers: Cloth layers per pixel, shape (H, W).
        mask: Pixels to summarize; default: every pixel with at least one layer.

    Returns:
        ``mean_layers`` over cloth pixels, ``max_layers``, and the fractions of cloth pixels
        with exactly one (``single``), exactly two (``double``) and three or more layers
        (``multiple``).
    """
    layers = np.asarray(layers)
    if layers.ndim != 2:
        raise ValueError(f"layers must be one image (H, W), got shape {layers.shape}")
    cloth = layers > 0 if mask is None else np.asarray(mask, dtype=bool)
    values = layers[cloth].astype(float)
    if values.size == 0:
        return {
            "mean_layers": 0.0,
            "max_layers": 0.0,
            "single": 0.0,
            "double": 0.0,
            "multiple": 0.0,
        }
    return {
        "mean_layers": float(values.mean()),
        "max_layers": float(values.max()),
        "single": float(np.mean(values == 1)),
        "double": float(np.mean(values == 2)),
        "multiple": float(np.mean(values >= 3)),
    }


def wrinkliness(depth, mask) -> float:
    """Height variation of the cloth surface [m]: the standard deviation of depth inside the
    mask around its best-fit plane (so a tilted camera does not count as wrinkles).

    Works on real depth images as well (convert millimetres to metres first); returns 0 for
    fewer than three cloth pixels.
    """
    depth = np.asarray(depth, dtype=float)
    mask = np.asarray(mask, dtype=bool) & np.isfinite(depth) & (depth > 0)
    if depth.ndim != 2 or depth.shape != mask.shape:
        raise ValueError(f"depth {depth.shape} and mask {mask.shape} must be one image each")
    v, u = np.nonzero(mask)
    if len(u) < 3:
        return 0.0
    z = depth[v, u]
    design = np.stack([u, v, np.ones_like(u)], axis=1).astype(float)
    coefficients, *_ = np.linalg.lstsq(design, z, rcond=None)
    return float(np.std(z - design @ coefficients))
