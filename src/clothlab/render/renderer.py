"""Batched RGB-D rendering of cloth on a table, with colour and texture randomization."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from clothlab.cloth.mesh import ClothMesh
from clothlab.render.camera import Camera
from clothlab.render.raster import rasterize_batch, rasterize_batch_serial

Texture = Literal["none", "stripes", "checker"]


@dataclass(frozen=True)
class Appearance:
    """Colours of a cloth and its table, linear RGB in [0, 1].

    Attributes:
        front_color: Colour of the front (the side facing up when the cloth lies flat).
        back_color: Colour of the back.
        background_color: Colour of the table.
        texture: Pattern modulating both sides, in the cloth's own coordinates.
        texture_period: Period of the pattern [m].
        texture_contrast: How much the pattern darkens the colour, in [0, 1].
        markers: Paint colour marks on the corners and the outline (``render.markers``).
    """

    front_color: tuple[float, float, float] = (0.85, 0.32, 0.25)
    back_color: tuple[float, float, float] = (0.25, 0.45, 0.80)
    background_color: tuple[float, float, float] = (0.55, 0.55, 0.52)
    texture: Texture = "none"
    texture_period: float = 0.05
    texture_contrast: float = 0.3
    markers: bool = False

    @classmethod
    def fabric(cls, color: str, markers: bool = True) -> Appearance:
        """A fabric of one of seed 002's colours (``"white"``, ``"purple"``, ``"yellow"``),
        the same on both sides, marked by default."""
        from clothlab.render.markers import FABRIC_COLORS

        if color not in FABRIC_COLORS:
            raise ValueError(f"unknown fabric colour {color!r}; choose from {list(FABRIC_COLORS)}")
        rgb = FABRIC_COLORS[color]
        return cls(front_color=rgb, back_color=rgb, markers=markers)

    def __post_init__(self) -> None:
        for name in ("front_color", "back_color", "background_color"):
            color = getattr(self, name)
            if len(color) != 3 or not all(0.0 <= c <= 1.0 for c in color):
                raise ValueError(f"{name} must be three numbers in [0, 1], got {color!r}")
        if self.texture not in ("none", "stripes", "checker"):
            raise ValueError(
                f"texture must be 'none', 'stripes' or 'checker', got {self.texture!r}"
            )
        if not self.texture_period > 0:
            raise ValueError("texture_period must be positive")
        if not 0.0 <= self.texture_contrast <= 1.0:
            raise ValueError("texture_contrast must lie in [0, 1]")

    @classmethod
    def random(cls, rng: np.random.Generator) -> Appearance:
        """A random appearance for domain randomization: random colours and pattern."""

        def color(low: float, high: float) -> tuple[float, float, float]:
            return tuple(float(c) for c in rng.uniform(low, high, 3))

        return cls(
            front_color=color(0.15, 1.0),
            back_color=color(0.15, 1.0),
            background_color=color(0.1, 0.6),
            texture=str(rng.choice(["none", "stripes", "checker"])),
            texture_period=float(rng.uniform(0.02, 0.1)),
            texture_contrast=float(rng.uniform(0.0, 0.5)),
        )


@dataclass(frozen=True, eq=False)
class RenderOutput:
    """Images of a batch of environments.

    Attributes:
        rgb: Colour images, shape (num_envs, H, W, 3), uint8.
        depth: Depth along the optical axis [m], shape (num_envs, H, W), float32; the table
            where there is no cloth, 0 where a ray hits nothing.
        mask: Cloth pixels, shape (num_envs, H, W), bool.
        layers: Number of cloth layers along each pixel's ray, shape (num_envs, H, W), uint8.
        occluder_mask: Pixels where an occluder (a robot link) is the nearest surface, shape
            (num_envs, H, W), bool; all False without occluders.
    """

    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    layers: np.ndarray
    occluder_mask: np.ndarray


@dataclass(frozen=True, eq=False)
class Occluders:
    """Opaque triangles drawn with the cloth (robot links): they hide the cloth behind them.

    Attributes:
        vertices: World positions [m], shape (num_envs, V, 3).
        triangles: Vertex indices, shape (T, 3).
        colors: Linear RGB in [0, 1] per vertex, shape (num_envs, V, 3) or (V, 3).
        num_marked: The first ``num_marked`` triangles are reported in
            ``RenderOutput.occluder_mask`` (robots); the rest only hide what is behind them
            (the table's body, which hides a robot's base below the table top). ``None``: all.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    colors: np.ndarray
    num_marked: int | None = None


