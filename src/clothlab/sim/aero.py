"""Aerodynamic drag on cloth triangles (compiled)."""

from __future__ import annotations

import math

import numba as nb

from clothlab.sim.collision import FASTMATH


@nb.njit(cache=True, fastmath=FASTMATH)
def apply_drag(x, v, w, triangles, air_density, drag, tangential_drag, dt, dv):
    """Adds the aerodynamic drag of each triangle (air at rest) to the velocities."""
    dv[:] = 0.0
    for t in range(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        e1x, e1y, e1z = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2]
        e2x, e2y, e2z = x[c, 0] - x[a, 0], x[c, 1] - x[a, 1], x[c, 2] - x[a, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        twice_area = math.sqrt(nx * nx + ny * ny + nz * nz)
        if twice_area < 1e-14:
            continue
        nx, ny, nz = nx / twice_area, ny / twice_area, nz / twice_area
        vx = (v[a, 0] + v[b, 0] + v[c, 0]) / 3.0
        vy = (v[a, 1] + v[b, 1] + v[c, 1]) / 3.0
        vz = (v[a, 2] + v[b, 2] + v[c, 2]) / 3.0
        vn = vx * nx + vy * ny + vz * nz
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        vt = math.sqrt(tx * tx + ty * ty + tz * tz)
        scale = 0.25 * air_density * twice_area  # 0.5 * rho * area
        fn = -scale * drag * vn * abs(vn)
        ft = -scale * tangential_drag * vt
        fx = (fn * nx + ft * tx) / 3.0
        fy = (fn * ny + ft * ty) / 3.0
        fz = (fn * nz + ft * tz) / 3.0
        for k in (a, b, c):
            dv[k, 0] += fx * w[k] * dt
            dv[k, 1] += fy * w[k] * dt
            dv[k, 2] += fz * w[k] * dt
    for i in range(x.shape[0]):
        # Drag may slow a particle down but never reverse it (explicit-drag stability).
        speed_sq = v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2
        change_sq = dv[i, 0] ** 2 + dv[i, 1] ** 2 + dv[i, 2] ** 2
        if change_sq > speed_sq and change_sq > 0.0:
            s = math.sqrt(speed_sq / change_sq)
            dv[i, 0] *= s
            dv[i, 1] *= s
            dv[i, 2] *= s
        v[i, 0] += dv[i, 0]
        v[i, 1] += dv[i, 1]
        v[i, 2] += dv[i, 2]
