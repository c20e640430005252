"""``clothlab measure``: the cloth metrics of a real (or rendered) top-down photo.

From an RGB image, optionally a depth map and the depth camera's intrinsics, it segments the
cloth (:func:`clothlab.perception.real.segment_cloth`: by height above the fitted table plane
with depth, by colour against the table otherwise), then reports ``coverage`` (with
``--flat-area``: the cloth's area on the table over its flat area), ``iou`` (against
``--mask``), ``rectangularity``, ``corners``, ``wrinkliness`` and ``layers`` (both need
depth), and writes an overlay PNG to look at.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from clothlab.checks import CommandConfig, require_flag, require_writable


@dataclass
class Measure(CommandConfig):
    """Measure coverage, IoU, rectangularity, corners, wrinkliness and layers of a cloth in a
    top-down photo (RGB, optionally with a depth map and its camera intrinsics)."""

    image: tyro.conf.Positional[Path]
    """The RGB image (PNG or JPEG) of the cloth on the table, seen from above."""
    depth: Path | None = None
    """Depth map aligned with the image: 16-bit PNG in mm, .npy (m, or mm if integers) or a
    text matrix; 0 or NaN = no reading. Needs --camera."""
    camera: Path | None = None
    """JSON with the depth camera's pinhole intrinsics in pixels: fx, fy, cx, cy (or K)."""
    mask: Path | None = None
    """A ground-truth cloth mask (white = cloth) for the IoU."""
    flat_area: float | None = None
    """Area of the cloth when flat [m^2], for the coverage (needs --depth and --camera, or
    --pixel-size)."""
    pixel_size: float | None = None
    """Side of a pixel on the table [m], for the area without depth (an orthographic view)."""
    thickness: float = 0.002
    """Thickness of one cloth layer [m], for the layer map."""
    depth_scale: float | None = None
    """Metres per stored depth unit (default: mm for integer files, m for float files)."""
    overlay: Path | None = None
    """Where the overlay PNG goes (default: <image>_measure.png in the current folder)."""
    json: str | None = None
    """Write the results as JSON to this path, or '-' for standard output."""

    def validate(self) -> None:
        for flag, path in (("image", self.image), ("depth", self.depth), ("mask", self.mask)):
            if path is not None and not Path(path).is_file():
                raise FileNotFoundError(f"--{flag} {path} does not exist")
        if self.camera is not None and not Path(self.camera).is_file():
            raise FileNotFoundError(f"--camera {self.camera} does not exist")
        require_flag(
            "camera",
            self.depth is None or self.camera is not None,
            "is needed with --depth (the depth camera's intrinsics)",
            self.camera,
        )
        for flag, value in (("flat-area", self.flat_area), ("pixel-size", self.pixel_size)):
            require_flag(flag, value is None or value > 0, "must be positive", value)
        require_flag("thickness", self.thickness > 0, "must be positive", self.thickness)
        require_writable("json", self.json)
        require_writable("overlay", self.overlay)