class Renderer:
    """Renders one cloth mesh in many environments through one camera.

    Args:
        camera: The camera.
        mesh: The cloth mesh (its triangles and rest shape, for textures).
        appearance: One appearance for all environments or one per environment.
        ambient: Fraction of light independent of surface orientation, in [0, 1].
    """

    def __init__(
        self,
        camera: Camera,
        mesh: ClothMesh,
        appearance: Appearance | Sequence[Appearance] = Appearance(),
        ambient: float = 0.45,
    ) -> None:
        if not 0.0 <= ambient <= 1.0:
            raise ValueError(f"ambient must lie in [0, 1], got {ambient}")
        self.camera = camera
        self.mesh = mesh
        self.ambient = float(ambient)
        self._appearances: tuple[Appearance, ...] = (
            (appearance,) if isinstance(appearance, Appearance) else tuple(appearance)
        )
        self._plane_cache: dict[float, np.ndarray] = {}

    def vertex_colors(self, appearance: Appearance, scale: float = 1.0):
        """Per-vertex front and back colours, each shape (num_particles, 3)."""
        uv = self.mesh.rest_positions * scale
        pattern = np.ones(len(uv))
        if appearance.texture != "none":
            phase = np.floor(uv / appearance.texture_period).astype(np.int64)
            if appearance.texture == "stripes":
                dark = phase[:, 0] % 2 == 1
            else:
                dark = (phase[:, 0] + phase[:, 1]) % 2 == 1
            pattern = np.where(dark, 1.0 - appearance.texture_contrast, 1.0)
        front = pattern[:, None] * np.asarray(appearance.front_color)[None]
        back = pattern[:, None] * np.asarray(appearance.back_color)[None]
        if appearance.markers:
            from clothlab.render.markers import marker_labels, paint_markers

            labels = marker_labels(self.mesh)
            front, back = paint_markers(front, labels), paint_markers(back, labels)
        return front, back

    def render(
        self,
        positions: np.ndarray,
        table_heights: np.ndarray | float = 0.0,
        *,
        scales: np.ndarray | None = None,
        front_colors: np.ndarray | None = None,
        occluders: Occluders | None = None,
    ) -> RenderOutput:
        """Renders every environment.

        Args:
            positions: Particle positions [m], shape (num_envs, num_particles, 3).
            table_heights: Table height per environment [m], scalar or shape (num_envs,).
            scales: Cloth size factor per environment (scales the texture), shape (num_envs,).
            front_colors: Optional per-vertex front colours overriding the appearance,
                shape (num_envs, num_particles, 3), in [0, 1] (e.g. marked corners).
            occluders: Robot links or other opaque geometry drawn with the cloth.

        Returns:
            The images.
        """
        positions = np.asarray(positions, dtype=float)
        num_envs = positions.shape[0] if positions.ndim == 3 else -1
        if positions.ndim != 3 or positions.shape[1:] != (self.mesh.num_particles, 3):
            raise ValueError(
                f"positions must have shape (num_envs, {self.mesh.num_particles}, 3), "
                f"got {positions.shape}"
            )
        if not np.all(np.isfinite(positions)):
            raise ValueError("positions contain NaN or infinite values")
        heights = np.broadcast_to(np.asarray(table_heights, dtype=float), (num_envs,))
        scales = np.ones(num_envs) if scales is None else np.broadcast_to(scales, (num_envs,))
        appearances = self._per_env(num_envs)
        front = np.empty((num_envs, self.mesh.num_particles, 3))
        back = np.empty_like(front)
        for e, appearance in enumerate(appearances):
            front[e], back[e] = self.vertex_colors(appearance, float(scales[e]))
        if front_colors is not None:
            front_colors = np.asarray(front_colors, dtype=float)
            if front_colors.shape != front.shape:
                raise ValueError(
                    f"front_colors must have shape {front.shape}, got {front_colors.shape}"
                )
            front = np.clip(front_colors, 0.0, 1.0)
        background = np.array([a.background_color for a in appearances], dtype=float)
        plane = np.stack([self._plane_depth(float(h)) for h in heights])
        triangles = self.mesh.triangles
        num_marked = len(triangles)
        if occluders is not None:
            marked = occluders.num_marked
            num_marked += len(occluders.triangles) if marked is None else int(marked)
            positions, triangles, front, back = _with_occluders(
                positions, triangles, front, back, occluders
            )
        camera_points = self.camera.world_to_camera(positions)
        pixels, _ = self.camera.project(positions)
        h, w = self.camera.height, self.camera.width
        out = RenderOutput(
            rgb=np.empty((num_envs, h, w, 3), dtype=np.uint8),
            depth=np.empty((num_envs, h, w), dtype=np.float32),
            mask=np.empty((num_envs, h, w), dtype=bool),
            layers=np.empty((num_envs, h, w), dtype=np.uint8),
            occluder_mask=np.empty((num_envs, h, w), dtype=bool),
        )
        kernel = rasterize_batch if num_envs > 1 else rasterize_batch_serial
        kernel(
            np.ascontiguousarray(camera_points),
            np.ascontiguousarray(pixels),
            np.ascontiguousarray(triangles),
            np.ascontiguousarray(front),
            np.ascontiguousarray(back),
            background,
            plane,
            self.camera.projection == "pinhole",
            self.ambient,
            out.rgb,
            out.depth,
            out.mask,
            out.layers,
            len(self.mesh.triangles),
            num_marked,
            out.occluder_mask,
        )
        return out

    def _per_env(self, num_envs: int) -> tuple[Appearance, ...]:
        if len(self._appearances) == 1:
            return self._appearances * num_envs
        if len(self._appearances) != num_envs:
            raise ValueError(
                f"renderer has {len(self._appearances)} appearances for {num_envs} environments"
            )
        return self._appearances

    def _plane_depth(self, height: float) -> np.ndarray:
        if height not in self._plane_cache:
            self._plane_cache[height] = self.camera.plane_depth(height)
        return self._plane_cache[height]


