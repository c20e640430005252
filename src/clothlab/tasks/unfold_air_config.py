"""Settings of ``clothlab/UnfoldAir-v0``: the items, the cameras, the protocol's numbers and the
grasp-pose action (seed ``000_d62a6d0bedc103ee.txt``, "Picking up and unfolding in the air";
protocol: ``../shared/specs/icra2024-unfolding.md``).

World frame: the table top is ``z = 0``; the cloth is lifted to the hang pose
:data:`HANG_POSE` above it. The front camera stands on the ``+x`` side looking along ``-x`` at
the hanging cloth (its image's right is world ``+y``, its down is world ``-z``); the side depth
camera looks along ``+y``; a top-down depth camera finds the highest point on the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clothlab.cloth import ClothSpec, Material
from clothlab.cloth.shapes import tshirt
from clothlab.cloth.spec import MATERIALS, Rectangle
from clothlab.render import Camera
from clothlab.sim import SimConfig

#: Where the cloth hangs from the holding gripper [m] (ICRA 2024: (0, 0, 0.9)).
HANG_POSE = (0.0, 0.0, 0.9)
#: Highest-point search box on the table [m]: x, y, z ranges (ICRA 2024).
HIGHEST_BOX = ((-0.55, 0.55), (-0.25, 0.25), (0.01, 0.2))
#: Lowest-point search box of the hanging cloth [m] (ICRA 2024).
LOWEST_BOX = ((-0.2, 0.2), (-0.2, 0.2), (0.2, 0.8))
#: The top-down grasp goes this far below the highest point, never below 1 cm [m] (ICRA 2024).
HIGHEST_GRASP_DEPTH, MIN_GRASP_HEIGHT = 0.05, 0.01
#: The lowest-point grasp: TCP this far above the lowest point [m] (ICRA 2024: 2.5 cm up) and
#: this far past it along its horizontal approach (+x), its fingers sweeping 10 cm [m].
LOWEST_GRASP_RISE, LOWEST_GRASP_REACH = 0.025, 0.05
#: Stretch (ICRA 2024): toward the camera by this much [m], the grippers spread to this fraction
#: of their distance, then servo apart at this speed [m/s] in steps of this length [s] until the
#: tension smoothed over this window [s] exceeds this force [N], the grippers are this far apart
#: [m] or this much time [s] has passed.
STRETCH_FORWARD = 0.4
STRETCH_SPREAD = 0.9
STRETCH_SPEED = 0.05
STRETCH_STEP_SECONDS = 0.05
TENSION_WINDOW_SECONDS = 2.0
TENSION_THRESHOLD = 2.0
STRETCH_MAX_DISTANCE = 0.9
STRETCH_MAX_SECONDS = 15.0
#: The servo stops once the cloth between the two holds is this taut (distance over rest
#: distance of the held particles, :class:`~clothlab.tasks.unfold_air_procedure.TautWatch`),
#: and the new grasp slips out beyond this stretch [-].
TAUT_RATIO, SLIP_RATIO = 1.0, 1.1
#: Pixels farther than this from the mask's mean depth are dropped from the area [m] (ICRA).
DEPTH_BAND = 0.5

#: The ICRA 2024 front camera (a ZED 2i at 2208 x 1242 px, f = 1048.7 px); clothlab renders it
#: at 1/:data:`COVERAGE_DOWNSCALE` of that resolution for the coverage measurement.
ZED_WIDTH, ZED_HEIGHT, ZED_FOCAL = 2208, 1242, 1048.7
COVERAGE_DOWNSCALE = 2
#: Depth readings beyond this are reported as 0 (no reading) [m] (a ZED 2i's range: 20 m).
MAX_DEPTH = 20.0
FRONT_CAMERA_POSITION = (1.5, 0.0, 0.75)
# Columns: image right = world +y, image down = world -z, optical axis = world -x.
FRONT_ROTATION = (0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0)
# Side view from -y looking along +y: image right = world +x, image down = world -z.
SIDE_ROTATION = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)

#: Parallel-jaw grasp (a Robotiq 2F-85's numbers): the jaws close on what lies within
#: ``JAW_OPENING / 2`` of the tool centre point across the jaw, ``JAW_HALF_WIDTH`` along the
#: finger pads and ``JAW_DEPTH`` back from the fingertips [m]; the cloth there must cross the
#: closing axis at more than ``JAW_MIN_ANGLE`` [rad] from it (a sheet lying along the closing
#: axis slips out) and include a free edge of the cloth (fingers cannot pass through a sheet).
JAW_OPENING, JAW_HALF_WIDTH, JAW_DEPTH = 0.085, 0.02, 0.04
JAW_MIN_ANGLE = np.deg2rad(30.0)

#: Grasp-pose action bounds in the world frame [m]: the TCP position box around the hang pose.
GRASP_BOX = ((-0.35, 0.35), (-0.5, 0.5), (0.1, 1.2))
#: Orientation of the TCP for a zero action: the front camera's axes (approach along -x, away
#: from the camera; jaws closing along world +y). Columns: closing, finger width, approach.
NOMINAL_GRASP_ROTATION = np.asarray(FRONT_ROTATION).reshape(3, 3)


@dataclass(frozen=True)
class UnfoldItem:
    """One item of the competition-style set: a garment shape, a size and a material.

    Attributes:
        name: Item name.
        garment: ``"towel"`` or ``"tshirt"`` (one mesh per garment).
        scale: Size factor of the garment's mesh [-].
        material: Material preset name (:data:`clothlab.cloth.spec.MATERIALS`).
        seen: Whether the item is in the training split (half the items are held out).
    """

    name: str
    garment: str
    scale: float
    material: str
    seen: bool


#: The 8 items, cycled trial by trial (towels: 0.5 x 0.7 m at the scale; T-shirts: 0.94 m across
#: the sleeves at scale 1). Two seen and two unseen of each garment.
ITEMS: tuple[UnfoldItem, ...] = (
    UnfoldItem("towel-small-cotton", "towel", 0.6, "cotton-towel", True),
    UnfoldItem("towel-large-polyester", "towel", 0.8, "polyester", True),
    UnfoldItem("towel-medium-denim", "towel", 0.7, "denim", False),
    UnfoldItem("towel-large-shirting", "towel", 0.85, "cotton-shirt", False),
    UnfoldItem("tshirt-small-cotton", "tshirt", 0.55, "cotton-shirt", True),
    UnfoldItem("tshirt-large-polyester", "tshirt", 0.7, "polyester", True),
    UnfoldItem("tshirt-medium-towelling", "tshirt", 0.62, "cotton-towel", False),
    UnfoldItem("tshirt-large-denim", "tshirt", 0.68, "denim", False),
)
GARMENTS = ("towel", "tshirt")


def garment_items(garment: str) -> tuple[UnfoldItem, ...]:
    """The items of one garment, in :data:`ITEMS` order."""
    if garment not in GARMENTS:
        raise ValueError(f"garment must be one of {GARMENTS}, got {garment!r}")
    return tuple(item for item in ITEMS if item.garment == garment)


def garment_cloth(garment: str) -> ClothSpec:
    """The mesh of a garment at scale 1 (items scale it), coarse enough for 2 CPU cores."""
    if garment == "towel":
        return ClothSpec(Rectangle(0.5, 0.7, (14, 19)), Material(), "towel-0.5x0.7")
    if garment == "tshirt":
        return tshirt(edge_length=0.045)
    raise ValueError(f"garment must be one of {GARMENTS}, got {garment!r}")


def item_material(item: UnfoldItem) -> Material:
    """The item's material preset."""
    return MATERIALS[item.material]


