"""The simulated work cell of seed 003's towel pipeline: one towel, two grippers, a top-down
RGB-D camera 1.2 m above the table and a side depth camera (seed ``003_6657a2c65b0f0622.txt``,
"Hardware").

Gripper 0 carries the tactile fingertips (:mod:`clothlab.render.tactile`): it makes the
highest-point grasp and the tracing. Gripper 1 makes the lowest-point grasp and holds the
corner while gripper 0 traces. Both are the simulator's floating grippers: the seed's arms are
90 cm apart and its motions are shaped by their reach, which floating grippers do not have.
The robot layer's arms can take over for the stages on the table
(:class:`clothlab.pipeline.towel_arms.ArmTowelCell`, the same methods); in the air the
pipeline's motions leave their reach.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from clothlab.checks import require_range
from clothlab.cloth.towels import Towel
from clothlab.metrics import corner_visibility, exact_coverage
from clothlab.primitives.execute import follow
from clothlab.primitives.trajectory import minimum_jerk
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim, GripperSpec

#: Height of the top-down camera above the table [m] (the seed: 120 cm).
TOP_CAMERA_HEIGHT = 1.2
#: Side of the table area the top camera sees [m].
TOP_VIEW_EXTENT = 1.3
#: Where the towel hangs while it is held up: above the table's centre [m] (x, y).
HANG_XY = (0.0, 0.0)
#: Height at which a gripper holds a towel up [m]: the largest towel's diagonal (1.25 m) and
#: 15 cm to spare, the same for every towel (a robot does not know which towel it holds).
HANG_HEIGHT = 1.4
#: The side camera's distance from the hanging towel [m].
SIDE_DISTANCE = 1.8
#: Reach of the grippers' fingertips [m]: about a vertex spacing of the pipeline's meshes.
GRIP_RADIUS = 0.02
#: A corner grasp that closes on nothing is tried once more on the cloth seen this near [m].
REGRASP_REACH = 0.04
#: Where an idle gripper waits, out of the way [m].
PARKED = (np.array([0.9, 0.9, 1.0]), np.array([-0.9, 0.9, 1.0]))


def top_camera(resolution: int = 256) -> Camera:
    """The top-down pinhole camera 1.2 m above the table's centre."""
    return Camera.top_down(
        resolution=resolution,
        extent=TOP_VIEW_EXTENT,
        height=TOP_CAMERA_HEIGHT,
        projection="pinhole",
    )


def side_camera(hang_height: float, resolution: int = 192) -> Camera:
    """A depth camera :data:`SIDE_DISTANCE` in front of the hanging towel (looking along +y),
    mounted vertically at half the hang height, seeing 2 m top to bottom."""
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    position = (HANG_XY[0], HANG_XY[1] - SIDE_DISTANCE, 0.5 * hang_height)
    focal = resolution / 2.0 * SIDE_DISTANCE
    return Camera.pinhole(resolution, resolution, focal, position, tuple(rotation.ravel()))


