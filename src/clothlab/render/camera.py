"""Cameras with RGB-D intrinsics and extrinsics, and pixel <-> world conversion.

Conventions follow OpenCV: the camera frame has x right, y down and z forward (the viewing
direction); pixel ``(u, v)`` is column ``u`` and row ``v`` with pixel centres at integer
coordinates; depth is the camera-frame z coordinate [m]. The world frame has z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

Projection = Literal["pinhole", "orthographic"]

# Top-down: camera x = world x, camera y = world -y, camera z = world -z.
_TOP_DOWN_ROTATION = (1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)


@dataclass(frozen=True)
class Camera:
    """An RGB-D camera.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        fx: Focal length along u [px] (pinhole), or scale [px/m] (orthographic).
        fy: Focal length along v [px], or scale [px/m].
        cx: Principal point column [px].
        cy: Principal point row [px].
        position: Camera centre in the world [m].
        rotation: World-from-camera rotation, row-major (9 numbers); its columns are the camera
            axes in world coordinates.
        projection: ``"pinhole"`` or ``"orthographic"``.
        near: Points closer than this along the viewing direction are not drawn [m].
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    position: tuple[float, float, float] = (0.0, 0.0, 1.0)
    rotation: tuple[float, ...] = _TOP_DOWN_ROTATION
    projection: Projection = "orthographic"
    near: float = 0.01

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        for name in ("fx", "fy", "near"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value!r}")
        if not all(math.isfinite(c) for c in (self.cx, self.cy, *self.position)):
            raise ValueError("cx, cy and position must be finite")
        if self.projection not in ("pinhole", "orthographic"):
            raise ValueError(
                f"projection must be 'pinhole' or 'orthographic', got {self.projection!r}"
            )
        rotation = np.asarray(self.rotation, dtype=float)
        if rotation.shape != (9,):
            raise ValueError("rotation must be 9 numbers (a row-major 3x3 matrix)")
        matrix = rotation.reshape(3, 3)
        if not np.allclose(matrix @ matrix.T, np.eye(3), atol=1e-6) or np.linalg.det(matrix) < 0:
            raise ValueError("rotation must be a proper rotation matrix")

    @classmethod
    def pinhole(
        cls,
        width: int,
        height: int,
        focal: float,
        position: tuple[float, float, float],
        rotation: tuple[float, ...],
    ) -> Camera:
        """A pinhole camera with square pixels and the principal point at the image centre.

        Args:
            width, height: Image size [px].
            focal: Focal length [px].
            position: Camera centre in the world [m].
            rotation: World-from-camera rotation, row-major (9 numbers).
        """
        return cls(
            width=int(width),
            height=int(height),
            fx=float(focal),
            fy=float(focal),
            cx=(width - 1) / 2.0,
            cy=(height - 1) / 2.0,
            position=tuple(float(v) for v in position),
            rotation=tuple(float(v) for v in rotation),
            projection="pinhole",
        )

    @classmethod
    def top_down(
        cls,
        *,
        resolution: int | tuple[int, int] = 128,
        extent: float = 0.8,
        center: tuple[float, float] = (0.0, 0.0),
        height: float = 1.0,
        projection: Projection = "orthographic",
    ) -> Camera:
        """A camera looking straight down at the table.

        Args:
            resolution: Image size, square or ``(width, height)`` [px].
            extent: Side of the square table area seen at table level (z = 0) [m].
            center: Table point under the optical axis [m].
            height: Height of the camera above z = 0 [m].
            projection: Orthographic (default) or pinhole with the same view of the table.
        """
        width, height_px = (resolution, resolution) if isinstance(resolution, int) else resolution
        if not (math.isfinite(extent) and extent > 0):
            raise ValueError(f"extent must be positive, got {extent!r}")
        scale = width / extent  # px per metre at table level
        focal = scale if projection == "orthographic" else scale * height
        return cls(
            width=int(width),
            height=int(height_px),
            fx=focal,
            fy=focal,
            cx=(width - 1) / 2.0,
            cy=(height_px - 1) / 2.0,
            position=(float(center[0]), float(center[1]), float(height)),
            projection=projection,
        )

    @property
    def rotation_matrix(self) -> np.ndarray:
        """World-from-camera rotation, shape (3, 3)."""
        return np.asarray(self.rotation, dtype=float).reshape(3, 3)

    @property
    def intrinsics(self) -> np.ndarray:
        """The 3x3 intrinsic matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def world_to_camera(self, points: np.ndarray) -> np.ndarray:
        """Points in the camera frame [m], same shape as ``points`` (..., 3)."""
        return (np.asarray(points, dtype=float) - np.asarray(self.position)) @ self.rotation_matrix

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points to pixels.

        Args:
            points: World points [m], shape (..., 3).

        Returns:
            ``(pixels, depth)``: pixel coordinates ``(u, v)`` [px], shape (..., 2), and depth
            [m], shape (...).
        """
        camera = self.world_to_camera(_check_points(points))
        depth = camera[..., 2]
        if self.projection == "pinhole":
            with np.errstate(divide="ignore", invalid="ignore"):
                x, y = camera[..., 0] / depth, camera[..., 1] / depth
        else:
            x, y = camera[..., 0], camera[..., 1]
        return np.stack([self.fx * x + self.cx, self.fy * y + self.cy], axis=-1), depth

    def deproject(self, pixels: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Pixels with depth to world points (the inverse of :meth:`project`).

        Args:
            pixels: Pixel coordinates ``(u, v)`` [px], shape (..., 2).
            depth: Depth along the optical axis [m], shape (...).

        Returns:
            World points [m], shape (..., 3).
        """
        pixels = np.asarray(pixels, dtype=float)
        depth = np.asarray(depth, dtype=float)
        if pixels.shape[-1:] != (2,) or pixels.shape[:-1] != depth.shape:
            raise ValueError(
                f"pixels must have shape (..., 2) matching depth (...), got {pixels.shape} "
                f"and {depth.shape}"
            )
        if not (np.all(np.isfinite(pixels)) and np.all(np.isfinite(depth))):
            raise ValueError("pixels and depth must be finite")
        x = (pixels[..., 0] - self.cx) / self.fx
        y = (pixels[..., 1] - self.cy) / self.fy
        if self.projection == "pinhole":
            x, y = x * depth, y * depth
        camera = np.stack([x, y, depth], axis=-1)
        return camera @ self.rotation_matrix.T + np.asarray(self.position)

    def pixel_rays(self) -> tuple[np.ndarray, np.ndarray]:
        """Origins and directions of the rays through every pixel centre, world frame.

        Returns:
            ``(origins, directions)``, each shape (height, width, 3); a ray point at depth d is
            ``origin + d * direction``.
        """
        v, u = np.mgrid[0 : self.height, 0 : self.width].astype(float)
        x = (u - self.cx) / self.fx
        y = (v - self.cy) / self.fy
        rotation = self.rotation_matrix
        if self.projection == "pinhole":
            directions = np.stack([x, y, np.ones_like(x)], axis=-1) @ rotation.T
            origins = np.broadcast_to(np.asarray(self.position), directions.shape)
        else:
            offsets = np.stack([x, y, np.zeros_like(x)], axis=-1) @ rotation.T
            origins = offsets + np.asarray(self.position)
            directions = np.broadcast_to(rotation[:, 2], origins.shape)
        return np.array(origins), np.array(directions)

    def plane_depth(self, height: float) -> np.ndarray:
        """Depth of the horizontal plane ``z = height`` at every pixel [m], shape (H, W);
        ``inf`` where the ray misses it."""
        origins, directions = self.pixel_rays()
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = (height - origins[..., 2]) / directions[..., 2]
        return np.where(np.isfinite(depth) & (depth > 0), depth, np.inf)

    def pixel_area(self, depth: np.ndarray | float) -> np.ndarray | float:
        """Area a pixel covers on a fronto-parallel surface at ``depth`` [m^2]."""
        if self.projection == "orthographic":
            return (
                np.ones_like(depth) / (self.fx * self.fy)
                if np.ndim(depth)
                else 1.0 / (self.fx * self.fy)
            )
        return np.asarray(depth, dtype=float) ** 2 / (self.fx * self.fy)


def pixel_indices(pixels: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, columns)`` of the pixels of an image of ``shape`` (H, W) nearest points
    ``(u, v)`` [px], shape (K, 2), clipped to the image: index an image with the result."""
    columns = np.clip(np.rint(pixels[:, 0]).astype(int), 0, shape[1] - 1)
    rows = np.clip(np.rint(pixels[:, 1]).astype(int), 0, shape[0] - 1)
    return rows, columns


def _check_points(points) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {points.shape}")
    return points
