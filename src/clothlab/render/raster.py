"""Z-buffer rasterizer for cloth meshes (compiled, batched over environments).

Written by hand because what we need is small and specific: RGB, depth, a cloth mask and a
per-pixel count of cloth layers (every triangle covering a pixel, visible or not), for many
environments at once, on a CPU, with no OpenGL context. Vertex positions are snapped to 1/256
of a pixel, which makes the edge functions exact, so with the top-left fill rule a pixel on an
edge shared by two triangles is counted by exactly one of them and a flat cloth counts one
layer everywhere.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_SUBPIXEL = 256.0


@nb.njit(cache=True, inline="always")
def _edge(ax, ay, bx, by, px, py):
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@nb.njit(cache=True, inline="always")
def _owns_edge(ax, ay, bx, by):
    """Top-left rule: of the two triangles sharing an edge, the one that walks it with
    ``dy > 0`` (or ``dy == 0`` and ``dx < 0``) owns pixels exactly on it."""
    dy = by - ay
    return dy > 0.0 or (dy == 0.0 and bx - ax < 0.0)


@nb.njit(cache=True)
def rasterize_env(
    camera_points,
    pixels,
    triangles,
    front_colors,
    back_colors,
    background,
    plane_depth,
    perspective,
    ambient,
    rgb,
    depth,
    mask,
    layers,
    num_cloth,
    num_marked,
    occluder_mask,
):
    """Rasterizes one environment.

    Args:
        camera_points: Vertices in the camera frame [m], shape (P, 3).
        pixels: Projected vertices ``(u, v)`` [px], shape (P, 2).
        triangles: Vertex indices, shape (T, 3).
        front_colors: Linear RGB in [0, 1] of the front side per vertex, shape (P, 3).
        back_colors: Same for the back side, shape (P, 3).
        background: Table colour, shape (3,).
        plane_depth: Table depth per pixel [m], shape (H, W).
        perspective: True for a pinhole camera.
        ambient: Fraction of light that does not depend on the surface orientation.
        rgb: Output colours, shape (H, W, 3), uint8.
        depth: Output depth [m], shape (H, W), float32.
        mask: Output cloth mask, shape (H, W), bool.
        layers: Output count of cloth layers, shape (H, W), uint8.
        num_cloth: The first ``num_cloth`` triangles are cloth; the rest are occluders (robot
            links, the table's body): they hide what is behind them but are not cloth.
        num_marked: Occluder triangles before this index mark ``occluder_mask`` (robots);
            later ones (the table's body) mark nothing.
        occluder_mask: Output occluder pixels, shape (H, W), bool.
    """
    height, width = depth.shape
    zbuffer = np.empty((height, width))
    for i in range(height):
        for j in range(width):
            zbuffer[i, j] = np.inf
            layers[i, j] = 0
            mask[i, j] = False
            occluder_mask[i, j] = False
            for k in range(3):
                rgb[i, j, k] = np.uint8(min(255.0, background[k] * 255.0 + 0.5))
    for t in range(triangles.shape[0]):
        cloth = t < num_cloth
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        za, zb, zc = camera_points[a, 2], camera_points[b, 2], camera_points[c, 2]
        if perspective and (za <= 0.0 or zb <= 0.0 or zc <= 0.0):
            continue
        ax = math.floor(pixels[a, 0] * _SUBPIXEL + 0.5) / _SUBPIXEL
        ay = math.floor(pixels[a, 1] * _SUBPIXEL + 0.5) / _SUBPIXEL
        bx = math.floor(pixels[b, 0] * _SUBPIXEL + 0.5) / _SUBPIXEL
        by = math.floor(pixels[b, 1] * _SUBPIXEL + 0.5) / _SUBPIXEL
        cx = math.floor(pixels[c, 0] * _SUBPIXEL + 0.5) / _SUBPIXEL
        cy = math.floor(pixels[c, 1] * _SUBPIXEL + 0.5) / _SUBPIXEL
        area = _edge(ax, ay, bx, by, cx, cy)
        if area == 0.0:
            continue
        if area < 0.0:  # make the screen-space winding positive; facing comes from the normal
            b, c = c, b
            bx, by, cx, cy = cx, cy, bx, by
            zb, zc = zc, zb
            area = -area
        # Facing: a front face has its normal (from the mesh winding) toward the camera.
        ta, tb, tc = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        e1x = camera_points[tb, 0] - camera_points[ta, 0]
        e1y = camera_points[tb, 1] - camera_points[ta, 1]
        e1z = camera_points[tb, 2] - camera_points[ta, 2]
        e2x = camera_points[tc, 0] - camera_points[ta, 0]
        e2y = camera_points[tc, 1] - camera_points[ta, 1]
        e2z = camera_points[tc, 2] - camera_points[ta, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        norm = math.sqrt(nx * nx + ny * ny + nz * nz)
        if norm == 0.0:
            continue
        if perspective:
            px0, py0, pz0 = camera_points[ta, 0], camera_points[ta, 1], camera_points[ta, 2]
            view = -(nx * px0 + ny * py0 + nz * pz0) / (
                norm * math.sqrt(px0 * px0 + py0 * py0 + pz0 * pz0)
            )
        else:
            view = -nz / norm
        front = view > 0.0
        shade = ambient + (1.0 - ambient) * abs(view)
        colors = front_colors if front else back_colors
        i0 = max(0, int(math.ceil(min(ay, by, cy))))
        i1 = min(height - 1, int(math.floor(max(ay, by, cy))))
        j0 = max(0, int(math.ceil(min(ax, bx, cx))))
        j1 = min(width - 1, int(math.floor(max(ax, bx, cx))))
        own_a = _owns_edge(bx, by, cx, cy)  # edge opposite vertex a
        own_b = _owns_edge(cx, cy, ax, ay)
        own_c = _owns_edge(ax, ay, bx, by)
        inv_area = 1.0 / area
        for i in range(i0, i1 + 1):
            py = float(i)
            for j in range(j0, j1 + 1):
                px = float(j)
                wa = _edge(bx, by, cx, cy, px, py)
                wb = _edge(cx, cy, ax, ay, px, py)
                wc = _edge(ax, ay, bx, by, px, py)
                if wa < 0.0 or wb < 0.0 or wc < 0.0:
                    continue
                if (
                    (wa == 0.0 and not own_a)
                    or (wb == 0.0 and not own_b)
                    or (wc == 0.0 and not own_c)
                ):
                    continue
                wa *= inv_area
                wb *= inv_area
                wc *= inv_area
                if cloth and layers[i, j] < 255:
                    layers[i, j] += 1
                if perspective:
                    z = 1.0 / (wa / za + wb / zb + wc / zc)
                else:
                    z = wa * za + wb * zb + wc * zc
                if z >= zbuffer[i, j]:
                    continue
                zbuffer[i, j] = z
                mask[i, j] = cloth
                occluder_mask[i, j] = not cloth and t < num_marked
                for k in range(3):
                    value = (wa * colors[a, k] + wb * colors[b, k] + wc * colors[c, k]) * shade
                    rgb[i, j, k] = np.uint8(min(255.0, max(0.0, value * 255.0 + 0.5)))
    for i in range(height):
        for j in range(width):
            z = zbuffer[i, j]
            if not math.isfinite(z):  # nothing drawn here: the table plane
                z = plane_depth[i, j]
            depth[i, j] = np.float32(z if math.isfinite(z) else 0.0)


@nb.njit(cache=True, parallel=True)
def rasterize_batch(
    camera_points,
    pixels,
    triangles,
    front_colors,
    back_colors,
    background,
    plane_depth,
    perspective,
    ambient,
    rgb,
    depth,
    mask,
    layers,
    num_cloth,
    num_marked,
    occluder_mask,
):
    """:func:`rasterize_env` for every environment in parallel; arrays lead with num_envs
    (``plane_depth`` too, since table heights differ)."""
    for e in nb.prange(camera_points.shape[0]):
        rasterize_env(
            camera_points[e],
            pixels[e],
            triangles,
            front_colors[e],
            back_colors[e],
            background[e],
            plane_depth[e],
            perspective,
            ambient,
            rgb[e],
            depth[e],
            mask[e],
            layers[e],
            num_cloth,
            num_marked,
            occluder_mask[e],
        )


@nb.njit(cache=True)
def rasterize_batch_serial(
    camera_points,
    pixels,
    triangles,
    front_colors,
    back_colors,
    background,
    plane_depth,
    perspective,
    ambient,
    rgb,
    depth,
    mask,
    layers,
    num_cloth,
    num_marked,
    occluder_mask,
):
    """:func:`rasterize_batch` on the calling thread (for one environment)."""
    for e in range(camera_points.shape[0]):
        rasterize_env(
            camera_points[e],
            pixels[e],
            triangles,
            front_colors[e],
            back_colors[e],
            background[e],
            plane_depth[e],
            perspective,
            ambient,
            rgb[e],
            depth[e],
            mask[e],
            layers[e],
            num_cloth,
            num_marked,
            occluder_mask[e],
        )