@dataclass
class TowelCell:
    """One towel in the work cell, and the helpers every stage uses.

    Attributes:
        towel: The towel.
        sim: Its simulator (one environment, two grippers).
        hang_height: Height at which a gripper holds the towel up [m] (:data:`HANG_HEIGHT`).
        on_frame: Called after every simulated frame (recording a video).
        frames: Frames simulated so far.
    """

    towel: Towel
    sim: ClothSim
    hang_height: float
    on_frame: Callable[[], None] | None = None
    frames: int = 0
    _renderers: dict = field(default_factory=dict)

    @classmethod
    def create(
        cls,
        towel: Towel,
        positions: np.ndarray,
        spacing: float,
        hang_height: float = HANG_HEIGHT,
    ) -> TowelCell:
        """A cell with the towel at ``positions`` [m], shape (P, 3), on a mesh of
        ``spacing`` [m], held up at ``hang_height`` [m] (0.5-2 m above the table)."""
        require_range("hang_height", hang_height, 0.5, 2.0, "[m]")
        grippers = [GripperSpec(radius=GRIP_RADIUS), GripperSpec(radius=GRIP_RADIUS)]
        sim = ClothSim(towel.spec(spacing), grippers=grippers)
        sim.reset(np.asarray(positions, dtype=float)[None])
        cell = cls(towel, sim, float(hang_height))
        cell.park(0)
        cell.park(1)
        return cell

    # -------------------------------------------------------------------- sensing
    @property
    def positions(self) -> np.ndarray:
        """Particle positions [m], shape (P, 3)."""
        return self.sim.positions[0]

    def coverage(self) -> float:
        """Exact top-down area over the flat area [-]."""
        mesh = self.sim.mesh
        return float(exact_coverage(self.positions, mesh.triangles, mesh.area))

    def renderer(self, name: str) -> Renderer:
        """The ``"top"`` or ``"side"`` camera's renderer."""
        if name not in self._renderers:
            camera = top_camera() if name == "top" else side_camera(self.hang_height)
            self._renderers[name] = Renderer(camera, self.sim.mesh)
        return self._renderers[name]

    def look(self, name: str):
        """What camera ``name`` sees now (:class:`clothlab.render.RenderOutput`, one env)."""
        return self.renderer(name).render(self.sim.positions)

    def cloth_points(self, name: str) -> np.ndarray:
        """The cloth surface camera ``name`` sees, as world points [m], shape (N, 3)."""
        output = self.look(name)
        camera = self.renderer(name).camera
        rows, columns = np.nonzero(output.mask[0] & (output.depth[0] > 0))
        pixels = np.column_stack([columns, rows]).astype(float)
        return camera.deproject(pixels, output.depth[0][rows, columns].astype(float))

    def visible_corners(self, corner_particles: np.ndarray) -> np.ndarray:
        """Whether the top camera sees each given particle, shape (K,)."""
        output = self.look("top")
        _, seen = corner_visibility(
            self.positions[np.asarray(corner_particles)],
            self.renderer("top").camera,
            output.depth[0],
            0.01,
        )
        return seen

    # -------------------------------------------------------------------- motion
    def step(self, frames: int = 1) -> None:
        """Simulates ``frames`` frames with the grippers still."""
        for _ in range(int(frames)):
            self.sim.step(1)
            self.frames += 1
            if self.on_frame is not None:
                self.on_frame()

    def settle(self, seconds: float) -> None:
        """Lets the towel settle for ``seconds`` [s]."""
        self.step(self.frames_for(seconds))

    def frames_for(self, seconds: float) -> int:
        """Frames of ``seconds`` [s], at least 1."""
        return max(1, int(round(seconds / self.sim.config.frame_dt)))

    def gripper_positions(self) -> np.ndarray:
        """Where grippers 0 and 1 are [m], shape (2, 3)."""
        return self.sim.gripper_positions[0].copy()

    def move(self, grippers: list[int], targets: np.ndarray, seconds: float) -> None:
        """Minimum-jerk moves of ``grippers`` to ``targets`` [m], shape (len(grippers), 3)."""
        start = self.sim.gripper_positions[:, grippers]
        path = minimum_jerk(start, np.asarray(targets, dtype=float)[None], self.frames_for(seconds))
        follow(self.sim, path, grippers, on_frame=self._count)

    def reach_share(self, path: np.ndarray, grippers: tuple[int, int] = (1, 0)) -> float:
        """The share of the waypoints [m], shape (frames, 2, 3), of ``grippers`` they can
        reach: 1 for floating grippers."""
        return 1.0

    def follow(self, path: np.ndarray, grippers: list[int]) -> None:
        """Moves ``grippers`` through one waypoint per frame [m], shape
        (frames, len(grippers), 3)."""
        follow(self.sim, np.asarray(path, dtype=float)[:, None], grippers, on_frame=self._count)

    def _count(self) -> None:
        self.frames += 1
        if self.on_frame is not None:
            self.on_frame()

    def teleport(self, gripper: int, position) -> None:
        """Places an open gripper at ``position`` [m]."""
        positions = self.sim.gripper_positions
        positions[0, gripper] = position
        self.sim.teleport_grippers(positions)

    def open(self, gripper: int) -> None:
        """Opens a gripper where it is (it lets go of what it holds)."""
        self.sim.open_grippers([gripper])

    def park(self, gripper: int) -> None:
        """Opens a gripper and puts it out of the way."""
        self.open(gripper)
        self.teleport(gripper, PARKED[gripper])

    def grasp(
        self,
        gripper: int,
        point,
        approach=(0.0, 0.0, -1.0),
        depth: float = 0.05,
        layers: int | None = None,
    ) -> int:
        """Brings an open gripper to ``point`` [m] along ``approach`` (from ``depth`` back)
        and closes it there as a top-layer pinch (of ``layers`` layers; default: the
        gripper's own); the particles grasped (0 for a miss)."""
        point = np.asarray(point, dtype=float)
        approach = np.asarray(approach, dtype=float) / np.linalg.norm(approach)
        self.teleport(gripper, point - depth * approach)
        self.move([gripper], point[None], 0.3)
        return int(self.sim.close_grippers([gripper], layers=layers)[0, gripper])

    def jaw_grasp(self, gripper: int, point, approach, past: float = 0.02) -> int:
        """Closes an open gripper's jaws around ``point`` [m], reached along ``approach``:
        it holds the free particles within :data:`GRIP_RADIUS` of the segment its fingers
        swept, from 5 cm back to ``past`` [m] beyond the point (a side grasp of a hanging
        tip, which a top-layer pinch at the seen surface point can miss by a vertex
        spacing). The approach itself is not simulated: a moving hanging towel would swing
        away from the point seen. The particles grasped."""
        from clothlab.tasks.unfold_air_procedure import capsule_grasp

        approach = np.asarray(approach, dtype=float) / np.linalg.norm(approach)
        tip = np.asarray(point, dtype=float) + past * approach
        counts = capsule_grasp(
            self.sim, gripper, tip[None], approach, 0.05 + past, GRIP_RADIUS, np.array([True])
        )
        return int(counts[0])

    def grasp_pair(
        self,
        points: np.ndarray,
        inset: float,
        layers: int = 1,
        reaches: tuple[float, float] = (REGRASP_REACH, REGRASP_REACH),
    ) -> list[int]:
        """Top-down grasps of gripper 1 and gripper 0 at table points ``points`` (2, 2) [m]
        moved ``inset`` [m] towards each other, on the cloth surface there; the particles
        each took. A grasp that closes on nothing is tried once more within its ``reaches``
        [m] (:meth:`regrasp_on_cloth`). Both grippers are parked again if either closed on
        nothing."""
        inward = points[::-1] - points
        inward /= np.maximum(np.linalg.norm(inward, axis=1, keepdims=True), 1e-9)
        targets = points + inset * inward
        heights = self.sim.surface_height(targets[None], 0.02)[0]
        counts = []
        for gripper, target, height, reach in zip((1, 0), targets, heights, reaches, strict=True):
            count = self.grasp(gripper, [*target, height], layers=layers)
            counts.append(count or self.regrasp_on_cloth(gripper, target, layers, reach))
        if min(counts) == 0:
            self.park(0)
            self.park(1)
        return counts

    def regrasp_on_cloth(
        self, gripper: int, point: np.ndarray, layers: int = 1, reach: float = REGRASP_REACH
    ) -> int:
        """After a top-down grasp at table point ``point`` [m] ``(x, y)`` closed on nothing
        (a corner detected a little off the towel), one more at the nearest cloth the top
        camera sees within ``reach`` [m], 1 cm in from where it begins; the particles grasped
        (0: no cloth seen there, or a miss again). A gripper's width tells a real robot it
        closed on nothing."""
        self.sim.open_grippers([gripper])
        seen = self.cloth_points("top")[:, :2]
        point = np.asarray(point, dtype=float)[:2]
        if len(seen) == 0:
            return 0
        distance = np.linalg.norm(seen - point, axis=1)
        nearest = int(np.argmin(distance))
        if not 1e-3 < distance[nearest] <= reach:  # on the cloth already, or none near
            return 0
        target = seen[nearest] + 0.01 * (seen[nearest] - point) / distance[nearest]
        height = float(self.sim.surface_height(target[None, None], 0.02)[0, 0])
        return self.grasp(gripper, [*target, height], layers=layers)

    def held(self, gripper: int) -> np.ndarray:
        """Particles gripper ``gripper`` holds."""
        return np.nonzero(self.sim.attachments[0] == gripper)[0]

    @property
    def diverged(self) -> bool:
        return bool(self.sim.diverged[0])
