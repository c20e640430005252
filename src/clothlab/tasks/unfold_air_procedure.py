"""The scripted steps of unfolding in the air, batched over environments, on a simulator with two
grippers (gripper 0 = the right arm's, gripper 1 = the left arm's): the ICRA 2024 competition's
sequence (``../shared/specs/icra2024-unfolding.md``) around one learned grasp.

Every function acts on the environments of ``mask`` (shape (num_envs,)) and leaves the others
unsimulated. Grippers are the simulator's kinematic pinch grippers; the team's grasp is a
parallel-jaw test (:func:`jaw_grasp`) so that its orientation matters.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from clothlab.primitives.execute import follow
from clothlab.primitives.trajectory import minimum_jerk
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim
from clothlab.tasks import unfold_air_config as C

#: Where the right gripper waits, open, out of the hanging cloth's way [m] (its arm's home).
HOME = np.array([0.3, 0.55, 0.75])


def num_frames(sim: ClothSim, seconds: float) -> int:
    """Frames of ``seconds`` [s], at least 1."""
    return max(1, int(round(seconds / sim.config.frame_dt)))


def move(
    sim: ClothSim,
    targets: np.ndarray,
    grippers: list[int],
    seconds: float,
    mask: np.ndarray,
    on_frame: Callable[[], None] | None = None,
) -> None:
    """Minimum-jerk moves of ``grippers`` to ``targets`` [m], shape (num_envs, len(grippers), 3)."""
    start = sim.gripper_positions[:, grippers]
    path = minimum_jerk(
        start, np.where(mask[:, None, None], targets, start), num_frames(sim, seconds)
    )
    follow(sim, path, grippers, active=mask, on_frame=on_frame)


def settle(sim: ClothSim, seconds: float, mask: np.ndarray, on_frame=None) -> None:
    """Lets the cloth settle with the grippers still."""
    for _ in range(num_frames(sim, seconds)):
        sim.step(1, env_mask=mask)
        if on_frame is not None:
            on_frame()


def teleport(sim: ClothSim, gripper: int, positions: np.ndarray, mask: np.ndarray) -> None:
    """Places an open gripper of the ``mask`` environments at ``positions`` [m], shape (E, 3)."""
    current = sim.gripper_positions
    current[mask, gripper] = positions[mask]
    sim.teleport_grippers(current)


def close_at(sim: ClothSim, gripper: int, mask: np.ndarray) -> np.ndarray:
    """Closes ``gripper`` where it is in the ``mask`` environments; grasped counts, shape (E,)."""
    selection = np.zeros((sim.num_envs, sim.num_grippers), dtype=bool)
    selection[mask, gripper] = True
    return sim.close_grippers(selection)[:, gripper]


def capsule_grasp(
    sim: ClothSim,
    gripper: int,
    tcp: np.ndarray,
    approach: np.ndarray,
    depth: float,
    radius: float,
    mask: np.ndarray,
) -> np.ndarray:
    """Closes ``gripper`` at ``tcp`` [m] (shape (E, 3)) on the free particles within ``radius``
    of the segment its fingers swept, ``depth`` [m] back along ``approach`` (unit, shape (3,));
    grasped counts, shape (E,)."""
    teleport(sim, gripper, tcp, mask)
    x = sim.positions
    back = tcp - depth * np.asarray(approach)
    segment = tcp - back
    t = np.clip(np.einsum("epk,ek->ep", x - back[:, None], segment) / (depth * depth), 0.0, 1.0)
    closest = back[:, None] + t[..., None] * segment[:, None]
    within = np.linalg.norm(x - closest, axis=-1) <= radius
    within &= (sim.attachments < 0) & mask[:, None]
    if within.any():
        sim.clamp(gripper, within)
    return within.sum(axis=1)


def open_gripper(sim: ClothSim, gripper: int, mask: np.ndarray) -> None:
    """Opens ``gripper`` in the ``mask`` environments."""
    selection = np.zeros((sim.num_envs, sim.num_grippers), dtype=bool)
    selection[mask, gripper] = True
    sim.open_grippers(selection)


def _in_box(points: np.ndarray, box) -> np.ndarray:
    inside = np.ones(points.shape[:-1], dtype=bool)
    for axis, (low, high) in enumerate(box):
        inside &= (points[..., axis] >= low) & (points[..., axis] <= high)
    return inside


def extreme_point(
    renderer: Renderer, positions: np.ndarray, box, highest: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The highest (or lowest) cloth point a depth camera sees inside a box.

    Args:
        renderer: Renderer of the depth camera.
        positions: Particle positions [m], shape (E, P, 3).
        box: Search box, ((x0, x1), (y0, y1), (z0, z1)) [m].
        highest: Highest (``True``) or lowest point.

    Returns:
        ``(points, found)``: world points [m], shape (E, 3), and whether the camera saw cloth in
        the box, shape (E,) (where it did not, the point is the extreme particle, flagged).
    """
    out = renderer.render(positions)
    camera = renderer.camera
    v, u = np.mgrid[0 : camera.height, 0 : camera.width]
    pixels = np.stack([u, v], axis=-1).astype(float)
    points = np.empty((len(positions), 3))
    found = np.zeros(len(positions), dtype=bool)
    for e in range(len(positions)):
        seen = out.mask[e] & (out.depth[e] > 0)
        world = camera.deproject(pixels[seen], out.depth[e][seen].astype(float))
        world = world[_in_box(world, box)]
        if len(world):
            found[e] = True
            points[e] = world[np.argmax(world[:, 2]) if highest else np.argmin(world[:, 2])]
        else:
            z = positions[e, :, 2]
            points[e] = positions[e, np.argmax(z) if highest else np.argmin(z)]
    return points, found