def _with_occluders(positions, triangles, front, back, occluders: Occluders):
    """Cloth and occluder vertices, triangles and colours in one mesh (occluders last)."""
    vertices = np.asarray(occluders.vertices, dtype=float)
    num_envs = positions.shape[0]
    if vertices.ndim != 3 or vertices.shape[0] != num_envs or vertices.shape[2] != 3:
        raise ValueError(
            f"occluder vertices must have shape ({num_envs}, V, 3), got {vertices.shape}"
        )
    if not np.all(np.isfinite(vertices)):
        raise ValueError("occluder vertices contain NaN or infinite values")
    faces = np.asarray(occluders.triangles)
    if (
        faces.ndim != 2
        or faces.shape[1] != 3
        or (faces.size and (faces.min() < 0 or faces.max() >= vertices.shape[1]))
    ):
        raise ValueError("occluder triangles must have shape (T, 3) and index the vertices")
    colors = np.broadcast_to(np.asarray(occluders.colors, dtype=float), vertices.shape)
    combined = np.concatenate([triangles, faces.astype(triangles.dtype) + positions.shape[1]])
    return (
        np.concatenate([positions, vertices], axis=1),
        combined,
        np.concatenate([front, colors], axis=1),
        np.concatenate([back, colors], axis=1),
    )
