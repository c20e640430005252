"""Cameras that see the robots: robot collision geometry as occluders of clothlab's renderer,
and the scene's MuJoCo cameras (top, side, a robot's head) as clothlab cameras.

The robots are drawn from their collision geometry (meshes as they are, boxes as boxes, other
primitives as their bounding boxes), which is also what the cloth collides with, so an image
shows the arm exactly where the cloth feels it. Robot pixels are reported in
``RenderOutput.occluder_mask``; cloth hidden by an arm is not in the cloth mask, as a learned
policy would see it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from clothlab.render import Camera, Occluders
from clothlab.robots.scene import ROBOT_GROUP, RobotScene

_BOX_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
# Outward-wound faces of the unit box above (two triangles per side).
_BOX_FACES = np.array(
    [
        [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
        [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],
    ]
)  # fmt: skip
LINK_COLOR = (0.62, 0.64, 0.68)
GRIPPER_COLOR = (0.18, 0.18, 0.2)


class RobotMesh:
    """The collision geometry of a scene's robots as one triangle mesh, and the table's body
    (which hides what is below the table top, a TIAGo's base say).

    Args:
        scene: The robot scene.
        hidden: Bodies whose name contains one of these strings are not drawn (the head a
            head camera sits in).
        table_color: Colour of the table's body (the appearance's background colour).
    """

    def __init__(
        self,
        scene: RobotScene,
        hidden: tuple[str, ...] = (),
        table_color: tuple[float, float, float] = (0.5, 0.5, 0.5),
    ) -> None:
        model = scene.model
        self.geoms, local, faces, colors = [], [], [], []
        offset = 0
        for geom in range(model.ngeom):
            if model.geom_contype[geom] != ROBOT_GROUP:
                continue
            if any(part in model.body(model.geom_bodyid[geom]).name for part in hidden):
                continue
            vertices, triangles = _geom_triangles(model, geom)
            body = model.body(model.geom_bodyid[geom]).name
            color = GRIPPER_COLOR if ("finger" in body or "palm" in body) else LINK_COLOR
            self.geoms.append(geom)
            local.append(vertices)
            faces.append(triangles + offset)
            colors.append(np.tile(color, (len(vertices), 1)))
            offset += len(vertices)
        self.num_marked = int(sum(len(f) for f in faces))
        # The table's body, its top 0.1 mm below the table plane so the cloth always wins.
        table = model.geom("table").id
        size = model.geom_size[table]
        top = model.geom_pos[table, 2] + size[2] - 1e-4
        self._table = np.array([0.0, 0.0, top - 0.5]) + _BOX_CORNERS * [size[0], size[1], 0.5]
        faces.append(_BOX_FACES + offset)
        colors.append(np.tile(table_color, (8, 1)))
        self._local = local
        self.triangles = np.concatenate(faces)
        self.colors = np.concatenate(colors)

    def vertices(self, data) -> np.ndarray:
        """World positions of the mesh vertices for one ``MjData`` [m], shape (V, 3)."""
        parts = []
        for geom, local in zip(self.geoms, self._local, strict=True):
            rotation = data.geom_xmat[geom].reshape(3, 3)
            parts.append(data.geom_xpos[geom] + local @ rotation.T)
        parts.append(self._table)
        return np.concatenate(parts)

    def occluders(self, datas) -> Occluders:
        """Occluders for one ``MjData`` per environment (robots marked, table not)."""
        vertices = np.stack([self.vertices(d) for d in datas])
        return Occluders(vertices, self.triangles, self.colors, self.num_marked)


def _geom_triangles(model, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices in the geom frame [m] and triangles of one geom."""
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        first, faces = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        vertices = model.mesh_vert[start : start + count].astype(float)
        return vertices, model.mesh_face[first : first + faces].astype(np.int64)
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX:
        return _BOX_CORNERS * model.geom_size[geom], _BOX_FACES.copy()
    center, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
    return center + _BOX_CORNERS * half, _BOX_FACES.copy()


def scene_camera(scene: RobotScene, name: str, data=None, width: int = 320, height: int = 240):
    """A clothlab pinhole camera at a MuJoCo camera of the scene (``"top"``, ``"side"`` or a
    robot's, e.g. TIAGo's ``"head"``), with its vertical field of view.

    Args:
        scene: The robot scene.
        name: Camera name (without the robot's prefix).
        data: ``MjData`` whose kinematics place the camera (default the scene's).
        width: Image width [px].
        height: Image height [px].
    """
    model = scene.model
    data = scene.data if data is None else data
    matches = [i for i in range(model.ncam) if model.camera(i).name.split("/")[-1] == name]
    if not matches:
        names = sorted(model.camera(i).name.split("/")[-1] for i in range(model.ncam))
        raise KeyError(f"no camera {name!r} in {scene.robot.name}; cameras: {names}")
    camera = matches[0]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    # MuJoCo cameras look along -z with y up; clothlab's (OpenCV) along +z with y down.
    rotation = data.cam_xmat[camera].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    focal = 0.5 * height / math.tan(math.radians(model.cam_fovy[camera]) / 2)
    return Camera.pinhole(width, height, focal, data.cam_xpos[camera], rotation.ravel())


class SceneRecorder:
    """Records frames of an :class:`~clothlab.robots.coupling.ArmClothScene` (environment 0)
    from some of its cameras, side by side, and writes them as a GIF.

    Args:
        scene: The coupled scene.
        cameras: Camera names (see :func:`scene_camera`; robot cameras follow the robot) or
            fixed :class:`clothlab.render.Camera` objects.
        size: Image size per camera ``(width, height)`` [px].
        every: Record every this many frames.
    """

    def __init__(self, scene, cameras=("side", "top"), size=(320, 240), every: int = 2) -> None:
        from clothlab.render import Appearance, Renderer

        self.scene, self.cameras, self.size, self.every = scene, tuple(cameras), size, int(every)
        self.appearance = Appearance.fabric("purple")
        self._mesh = [
            RobotMesh(
                scene.robot,
                hidden=("head",) if camera == "head" else (),
                table_color=self.appearance.background_color,
            )
            for camera in self.cameras
        ]
        self._renderer = Renderer
        self.frames: list[np.ndarray] = []
        self._count = 0

    def __call__(self) -> None:
        """Records the scene now if it is a recorded frame (use as ``on_frame``)."""
        self._count += 1
        if (self._count - 1) % self.every == 0:
            self.frames.append(self.snapshot())

    def snapshot(self) -> np.ndarray:
        """The cameras' RGB images side by side, shape (H, W * cameras, 3), uint8."""
        data = self.scene.datas[0]
        images = []
        for camera, mesh in zip(self.cameras, self._mesh, strict=True):
            if isinstance(camera, str):
                camera = scene_camera(self.scene.robot, camera, data, *self.size)
            renderer = self._renderer(camera, self.scene.sim.mesh, self.appearance)
            occluders = mesh.occluders([data])
            out = renderer.render(
                self.scene.sim.positions[:1], occluders=occluders, scales=self.scene.sim.scales[:1]
            )
            images.append(out.rgb[0])
        return np.concatenate(images, axis=1)

    def save_gif(self, path, speed: float = 1.0) -> None:
        """Writes the recorded frames to ``path`` (a GIF) playing at ``speed`` times real
        time."""
        import imageio.v3 as iio

        if not self.frames:
            raise ValueError("no frames recorded")
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be positive, got {speed}")
        frame_ms = 1000.0 * self.every * self.scene.sim.config.frame_dt / speed
        iio.imwrite(path, np.stack(self.frames), duration=frame_ms, loop=0)