def measure(args: Measure) -> dict:
    """Measures one image; returns the JSON-ready results (and writes the overlay)."""
    from clothlab.metrics import iou, layer_statistics, load_mask, mask_corners, rectangularity
    from clothlab.metrics.io import _read, load_depth, load_intrinsics
    from clothlab.metrics.surface import wrinkliness
    from clothlab.perception import count_markers
    from clothlab.perception.real import (
        fit_table_plane,
        height_above_table,
        layers_from_height,
        segment_cloth,
        table_pixel_area,
    )

    rgb = _read(args.image)
    if rgb.ndim == 2:
        rgb = np.repeat(rgb[..., None], 3, axis=2)
    rgb = np.ascontiguousarray(rgb[..., :3]).astype(np.uint8)
    height, width = rgb.shape[:2]
    results: dict = {"image": str(args.image), "size": [width, height]}
    depth = camera = plane = None
    if args.depth is not None:
        depth = load_depth(args.depth, args.depth_scale)
        if depth.shape != (height, width):
            raise ValueError(
                f"--depth {args.depth} is {depth.shape[1]}x{depth.shape[0]} px but --image is "
                f"{width}x{height}; give a depth map aligned with the image"
            )
        camera = load_intrinsics(args.camera, width, height)
        plane = fit_table_plane(depth, camera)
        results["depth_missing_fraction"] = float(np.mean(~np.isfinite(depth)))
        results["table_plane"] = {
            "normal": plane.normal.round(6).tolist(),
            "offset_m": round(plane.offset, 6),
            "residual_m": plane.residual,
            "inliers": plane.inliers,
        }
    mask = segment_cloth(rgb, depth=depth, camera=camera, plane=plane)
    results["segmentation"] = "height above the table plane" if depth is not None else "colour"
    results["mask_pixels"] = int(mask.sum())
    area = None
    if plane is not None:
        area = float(np.where(mask, table_pixel_area(camera, plane), 0.0).sum())
    elif args.pixel_size is not None:
        area = float(mask.sum()) * args.pixel_size**2
    results["area_m2"] = area
    results["coverage"] = area / args.flat_area if area is not None and args.flat_area else None
    if args.mask is not None:
        truth = load_mask(args.mask)
        if truth.shape != mask.shape:
            raise ValueError(f"--mask {args.mask} is {truth.shape}, the image {mask.shape}")
        results["iou"] = float(iou(mask, truth))
    else:
        results["iou"] = None
    results["rectangularity"] = rectangularity(mask)
    corners = mask_corners(mask, 4)
    results["corners"] = corners.round(1).tolist()
    layers = None
    if depth is not None:
        surface = height_above_table(depth, camera, plane)
        results["wrinkliness"] = wrinkliness(depth, mask)
        layers = layers_from_height(surface, mask, args.thickness)
        results["layers"] = layer_statistics(layers, mask)
    else:
        results["wrinkliness"] = None
        results["layers"] = None
    results["markers"] = count_markers(rgb)
    overlay = args.overlay or Path(f"{Path(args.image).stem}_measure.png")
    write_overlay(overlay, rgb, mask, corners, results)
    results["overlay"] = str(overlay)
    return results


def write_overlay(path: Path, rgb: np.ndarray, mask: np.ndarray, corners, results) -> None:
    """The image with the cloth mask tinted, its outline, corners and the figures."""
    import cv2
    import imageio.v3 as iio

    image = rgb.astype(np.float64)
    image[mask] = 0.6 * image[mask] + 0.4 * np.array([40.0, 200.0, 60.0])
    image = image.astype(np.uint8)
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(image, contours, -1, (255, 255, 0), max(1, rgb.shape[0] // 200))
    radius = max(3, rgb.shape[0] // 80)
    for u, v in corners:
        cv2.circle(image, (int(round(u)), int(round(v))), radius, (230, 30, 30), -1)
    lines = [
        f"coverage {results['coverage']:.3f}" if results["coverage"] is not None else None,
        f"IoU {results['iou']:.3f}" if results["iou"] is not None else None,
        f"rectangularity {results['rectangularity']:.3f}",
    ]
    scale = max(0.5, rgb.shape[0] / 500)
    for k, text in enumerate(t for t in lines if t):
        origin = (8, int((k + 1) * 22 * scale) + 4)
        cv2.putText(image, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale, (0, 0, 0), 3)
        cv2.putText(image, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale, (255, 255, 255), 1)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, image)


def run_measure(args: Measure) -> dict:
    """``clothlab measure``: measures, prints a summary, writes the JSON."""
    from rich.console import Console

    from clothlab.serialization import write_results

    results = measure(args)
    console = Console(stderr=args.json == "-")
    for key in ("coverage", "iou", "rectangularity", "wrinkliness", "area_m2"):
        value = results[key]
        console.print(f"{key:>15}: {'-' if value is None else f'{value:.4f}'}")
    if results["layers"] is not None:
        console.print(f"{'mean layers':>15}: {results['layers']['mean_layers']:.2f}")
    markers = results["markers"] or "no markers"
    console.print(f"{'corners':>15}: {len(results['corners'])}; corner markers: {markers}")
    console.print(f"wrote {results['overlay']}")
    write_results(results, args.json, console)
    return results