def vertex_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unit vertex normals (area-weighted), shape (E, P, 3)."""
    a, b, c = (positions[:, triangles[:, k]] for k in range(3))
    face = np.cross(b - a, c - a)
    normals = np.zeros_like(positions)
    for k in range(3):
        np.add.at(normals, (slice(None), triangles[:, k]), face)
    return normals / np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-12)


def jaw_grasp(
    positions: np.ndarray,
    normals: np.ndarray,
    boundary: np.ndarray,
    tcp: np.ndarray,
    rotation: np.ndarray,
    free: np.ndarray,
) -> np.ndarray:
    """Which particles a parallel-jaw grasp at a TCP pose pinches.

    The jaws close along the TCP frame's x axis on the particles within ``JAW_OPENING / 2``
    across the jaw, ``JAW_HALF_WIDTH`` along the pads (y) and from ``JAW_DEPTH`` behind the
    fingertips to 1 cm ahead of them (z, the approach axis). The grasp holds if that cloth
    crosses the closing axis at more than ``JAW_MIN_ANGLE`` and contains a free edge
    (``boundary`` particles); otherwise it holds nothing (:mod:`unfold_air_config`).

    Args:
        positions: Particle positions [m], shape (E, P, 3).
        normals: Unit vertex normals, shape (E, P, 3).
        boundary: Mesh outline particles, int shape (B,).
        tcp: TCP positions [m], shape (E, 3).
        rotation: World-from-TCP rotations, shape (E, 3, 3).
        free: Particles no gripper holds yet, bool shape (E, P).

    Returns:
        Pinched particles, bool shape (E, P) (all False for a failed grasp).
    """
    local = np.einsum("epk,ekj->epj", positions - tcp[:, None], rotation)
    inside = (
        (np.abs(local[..., 0]) <= 0.5 * C.JAW_OPENING)
        & (np.abs(local[..., 1]) <= C.JAW_HALF_WIDTH)
        & (local[..., 2] >= -C.JAW_DEPTH)
        & (local[..., 2] <= 0.01)
        & free
    )
    closing = rotation[:, :, 0]
    crossing = np.abs(np.einsum("epk,ek->ep", normals, closing)) >= np.sin(C.JAW_MIN_ANGLE)
    pinched = inside & crossing
    on_edge = np.zeros_like(pinched)
    on_edge[:, boundary] = pinched[:, boundary]
    return pinched & on_edge.any(axis=1, keepdims=True)


def grasp_and_stretch(
    sim: ClothSim,
    tcp: np.ndarray,
    rotation: np.ndarray,
    mask: np.ndarray,
    move_seconds: float,
    settle_seconds: float,
    on_frame: Callable[[], None] | None = None,
    grasping: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Gripper 0 (open) grasps at the TCP poses (``jaw_grasp``), then :func:`stretch`.

    Args:
        tcp: TCP positions [m], shape (E, 3).
        rotation: World-from-TCP rotations, shape (E, 3, 3).
        grasping: Environments whose gripper 0 grasps (default ``mask``; the others, whose
            arm could not get there, stretch what gripper 1 holds).

    Returns:
        ``(pinched, stretch_info)``: pinched particles, bool shape (E, P), and
        :func:`stretch`'s measurements.
    """
    grasping = mask if grasping is None else mask & np.asarray(grasping, dtype=bool)
    teleport(sim, 0, tcp, grasping)
    x = sim.positions
    normals = vertex_normals(x, sim.mesh.triangles)
    free = sim.attachments < 0
    pinched = jaw_grasp(x, normals, sim.mesh.boundary_indices, tcp, rotation, free)
    pinched &= grasping[:, None]
    if pinched.any():
        sim.clamp(0, pinched)
    both = pinched.any(axis=1) & mask
    return pinched, stretch(sim, mask, both, move_seconds, settle_seconds, on_frame)


