"""Coverage and IoU from top-down cloth masks, simulated or real.

A mask is a boolean image (..., H, W); a leading batch dimension is allowed everywhere here.
"""

from __future__ import annotations

import numpy as np

from clothlab.render.camera import Camera


def _as_mask(mask) -> np.ndarray:
    mask = np.asarray(mask)
    if mask.ndim < 2:
        raise ValueError(f"mask must be an image (..., H, W), got shape {mask.shape}")
    return mask.astype(bool)


def projected_area(
    mask, camera: Camera | None = None, depth=None, pixel_area: float | None = None
) -> np.ndarray:
    """Area covered by the cloth as seen by the camera [m^2], shape (...).

    Exactly one way to size a pixel is needed: ``pixel_area`` [m^2] for a known scale, or a
    ``camera`` (orthographic: constant pixel area; pinhole: also ``depth`` [m], because a pixel
    covers ``depth^2 / (fx fy)`` on a surface facing the camera). Pixels without a depth
    reading (0 or NaN) are left out of the sum; ``clothlab measure`` sizes them from the
    fitted table plane instead (:func:`clothlab.perception.real.table_pixel_area`).
    """
    mask = _as_mask(mask)
    if pixel_area is not None:
        if not pixel_area > 0:
            raise ValueError(f"pixel_area must be positive, got {pixel_area}")
        return mask.sum(axis=(-2, -1)) * float(pixel_area)
    if camera is None:
        raise ValueError("give pixel_area or a camera to convert pixels to square metres")
    if camera.projection == "orthographic":
        return mask.sum(axis=(-2, -1)) * camera.pixel_area(1.0)
    if depth is None:
        raise ValueError("a pinhole camera needs the depth image to size its pixels")
    depth = np.asarray(depth, dtype=float)
    if depth.shape != mask.shape:
        raise ValueError(f"depth shape {depth.shape} must match mask shape {mask.shape}")
    measured = np.isfinite(depth) & (depth > 0)  # 0 / NaN: no reading, excluded (not 0 m^2)
    safe = np.where(measured, depth, 1.0)
    return np.where(mask & measured, camera.pixel_area(safe), 0.0).sum(axis=(-2, -1))


def coverage(
    mask, flat_area, camera: Camera | None = None, depth=None, pixel_area: float | None = None
) -> np.ndarray:
    """Area seen from above divided by the area of the flat cloth [-], shape (...).

    Args:
        mask: Cloth mask, shape (..., H, W).
        flat_area: Area of the flat cloth [m^2], scalar or shape (...).
        camera, depth, pixel_area: How to size pixels; see :func:`projected_area`.
    """
    flat_area = np.asarray(flat_area, dtype=float)
    if np.any(flat_area <= 0):
        raise ValueError("flat_area must be positive")
    return projected_area(mask, camera, depth, pixel_area) / flat_area


def coverage_from_reference(mask, flat_mask) -> np.ndarray:
    """Coverage as the pixel count over that of an image of the flat cloth [-] (the way seed
    ``002_6fc9697f4ebe333d.txt`` defines it), shape (...)."""
    mask, flat_mask = _as_mask(mask), _as_mask(flat_mask)
    flat_pixels = flat_mask.sum(axis=(-2, -1))
    if np.any(flat_pixels == 0):
        raise ValueError("flat_mask is empty")
    return mask.sum(axis=(-2, -1)) / flat_pixels


def iou(mask, goal_mask) -> np.ndarray:
    """Intersection over union of a mask with a goal mask [-], shape (...); 1 if both are
    empty."""
    mask, goal_mask = _as_mask(mask), _as_mask(goal_mask)
    if mask.shape[-2:] != goal_mask.shape[-2:]:
        raise ValueError(f"mask {mask.shape} and goal_mask {goal_mask.shape} differ in size")
    intersection = (mask & goal_mask).sum(axis=(-2, -1))
    union = (mask | goal_mask).sum(axis=(-2, -1))
    return np.where(union > 0, intersection / np.maximum(union, 1), 1.0)


def top_down_area(positions, triangles) -> np.ndarray:
    """Exact area of a cloth seen from straight above [m^2], shape (...): the area of the
    union of its triangles projected on the x-y plane (no camera, no pixels).

    Written on shapely's polygon union (GEOS); triangles thinner than 1e-14 m^2 in projection
    are left out (they add no area and GEOS rejects collinear rings). Where GEOS's floating
    overlay meets a topology conflict (nearly coincident edges of a crumpled cloth), the union
    is taken again on a 1 um grid (GEOS's robust fixed-precision overlay; the area changes by
    about perimeter x 1 um, below 1e-5 of a cloth's area).

    Args:
        positions: Particle positions [m], shape (..., num_particles, 3) (or (..., P, 2)).
        triangles: Vertex indices of the mesh triangles, shape (T, 3).
    """
    import shapely

    positions = np.asarray(positions, dtype=float)
    triangles = np.asarray(triangles)
    if positions.ndim < 2 or positions.shape[-1] not in (2, 3):
        raise ValueError(f"positions must have shape (..., P, 3), got {positions.shape}")
    if triangles.ndim != 2 or triangles.shape[1] != 3:
        raise ValueError(f"triangles must have shape (T, 3), got {triangles.shape}")
    if not np.all(np.isfinite(positions)):
        raise ValueError("positions contain NaN or infinite values")
    batch = positions.shape[:-2]
    flat = positions.reshape((-1,) + positions.shape[-2:])[..., :2]
    areas = np.empty(len(flat))
    for k, xy in enumerate(flat):
        corners = xy[triangles]  # (T, 3, 2)
        edge_a, edge_b = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
        signed = 0.5 * (edge_a[:, 0] * edge_b[:, 1] - edge_a[:, 1] * edge_b[:, 0])
        kept = corners[np.abs(signed) > 1e-14]
        if len(kept) == 0:
            areas[k] = 0.0
            continue
        polygons = shapely.polygons(np.concatenate([kept, kept[:, :1]], axis=1))
        try:
            areas[k] = shapely.union_all(polygons).area
        except shapely.errors.GEOSException:
            areas[k] = shapely.union_all(polygons, grid_size=1e-6).area
    return areas.reshape(batch)


def exact_coverage(positions, triangles, flat_area) -> np.ndarray:
    """Top-down area of the cloth (:func:`top_down_area`, exact) over its flat area [-],
    shape (...); an unstretched cloth never exceeds 1 (up to its stretch)."""
    flat_area = np.asarray(flat_area, dtype=float)
    if np.any(flat_area <= 0):
        raise ValueError("flat_area must be positive")
    return top_down_area(positions, triangles) / flat_area