def front_camera(downscale: float = COVERAGE_DOWNSCALE) -> Camera:
    """The front camera (ICRA 2024's ZED 2i) at ``1 / downscale`` of its resolution."""
    width, height = round(ZED_WIDTH / downscale), round(ZED_HEIGHT / downscale)
    focal = ZED_FOCAL * width / ZED_WIDTH
    return Camera.pinhole(width, height, focal, FRONT_CAMERA_POSITION, FRONT_ROTATION)


def side_camera(resolution: int = 96) -> Camera:
    """Depth camera 1.4 m to the side of the hang pose, for the lowest point."""
    focal = resolution / (2.0 * np.tan(np.deg2rad(35.0)))
    return Camera.pinhole(resolution, resolution, focal, (0.0, -1.4, 0.55), SIDE_ROTATION)


def top_camera(resolution: int = 96) -> Camera:
    """Top-down depth camera 1.2 m above the table, for the highest point."""
    return Camera.top_down(resolution=resolution, extent=1.2, height=1.2, projection="pinhole")


@dataclass(frozen=True)
class UnfoldAirConfig:
    """Settings of ``clothlab/UnfoldAir-v0``.

    Attributes:
        garment: ``"towel"`` or ``"tshirt"``: the mesh of this batch (one mesh per simulator).
        split: Items episodes draw from: ``"all"``, ``"seen"`` (training) or ``"unseen"``.
            Items are cycled by seed: episode seed ``s`` takes item ``s % len(items)``.
        image_downscale: Observation images are the front camera at 1/this of 2208 x 1242.
        crumple_height: Height the random pick lifts the cloth before dropping it, as a
            fraction of its largest extent [-].
        settle_seconds: Settling after each scripted move [s].
        move_seconds: Duration of each scripted gripper move [s].
        swing_seconds: Swing-out after the handover [s].
        randomize_appearance: Random cloth colours and patterns per episode (the observation).
        plan_arms: The right UR5 arm must reach the grasp: IK near its example configuration
            and RRT-Connect around the other arm, the table and the cloth
            (:mod:`~clothlab.tasks.unfold_air_arms`, needs ``clothlab[robots]``); a failed plan
            is a typed failure. ``False``: floating grippers reach any pose.
        pre_grasp: Pre-grasp distance back along the approach [m] (ICRA 2024: 5-25 cm).
        sim: Solver settings.
    """

    garment: str = "towel"
    split: str = "all"
    image_downscale: float = 4.0
    crumple_height: tuple[float, float] = (0.3, 0.6)
    settle_seconds: float = 0.6
    move_seconds: float = 1.5
    swing_seconds: float = 1.5
    randomize_appearance: bool = True
    plan_arms: bool = True
    pre_grasp: float = 0.1
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        garment_items(self.garment)
        if self.split not in ("all", "seen", "unseen"):
            raise ValueError(f"split must be 'all', 'seen' or 'unseen', got {self.split!r}")
        if not (np.isfinite(self.image_downscale) and self.image_downscale >= 1.0):
            raise ValueError(f"image_downscale must be >= 1, got {self.image_downscale}")
        low, high = self.crumple_height
        if not 0.0 < low <= high <= 2.0:
            raise ValueError(f"crumple_height must satisfy 0 < low <= high <= 2, got {low, high}")
        if not (np.isfinite(self.pre_grasp) and 0.0 <= self.pre_grasp <= 0.5):
            raise ValueError(f"pre_grasp must lie in [0, 0.5] m, got {self.pre_grasp}")
        for name in ("settle_seconds", "move_seconds", "swing_seconds"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive [s], got {value}")

    @property
    def items(self) -> tuple[UnfoldItem, ...]:
        """The items episodes cycle through."""
        items = garment_items(self.garment)
        if self.split == "all":
            return items
        return tuple(item for item in items if item.seen == (self.split == "seen"))


def euler_matrix(angles: np.ndarray) -> np.ndarray:
    """Rotation matrices from intrinsic x-y-z Euler angles [rad], shape (..., 3) -> (..., 3, 3)."""
    a = np.asarray(angles, dtype=float)
    cx, cy, cz = np.cos(a[..., 0]), np.cos(a[..., 1]), np.cos(a[..., 2])
    sx, sy, sz = np.sin(a[..., 0]), np.sin(a[..., 1]), np.sin(a[..., 2])
    out = np.empty(a.shape[:-1] + (3, 3))
    out[..., 0, 0] = cy * cz
    out[..., 0, 1] = -cy * sz
    out[..., 0, 2] = sy
    out[..., 1, 0] = cx * sz + sx * sy * cz
    out[..., 1, 1] = cx * cz - sx * sy * sz
    out[..., 1, 2] = -sx * cy
    out[..., 2, 0] = sx * sz - cx * sy * cz
    out[..., 2, 1] = sx * cz + cx * sy * sz
    out[..., 2, 2] = cx * cy
    return out


def matrix_euler(rotation: np.ndarray) -> np.ndarray:
    """Intrinsic x-y-z Euler angles [rad] of rotation matrices, shape (..., 3, 3) -> (..., 3)."""
    r = np.asarray(rotation, dtype=float)
    pitch = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    roll = np.arctan2(-r[..., 1, 2], r[..., 2, 2])
    yaw = np.arctan2(-r[..., 0, 1], r[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def decode_grasp(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grasp poses from normalized actions.

    Args:
        action: ``[x, y, z, roll, pitch, yaw]`` in [-1, 1], shape (..., 6): the TCP position
            mapped linearly onto :data:`GRASP_BOX` (world frame [m]) and intrinsic x-y-z Euler
            angles of the TCP relative to :data:`NOMINAL_GRASP_ROTATION` (the front camera's
            axes), each times pi [rad]: in the camera frame, the seed's 6-DoF grasp.

    Returns:
        ``(positions, rotations)``: TCP positions [m], shape (..., 3), and world-from-TCP
        rotations, shape (..., 3, 3), columns (closing axis, finger width, approach).
    """
    action = np.asarray(action, dtype=float)
    low = np.array([b[0] for b in GRASP_BOX])
    high = np.array([b[1] for b in GRASP_BOX])
    position = low + (action[..., :3] + 1.0) * 0.5 * (high - low)
    rotation = NOMINAL_GRASP_ROTATION @ euler_matrix(np.pi * action[..., 3:6])
    return position, rotation


def encode_grasp(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """The normalized action of a grasp pose (the inverse of :func:`decode_grasp`), clipped
    to [-1, 1]; shapes (..., 3) and (..., 3, 3) -> (..., 6)."""
    low = np.array([b[0] for b in GRASP_BOX])
    high = np.array([b[1] for b in GRASP_BOX])
    xyz = 2.0 * (np.asarray(position, dtype=float) - low) / (high - low) - 1.0
    relative = NOMINAL_GRASP_ROTATION.T @ np.asarray(rotation, dtype=float)
    angles = matrix_euler(relative) / np.pi
    return np.clip(np.concatenate([xyz, angles], axis=-1), -1.0, 1.0)
