"""Candidate grasps on the hanging cloth and their outcome in simulation: the ground truth of
the grasp-point network and the ``oracle`` baseline of ``clothlab/UnfoldAir-v0``.

How labels are made: for one hanging state, the candidates are free edge points of the cloth
that the front camera sees (a parallel-jaw grasp needs an edge, :func:`jaw_grasp`), spread
by farthest-point sampling. Each gets the pose an edge grasp needs: the jaws close along the
cloth's normal there, and the gripper approaches in the cloth's tangent plane, from outside
the edge toward the cloth. Every candidate is then *tried*: the state is copied into one
environment per candidate of a second simulator, the candidate is grasped and stretched
exactly as a trial would, and its coverage is measured (:func:`evaluate_grasps`).
"""

from __future__ import annotations

import numpy as np

from clothlab.perception.hanging import edge_pose
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim
from clothlab.tasks import unfold_air_config as C
from clothlab.tasks import unfold_air_procedure as P

#: A candidate's edge sits this far inside the jaws, along the approach [m].
EDGE_INSET = 0.015
#: Candidates closer than this to the holding gripper are skipped [m] (grasping next to the
#: held point unfolds nothing).
MIN_DISTANCE_TO_HELD = 0.08


def visible_particles(camera: Camera, positions: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Particles the camera sees (in the image, not hidden behind cloth), bool shape (P,).

    Args:
        camera: The camera of the depth image.
        positions: Particle positions of one environment [m], shape (P, 3).
        depth: Its rendered depth image [m], shape (H, W).
    """
    pixels, z = camera.project(positions)
    u = np.round(pixels[:, 0]).astype(int)
    v = np.round(pixels[:, 1]).astype(int)
    inside = (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height) & (z > 0)
    seen = np.zeros(len(positions), dtype=bool)
    rendered = depth[v[inside], u[inside]]
    seen[inside] = (rendered > 0) & (z[inside] <= rendered + 0.015)
    return seen


def edge_grasp_pose(
    positions: np.ndarray, normals: np.ndarray, rest: np.ndarray, particle: int
) -> tuple[np.ndarray, np.ndarray]:
    """The edge grasp of one outline particle: TCP position [m] (3,) and rotation (3, 3).

    The closing axis is the cloth normal there, the approach lies in the tangent plane and
    points into the cloth (toward the particles within 6 cm in the rest shape); of the two
    equivalent jaw orientations the one nearer the front camera's axes is returned.
    """
    near = np.linalg.norm(rest - rest[particle], axis=1) < 0.06
    inward = positions[near].mean(axis=0) - positions[particle]
    return edge_pose(
        positions[particle], normals[particle], inward, C.NOMINAL_GRASP_ROTATION, EDGE_INSET
    )


def farthest_points(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``count`` points spread by farthest-point sampling (fewer if fewer exist)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    chosen = [int(rng.integers(len(points)))]
    distance = np.linalg.norm(points - points[chosen[0]], axis=1)
    while len(chosen) < min(count, len(points)):
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(points - points[chosen[-1]], axis=1))
    return np.asarray(chosen)


def candidate_grasps(
    task, env: int, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edge grasps on environment ``env``'s hanging cloth.

    Returns:
        ``(particles, tcps, rotations)``: outline particle per candidate, shape (K,), TCP
        positions [m], shape (K, 3), rotations, shape (K, 3, 3); K <= ``count`` (0 if the
        environment's simulation diverged).
    """
    sim = task.sim
    if sim.diverged[env]:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3, 3))
    x = sim.positions[env]
    out = Renderer(task.camera, sim.mesh).render(x[None])
    seen = visible_particles(task.camera, x, out.depth[0])
    boundary = sim.mesh.boundary_indices
    held = sim.gripper_positions[env, 1]
    ok = seen[boundary] & (np.linalg.norm(x[boundary] - held, axis=1) > MIN_DISTANCE_TO_HELD)
    ok &= sim.attachments[env, boundary] < 0
    options = boundary[ok]
    picked = options[farthest_points(x[options], count, rng)]
    normals = P.vertex_normals(x[None], sim.mesh.triangles)[0]
    rest = sim.rest_positions[env]
    poses = [edge_grasp_pose(x, normals, rest, int(p)) for p in picked]
    tcps = np.array([p[0] for p in poses]).reshape(-1, 3)
    rotations = np.array([p[1] for p in poses]).reshape(-1, 3, 3)
    return picked, tcps, rotations


class GraspEvaluator:
    """Tries grasps of one state in a second simulator, one environment per grasp."""

    def __init__(self, task, capacity: int) -> None:
        self.task = task
        self.capacity = int(capacity)
        self.sim = ClothSim(
            task.cloth,
            self.capacity,
            config=task.config.sim,
            grippers=list(task.sim.gripper_specs),
        )
        self._renderer = Renderer(task.coverage_camera, self.sim.mesh)

    def evaluate(self, env: int, tcps: np.ndarray, rotations: np.ndarray) -> dict[str, np.ndarray]:
        """Coverage and grasp success of each grasp from environment ``env``'s state now.

        Args:
            tcps: TCP positions [m], shape (K, 3), K <= capacity.
            rotations: TCP rotations, shape (K, 3, 3).

        Returns:
            ``coverage`` and ``grasp_success``, each shape (K,).
        """
        return self.evaluate_many([env], [tcps], [rotations])[0]

    def evaluate_many(self, envs, tcps, rotations) -> list[dict[str, np.ndarray]]:
        """:meth:`evaluate` for several environments in one batch (their grasps together
        must fit the capacity)."""
        counts = [len(t) for t in tcps]
        if sum(counts) > self.capacity:
            raise ValueError(
                f"{sum(counts)} grasps exceed the evaluator's capacity {self.capacity}"
            )
        sim, config, task = self.sim, self.task.config, self.task
        tcp = np.zeros((self.capacity, 3))
        rotation = np.tile(np.eye(3), (self.capacity, 1, 1))
        mask = np.zeros(self.capacity, dtype=bool)
        reference = np.ones(self.capacity)
        start = 0
        for env, t, r in zip(envs, tcps, rotations, strict=True):
            k = len(t)
            if k:
                rows = np.arange(start, start + k)
                sim.restore(task.sim.snapshot(int(env)), rows)
                tcp[rows], rotation[rows], mask[rows] = t, r, True
                reference[rows] = task.references[task.item_index[int(env)]]
            start += k
        if mask.any():
            pinched, stretched = P.grasp_and_stretch(
                sim, tcp, rotation, mask, config.move_seconds, config.settle_seconds
            )
            out = self._renderer.render(sim.positions)
            area = P.hanging_area(task.coverage_camera, out.depth, out.mask)
            coverage = np.where(sim.diverged, 0.0, area / reference)
            success = pinched.any(axis=1) & ~sim.diverged & ~stretched["slipped"]
        results, start = [], 0
        for k in counts:
            rows = slice(start, start + k)
            results.append(
                {"coverage": coverage[rows].copy(), "grasp_success": success[rows].copy()}
                if k
                else {"coverage": np.zeros(0), "grasp_success": np.zeros(0, dtype=bool)}
            )
            start += k
        return results