class TautWatch:
    """How taut the cloth between the two grippers' holds is: for every pair of a particle held
    by gripper 0 and one held by gripper 1, their distance over their distance in the flat
    rest shape (the cloth between them cannot be longer; exact for convex outlines).

    The simulator's grippers are kinematic and the cloth nearly inextensible, so a taut cloth
    does not build up the steadily rising pull a real one does (its force reading lags the
    strain limiter); this ratio stands in for the moment the real tension shoots up.
    """

    def __init__(self, sim: ClothSim) -> None:
        attached = sim.attachments
        rest = sim.rest_positions
        pairs = []
        for e in range(sim.num_envs):
            first, second = np.nonzero(attached[e] == 0)[0], np.nonzero(attached[e] == 1)[0]
            i, j = np.meshgrid(first, second, indexing="ij")
            pairs.append((i.ravel(), j.ravel()))
        width = max(1, max(len(i) for i, _ in pairs))
        self.i = np.zeros((sim.num_envs, width), dtype=np.int64)
        self.j = np.zeros((sim.num_envs, width), dtype=np.int64)
        self.valid = np.zeros((sim.num_envs, width), dtype=bool)
        for e, (i, j) in enumerate(pairs):
            self.i[e, : len(i)], self.j[e, : len(j)], self.valid[e, : len(i)] = i, j, True
        rows = np.arange(sim.num_envs)[:, None]
        self.rest = np.linalg.norm(rest[rows, self.i] - rest[rows, self.j], axis=-1)
        self.rest = np.where(self.valid, np.maximum(self.rest, 1e-9), 1.0)

    def ratio(self, sim: ClothSim) -> np.ndarray:
        """Largest distance / rest distance over the held pairs, shape (E,) (0 without pairs)."""
        x = sim.positions
        rows = np.arange(sim.num_envs)[:, None]
        distance = np.linalg.norm(x[rows, self.i] - x[rows, self.j], axis=-1)
        return np.where(self.valid, distance / self.rest, 0.0).max(axis=1)


