"""Initial-state generators: flat, crumpled, wrapped, folded and hanging cloths.

Every start is drawn from its own seed (``SeedSequence([seed, index])``) and simulated on a
timeline that does not depend on the other starts in the batch; environments of a batch never
interact, so start ``i`` is the same whether it is generated alone or with a thousand others.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from clothlab.cloth.spec import ClothSpec
from clothlab.primitives import follow, lift_and_place, minimum_jerk
from clothlab.sim import ClothSim, GripperSpec, SimConfig

# Bump whenever a generator changes what it produces: cached start sets are keyed by it.
GENERATOR_VERSION = 6

START_KINDS: tuple[str, ...] = ("flat", "crumpled", "wrapped", "folded", "hanging")


@dataclass(frozen=True)
class StartConfig:
    """Parameters of the generators.

    Attributes:
        max_offset: Largest random shift of the cloth centre on the table [m].
        wrapped_folds: Number of corner/edge folds toward and past the centre for "wrapped"
            (seed ``002_6fc9697f4ebe333d.txt`` starts near 40 % coverage).
        wrapped_overshoot: Range of how far past the centre a fold carries its edge point, as a
            multiple of the distance to the centre.
        folded_folds: Number of neat folds across a line through the centre for "folded".
        crumple_height: Range of heights to which a cloth is lifted by one point, in units of
            the cloth's largest rest extent (so it hangs free); the held point then swings
            sideways by up to ``crumple_drift`` [m] and lets go, and the cloth falls onto itself.
        hang_height: Height of the held point of a hanging cloth [m].
        settle_seconds: Time given to each state to come to rest [s].
    """

    max_offset: float = 0.03
    wrapped_folds: int = 4
    wrapped_overshoot: tuple[float, float] = (1.0, 1.6)
    folded_folds: int = 1
    crumple_height: tuple[float, float] = (0.9, 1.3)
    crumple_drift: float = 0.08
    hang_height: float = 0.8
    settle_seconds: float = 1.0

    def __post_init__(self) -> None:
        if self.wrapped_folds < 1 or self.folded_folds < 1:
            raise ValueError("wrapped_folds and folded_folds must be >= 1")
        low, high = self.crumple_height
        if not 0 < low <= high:
            raise ValueError(f"crumple_height must be 0 < low <= high, got {self.crumple_height}")
        if self.hang_height <= 0 or self.settle_seconds <= 0 or self.max_offset < 0:
            raise ValueError("hang_height and settle_seconds must be positive")


#: Start settings tuned per cloth so that wrapped starts begin near seed 002's 40 % coverage
#: (the smaller pentagon needs its folds carried further past the centre).
START_PRESETS: dict[str, StartConfig] = {
    "pentagon-0.35": StartConfig(wrapped_overshoot=(1.5, 2.1)),
}


def start_config_for(cloth: str) -> StartConfig:
    """The start settings of a registered cloth (its preset, else the defaults)."""
    return START_PRESETS.get(cloth, StartConfig())


@dataclass(frozen=True, eq=False)
class GeneratedStates:
    """Positions of generated starts and, for hanging starts, the particle being held."""

    positions: np.ndarray  # [m], shape (N, P, 3)
    held_particles: np.ndarray  # shape (N,), -1 where nothing is held


def start_rngs(seed: int, indices: np.ndarray) -> list[np.random.Generator]:
    """The generator of each start: independent of batch size and order."""
    return [np.random.default_rng(np.random.SeedSequence([int(seed), int(i)])) for i in indices]


def generate_batch(
    cloth: ClothSpec,
    kind: str,
    indices: np.ndarray,
    seed: int,
    config: StartConfig | None = None,
    sim_config: SimConfig | None = None,
) -> GeneratedStates:
    """Simulates the starts ``indices`` of the set ``(cloth, kind, seed)`` in one batch."""
    if kind not in _GENERATORS:
        raise ValueError(f"unknown start kind {kind!r}; choose one of {START_KINDS}")
    config = config or StartConfig()
    rngs = start_rngs(seed, indices)
    sim = ClothSim(cloth, len(indices), config=sim_config, grippers=[GripperSpec(radius=0.02)])
    yaw = np.array([rng.uniform(-np.pi, np.pi) for rng in rngs])
    offset = np.array([rng.uniform(-config.max_offset, config.max_offset, 2) for rng in rngs])
    sim.reset(sim.flat_positions(yaw=yaw, center=offset))
    held = np.full(len(indices), -1)
    held = _GENERATORS[kind](sim, rngs, config, held)
    if np.any(sim.diverged):
        bad = [int(i) for i in np.asarray(indices)[sim.diverged]]
        raise RuntimeError(f"start generation diverged for starts {bad} of kind {kind!r}")
    return GeneratedStates(sim.positions, held)


def _frames(sim: ClothSim, seconds: float) -> int:
    return max(1, int(round(seconds / sim.config.frame_dt)))


def _grasp_at(sim: ClothSim, particles: np.ndarray) -> np.ndarray:
    """Places the open gripper on top of the cloth above ``particles`` and closes it."""
    x = sim.positions
    envs = np.arange(sim.num_envs)
    xy = x[envs, particles, :2]
    top = sim.surface_height(xy[:, None, :], radius=0.01)[:, 0]
    tips = np.concatenate([xy, top[:, None]], axis=1)[:, None, :]
    sim.teleport_grippers(tips)
    return sim.close_grippers()[:, 0]


def _fold(sim: ClothSim, picks: np.ndarray, places_xy: np.ndarray, config: StartConfig) -> None:
    _grasp_at(sim, picks)
    start = sim.gripper_positions[:, 0]
    place = np.concatenate([places_xy, start[:, 2:3]], axis=1)
    distance = np.linalg.norm(place[:, :2] - start[:, :2], axis=1)
    lift = np.clip(0.5 * distance, 0.05, 0.25)  # per start: starts must not depend on the batch
    path = lift_and_place(start, place, lift, _frames(sim, 1.2), place_height=start[:, 2] + 0.01)
    follow(sim, path[:, :, None, :])
    sim.open_grippers()
    sim.step(_frames(sim, 0.5 * config.settle_seconds))


def _flat(sim, rngs, config, held):
    sim.step(_frames(sim, 0.2))
    return held


def _wrapped(sim, rngs, config, held):
    boundary = sim.mesh.boundary_indices
    for _ in range(config.wrapped_folds):
        x = sim.positions
        centroid = x[..., :2].mean(axis=1)
        picks = np.empty(sim.num_envs, dtype=np.int64)
        places = np.empty((sim.num_envs, 2))
        top = sim.surface_height(x[:, boundary, :2], radius=0.01)
        for e, rng in enumerate(rngs):
            exposed = boundary[x[e, boundary, 2] >= top[e] - 0.01]
            candidates = exposed if len(exposed) else boundary
            picks[e] = rng.choice(candidates)
            towards = centroid[e] - x[e, picks[e], :2]
            sideways = np.array([-towards[1], towards[0]]) * rng.uniform(-0.3, 0.3)
            places[e] = (
                x[e, picks[e], :2] + towards * rng.uniform(*config.wrapped_overshoot) + sideways
            )
        _fold(sim, picks, places, config)
    sim.step(_frames(sim, config.settle_seconds))
    return held


def _folded(sim, rngs, config, held):
    for _ in range(config.folded_folds):
        x = sim.positions
        centroid = x[..., :2].mean(axis=1)
        picks = np.empty(sim.num_envs, dtype=np.int64)
        places = np.empty((sim.num_envs, 2))
        for e, rng in enumerate(rngs):
            angle = rng.uniform(-np.pi, np.pi)
            normal = np.array([np.cos(angle), np.sin(angle)])
            signed = (x[e, :, :2] - centroid[e]) @ normal
            picks[e] = int(np.argmax(signed))  # farthest point on one side of the fold line
            places[e] = x[e, picks[e], :2] - 2.0 * signed[picks[e]] * normal
        _fold(sim, picks, places, config)
    sim.step(_frames(sim, config.settle_seconds))
    return held


def _lift(sim, rngs, heights: np.ndarray, seconds: float) -> np.ndarray:
    picks = np.array([rng.integers(sim.num_particles) for rng in rngs])
    _grasp_at(sim, picks)
    start = sim.gripper_positions[:, 0]
    end = start.copy()
    end[:, :2] = sim.positions[..., :2].mean(axis=1)  # hang the cloth over where it lay
    end[:, 2] = heights
    follow(sim, minimum_jerk(start, end, _frames(sim, seconds))[:, :, None, :])
    return picks


def _crumpled(sim, rngs, config, held):
    rest = sim.rest_positions
    extent = (rest.max(axis=1) - rest.min(axis=1)).max(axis=1)
    heights = extent * np.array([rng.uniform(*config.crumple_height) for rng in rngs])
    _lift(sim, rngs, heights, 1.0)
    # Swing the held point sideways, then let go: the cloth falls onto itself.
    start = sim.gripper_positions[:, 0]
    end = start.copy()
    end[:, :2] += np.array([rng.uniform(-1.0, 1.0, 2) for rng in rngs]) * config.crumple_drift
    follow(sim, minimum_jerk(start, end, _frames(sim, 0.4))[:, :, None, :])
    sim.open_grippers()
    sim.step(_frames(sim, config.settle_seconds + 0.5))
    return held


def _hanging(sim, rngs, config, held):
    heights = np.full(sim.num_envs, config.hang_height)
    picks = _lift(sim, rngs, heights, 1.5)
    sim.step(_frames(sim, config.settle_seconds + 1.0))
    return picks


_GENERATORS: dict[str, Callable] = {
    "flat": _flat,
    "crumpled": _crumpled,
    "wrapped": _wrapped,
    "folded": _folded,
    "hanging": _hanging,
}
