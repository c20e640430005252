"""Aerodynamic forces on cloth triangles: a flat-plate model with lift (compiled).

Each triangle is a small flat plate in the relative wind ``u = v - v_air`` (``v`` the mean
velocity of its corners). With dynamic pressure ``q = rho |u|^2 / 2`` and angle of attack
``alpha`` (``sin(alpha) = |u . n| / |u|``) it feels

* a normal force ``q A C_N(alpha)`` along the plate normal, against the normal flow, with
  ``C_N(alpha) = k sin(alpha) / (1 + (k / C_90 - 1) sin(alpha))``: slope ``k`` (the
  material's ``lift_slope``) at small angles, as thin-wing theory has it, saturating at the
  broadside plate value ``C_90`` (``normal_coefficient``) at 90 degrees;
* a skin-friction force ``q A C_f`` against the tangential flow.

Because ``C_N`` grows linearly with the angle at shallow angles (not quadratically, as a
``v_n |v_n|`` drag does) a cloth moving nearly edge-on feels a force normal to its surface
that is large against the drag along it: it glides, which is what lays a flung cloth down.
A horizontal sheet falling flat reaches ``sqrt(2 m g / (rho A C_90))``.
"""

from __future__ import annotations

import math

import numba as nb

from clothlab.sim.collision import FASTMATH


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def normal_coefficient(sin_alpha, slope, broadside):
    """``C_N(alpha)`` of the module docstring [-] (0 when ``broadside`` is 0)."""
    if broadside <= 0.0:
        return 0.0
    return slope * sin_alpha / (1.0 + (slope / broadside - 1.0) * sin_alpha)


@nb.njit(cache=True, fastmath=FASTMATH)
def apply_air(
    x,
    v,
    w,
    triangles,
    air_density,
    broadside,
    slope,
    skin_friction,
    air_x,
    air_y,
    air_z,
    dt,
    dv,
):
    """Adds the aerodynamic impulse of every triangle to the velocities.

    Args:
        x: Positions [m], shape (P, 3).
        v: Velocities [m/s], shape (P, 3), modified in place.
        w: Effective inverse masses [1/kg], shape (P,).
        triangles: Mesh triangles, shape (T, 3).
        air_density: [kg/m^3].
        broadside: Normal coefficient at 90 degrees, ``C_90`` [-].
        slope: ``dC_N / dalpha`` at 0 [1/rad].
        skin_friction: Tangential coefficient ``C_f`` [-].
        air_x: Air velocity, x component [m/s] (``air_y``, ``air_z`` likewise).
        dt: Time over which the forces act [s].
        dv: Scratch, shape (P, 3).
    """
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
        ux = (v[a, 0] + v[b, 0] + v[c, 0]) / 3.0 - air_x
        uy = (v[a, 1] + v[b, 1] + v[c, 1]) / 3.0 - air_y
        uz = (v[a, 2] + v[b, 2] + v[c, 2]) / 3.0 - air_z
        speed_sq = ux * ux + uy * uy + uz * uz
        if speed_sq < 1e-20:
            continue
        speed = math.sqrt(speed_sq)
        un = ux * nx + uy * ny + uz * nz
        tx, ty, tz = ux - un * nx, uy - un * ny, uz - un * nz
        ut = math.sqrt(tx * tx + ty * ty + tz * tz)
        force_scale = 0.25 * air_density * twice_area * speed_sq  # q * area
        fn = -math.copysign(force_scale * normal_coefficient(abs(un) / speed, slope, broadside), un)
        ft = 0.0
        if ut > 0.0:
            ft = -force_scale * skin_friction / ut
        fx = (fn * nx + ft * tx) / 3.0
        fy = (fn * ny + ft * ty) / 3.0
        fz = (fn * nz + ft * tz) / 3.0
        for k in (a, b, c):
            dv[k, 0] += fx * w[k] * dt
            dv[k, 1] += fy * w[k] * dt
            dv[k, 2] += fz * w[k] * dt
    for i in range(x.shape[0]):
        # Air may slow a particle down relative to the air but never reverse it there
        # (stability of the explicit update at low mass and high speed).
        rx, ry, rz = v[i, 0] - air_x, v[i, 1] - air_y, v[i, 2] - air_z
        relative_sq = rx * rx + ry * ry + rz * rz
        change_sq = dv[i, 0] ** 2 + dv[i, 1] ** 2 + dv[i, 2] ** 2
        if change_sq > relative_sq and change_sq > 0.0:
            s = math.sqrt(relative_sq / change_sq)
            dv[i, 0] *= s
            dv[i, 1] *= s
            dv[i, 2] *= s
        v[i, 0] += dv[i, 0]
        v[i, 1] += dv[i, 1]
        v[i, 2] += dv[i, 2]
