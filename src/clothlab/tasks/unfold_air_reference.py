"""Reference areas of the unfolding items: each item "placed in the grippers by hand and
stretched the same way" (ICRA 2024), the denominator of coverage.

A towel is held by the two corners of one long edge, a T-shirt by its two shoulder points; the
item starts flat and vertical in the stretch plane (the hang pose moved toward the camera),
then goes through the same stretch as a trial (:func:`unfold_air_procedure.stretch`) and is
measured by the same front camera. Computed once per process and item set (deterministic).
"""

from __future__ import annotations

import numpy as np

from clothlab.render import Renderer
from clothlab.sim import ClothSim, GripperSpec, SimConfig
from clothlab.tasks import unfold_air_config as C
from clothlab.tasks import unfold_air_procedure as P

#: Rest-shape points (at scale 1) the hand-placed grippers hold [m].
REFERENCE_GRIPS = {
    "towel": ((-0.25, -0.35), (-0.25, 0.35)),
    "tshirt": ((-0.30, 0.32), (0.30, 0.32)),
}
_CACHE: dict[tuple, np.ndarray] = {}


def reference_positions(rest: np.ndarray, grips: np.ndarray) -> np.ndarray:
    """The flat cloth standing in the stretch plane, held edge on top, centred on the hang pose.

    Args:
        rest: Rest positions [m], shape (P, 2).
        grips: The two held rest points [m], shape (2, 2).

    Returns:
        World positions [m], shape (P, 3).
    """
    middle = grips.mean(axis=0)
    along = (grips[1] - grips[0]) / np.linalg.norm(grips[1] - grips[0])
    down = np.array([-along[1], along[0]])
    if np.dot(rest.mean(axis=0) - middle, down) < 0:
        down = -down
    hang = np.asarray(C.HANG_POSE)
    out = np.empty((len(rest), 3))
    out[:, 0] = hang[0] + C.STRETCH_FORWARD
    out[:, 1] = (rest - middle) @ along
    out[:, 2] = hang[2] - (rest - middle) @ down
    return out


def reference_areas(items: tuple[C.UnfoldItem, ...], sim_config: SimConfig) -> np.ndarray:
    """Front-camera area of each item held by hand and stretched [m^2], shape (len(items),)."""
    key = (tuple(items), repr(sim_config))
    if key in _CACHE:
        return _CACHE[key].copy()
    garments = {item.garment for item in items}
    if len(garments) != 1:
        raise ValueError(f"items must share one garment (one mesh), got {sorted(garments)}")
    garment = garments.pop()
    gripper = GripperSpec(radius=0.03, top_layer_only=False)
    sim = ClothSim(
        C.garment_cloth(garment),
        len(items),
        config=sim_config,
        grippers=[gripper] * 2,
        scales=[item.scale for item in items],
        materials=[C.item_material(item) for item in items],
    )
    rest = sim.rest_positions
    grips = np.asarray(REFERENCE_GRIPS[garment])
    positions = np.empty((len(items), sim.num_particles, 3))
    tips = np.empty((len(items), 2, 3))
    for e, item in enumerate(items):
        scaled = grips * item.scale
        positions[e] = reference_positions(rest[e], scaled)
        nearest = [np.argmin(np.linalg.norm(rest[e] - g, axis=1)) for g in scaled]
        tips[e] = positions[e, nearest]
    sim.reset(positions)
    sim.teleport_grippers(tips)
    everyone = np.ones(len(items), dtype=bool)
    P.close_at(sim, 0, everyone)
    P.close_at(sim, 1, everyone)
    P.stretch(sim, everyone, everyone, move_seconds=1.0, settle_seconds=0.6)
    if np.any(sim.diverged):
        raise RuntimeError(f"the reference stretch diverged: {sim.divergence_reasons}")
    camera = C.front_camera()
    out = Renderer(camera, sim.mesh).render(sim.positions)
    areas = P.hanging_area(camera, out.depth, out.mask)
    _CACHE[key] = areas
    return areas.copy()