def stretch(
    sim: ClothSim,
    mask: np.ndarray,
    both_held: np.ndarray,
    move_seconds: float,
    settle_seconds: float,
    on_frame: Callable[[], None] | None = None,
) -> dict[str, np.ndarray]:
    """The competition's stretch: both grippers to the hang pose moved toward the camera and
    spread to 0.9 of their distance, then apart at 5 cm/s until the tension smoothed over 2 s
    exceeds 2 N, they are 0.9 m apart or 15 s have passed.

    Where only gripper 1 holds cloth (``both_held`` False) it goes to the hang pose moved
    toward the camera and gripper 0 goes home; there is no servo. The servo also stops when
    the cloth between the holds is taut (:class:`TautWatch` ratio >= ``TAUT_RATIO``), and
    gripper 0's grasp slips (opens) if the cloth would be stretched beyond ``SLIP_RATIO``
    (two holds moved apart or twisted further than the cloth between them reaches).

    Returns:
        ``tension`` (smoothed, at the stop) [N], ``tension_stop`` (the tension or a taut
        cloth ended the servo), ``distance`` between the grippers at the end [m],
        ``stretch_seconds``, ``slipped`` (gripper 0's grasp slipped); each shape (E,).
    """
    hang = np.asarray(C.HANG_POSE) + np.array([C.STRETCH_FORWARD, 0.0, 0.0])
    grip = sim.gripper_positions
    distance = np.linalg.norm(grip[:, 0] - grip[:, 1], axis=1)
    side = np.where(grip[:, 0, 1] >= grip[:, 1, 1], 1.0, -1.0)  # +1: gripper 0 on the +y side
    half = 0.5 * np.minimum(C.STRETCH_SPREAD * distance, C.STRETCH_MAX_DISTANCE)
    targets = np.repeat(hang[None, None], sim.num_envs, axis=0).repeat(2, axis=1)
    targets[:, 0, 1] += side * half
    targets[:, 1, 1] -= side * half
    single = mask & ~both_held
    targets[single, 0] = HOME
    targets[single, 1] = hang
    watch = TautWatch(sim)
    slipped = np.zeros(sim.num_envs, dtype=bool)

    def check_slip() -> None:
        slip = mask & both_held & ~slipped & (watch.ratio(sim) > C.SLIP_RATIO)
        if slip.any():
            open_gripper(sim, 0, slip)
            slipped[slip] = True
        if on_frame is not None:
            on_frame()

    move(sim, targets, [0, 1], move_seconds, mask, check_slip)
    settle(sim, settle_seconds, mask, check_slip)

    step_frames = num_frames(sim, C.STRETCH_STEP_SECONDS)
    window = max(1, int(round(C.TENSION_WINDOW_SECONDS / C.STRETCH_STEP_SECONDS)))
    history = np.zeros((sim.num_envs, window))
    samples = np.zeros(sim.num_envs, dtype=np.int64)
    running = mask & both_held & ~slipped
    tension = np.zeros(sim.num_envs)
    tension_stop = np.zeros(sim.num_envs, dtype=bool)
    seconds = np.zeros(sim.num_envs)
    widen = C.STRETCH_SPEED * C.STRETCH_STEP_SECONDS * 0.5
    for _ in range(int(np.ceil(C.STRETCH_MAX_SECONDS / C.STRETCH_STEP_SECONDS))):
        if not running.any():
            break
        grip = sim.gripper_positions
        forces = sim.gripper_forces
        # outward pull on each gripper along y (gripper 0 sits on the `side` side)
        pull = 0.5 * (-side * forces[:, 0, 1] + side * forces[:, 1, 1])
        history[np.arange(sim.num_envs), samples % window] = pull
        samples += running
        tension = np.where(running, history.sum(axis=1) / np.clip(samples, 1, window), tension)
        gap = np.abs(grip[:, 0, 1] - grip[:, 1, 1])
        taut = watch.ratio(sim) >= C.TAUT_RATIO
        felt = (tension > C.TENSION_THRESHOLD) | taut
        stop = running & (felt | (gap >= C.STRETCH_MAX_DISTANCE))
        tension_stop |= stop & felt
        running &= ~stop
        if not running.any():
            break
        targets = grip.copy()
        targets[running, 0, 1] += side[running] * widen
        targets[running, 1, 1] -= side[running] * widen
        sim.set_gripper_targets(targets)
        for _frame in range(step_frames):
            sim.step(1, env_mask=running)
            check_slip()
        running &= ~slipped
        seconds[running] += step_frames * sim.config.frame_dt
    grip = sim.gripper_positions
    return {
        "tension": tension,
        "tension_stop": tension_stop,
        "distance": np.linalg.norm(grip[:, 0] - grip[:, 1], axis=1),
        "stretch_seconds": seconds,
        "slipped": slipped,
    }


def hanging_area(camera: Camera, depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The competition's cloth area from a front depth image [m^2], shape (E,): pixels of the
    mask within ``DEPTH_BAND`` of the mask's mean depth, each ``z^2 / (f_x f_y)``.

    Args:
        camera: The (pinhole) front camera.
        depth: Depth images [m], shape (E, H, W).
        mask: Cloth masks, bool shape (E, H, W).
    """
    depth = np.asarray(depth, dtype=float)
    seen = np.asarray(mask, dtype=bool) & (depth > 0) & np.isfinite(depth)
    count = np.maximum(seen.sum(axis=(1, 2)), 1)
    mean = np.where(seen, depth, 0.0).sum(axis=(1, 2)) / count
    kept = seen & (np.abs(depth - mean[:, None, None]) < C.DEPTH_BAND)
    return np.where(kept, depth**2, 0.0).sum(axis=(1, 2)) / (camera.fx * camera.fy)
