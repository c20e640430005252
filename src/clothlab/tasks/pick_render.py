"""Pictures of the picking scene with clothlab's CPU rasterizer (no OpenGL needed): the Panda,
the object and the belt drawn from their collision geometry as occluders, or the textile
task's cloth.

The camera is the seed's (``004_4cf5b7ae640a24f4.txt``, 3.3.2): in front of the workspace,
87 degree field of view, 224 x 224 pixels. The rasterizer draws a cloth plus occluders; the rigid
tasks' cloth is a 2 x 2 particle patch parked under the table, where the table hides it.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from clothlab.render import Camera, Occluders, Renderer

#: The seed's camera: 224 px, 87 degrees, in front of the workspace (robot at -y).
IMAGE_SIZE = 224
FIELD_OF_VIEW = 87.0
CAMERA_POSITION = (0.0, 0.55, 0.35)
OBJECT_COLOR, BELT_COLOR, TABLE_COLOR = (0.95, 0.75, 0.1), (0.12, 0.12, 0.12), (0.55, 0.45, 0.35)
LINK_COLOR, HAND_COLOR = (0.85, 0.85, 0.88), (0.25, 0.25, 0.28)


def pick_camera(size: int = IMAGE_SIZE, offset=(0.0, 0.0, 0.0)) -> Camera:
    """The seed's front camera, looking at the workspace centre from +y, slightly down;
    ``offset`` [m] displaces it (a miscalibrated mount: same orientation)."""
    target = np.array([0.0, 0.0, 0.05])
    position = np.array(CAMERA_POSITION)
    forward = (target - position) / np.linalg.norm(target - position)
    position = position + np.asarray(offset, dtype=float)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.stack([right, down, forward], axis=1)  # world from camera (x right, y down)
    focal = (size / 2) / np.tan(np.radians(FIELD_OF_VIEW) / 2)
    return Camera.pinhole(size, size, focal, tuple(position), tuple(rotation.ravel()))


@cache
def _hidden_patch():
    from clothlab.cloth import ClothSpec, Rectangle, build_mesh

    return build_mesh(ClothSpec(Rectangle(0.01, 0.01, (2, 2)), name="hidden"))


def _geometry(model) -> tuple[list[int], list[np.ndarray], np.ndarray, np.ndarray]:
    from clothlab.robots.render import _BOX_CORNERS, _BOX_FACES, _geom_triangles

    geoms, local, faces, colors = [], [], [], []
    offset = 0
    for geom in range(model.ngeom):
        body = model.body(model.geom_bodyid[geom]).name
        if body == "world" or body == "obstacles":
            continue
        vertices, triangles = _geom_triangles(model, geom)
        if body == "object":
            color = OBJECT_COLOR
        elif body == "belt":
            color = BELT_COLOR
        else:
            color = HAND_COLOR if ("finger" in body or "hand" in body) else LINK_COLOR
        geoms.append(geom)
        local.append(vertices)
        faces.append(triangles + offset)
        colors.append(np.tile(color, (len(vertices), 1)))
        offset += len(vertices)
    table = np.array([0.0, 0.0, -0.5001]) + _BOX_CORNERS * [0.8, 0.6, 0.5]
    local.append(table)
    faces.append(_BOX_FACES + offset)
    colors.append(np.tile(TABLE_COLOR, (8, 1)))
    return geoms, local, np.concatenate(faces), np.concatenate(colors)


def render_pick(task, env: int, size: int = IMAGE_SIZE, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """RGB image of one environment of a picking task, shape (size, size, 3), uint8: the
    rigid tasks' object, or the textile task's cloth (its ``sim``)."""
    model, data = task.models[env], task.datas[env]
    geoms, local, triangles, colors = _geometry(model)
    parts = [
        data.geom_xpos[g] + v @ data.geom_xmat[g].reshape(3, 3).T
        for g, v in zip(geoms, local[:-1], strict=True)
    ]
    parts.append(local[-1])
    occluders = Occluders(np.concatenate(parts)[None], triangles, colors, len(triangles) - 12)
    cloth = getattr(task, "sim", None)
    if cloth is not None:
        mesh, positions = cloth.mesh, cloth.positions[env : env + 1]
    else:
        mesh = _hidden_patch()
        flat = mesh.rest_positions
        positions = np.concatenate([flat, np.full((len(flat), 1), -0.3)], axis=1)[None]
    renderer = Renderer(pick_camera(size, offset), mesh)
    return renderer.render(positions, table_heights=-0.3, occluders=occluders).rgb[0]
