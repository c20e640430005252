"""Fling-v1's settings, its action decoding and its demonstrated fling
(``clothlab/Fling-v1``, :mod:`clothlab.tasks.fling_v1`; seed ``000_d62a6d0bedc103ee.txt``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clothlab.checks import require_positive
from clothlab.cloth import MaterialRanges
from clothlab.dmp import DMPConfig, rollout_batch
from clothlab.sim import SimConfig
from clothlab.tasks.fling import FlingRewardWeights
from clothlab.tasks.fling_action import (
    NUM_BASIS,
    DMPActionMap,
    demonstrated_action,
    phase_compensated_scales,
)

#: The placement DMP: the phase decays to exp(-6) = 0.25 % at tau (Fling-v0's alpha_x = 1 left
#: 37 % of the forcing term active at the end, so its trajectory ended up to 0.5 m from its goal).
V1_DMP = DMPConfig(num_basis=NUM_BASIS, alpha_x=6.0)
#: Largest quasi-static push of one forcing-term weight on the trajectory [m].
WEIGHT_DISPLACEMENT = 1.2
#: Fling-v1's action ranges: start within 10 cm of the probing end pose; the end point ("goal")
#: x in [-0.3, 0.7] m, z in [0.3, 1.0] m; weights phase-compensated, each pushing the
#: trajectory by up to WEIGHT_DISPLACEMENT around its basis (the demonstrated fling needs up to
#: 0.94 of that); duration tau in [0.5, 2.5] s.
V1_ACTIONS = DMPActionMap(
    start_range=0.1,
    goal_x=(0.2, 0.5),
    goal_z=(0.65, 0.35),
    weight_range=V1_DMP.alpha * V1_DMP.spring * WEIGHT_DISPLACEMENT,
    duration=(1.5, 1.0),
    weight_scales=phase_compensated_scales(V1_DMP),
)
#: Fling-v1's hand-made fling of the absolute frame (x, z) [m] with segment durations [s]: from
#: the probing end pose up, forward, then down and back to the rear of the workspace at the
#: release height (the policies start from its DMP, :func:`demonstrated_action_v1`).
DEMONSTRATED_FLING_V1 = (((0.1, 0.9), (0.0, 1.0), (0.5, 1.0), (-0.3, 0.3)), (0.3, 0.35, 0.8))
#: Salt of the per-episode generator that draws the cloth and the start.
START_SEED_SALT = 13
#: Randomized material fields around the cotton-towel preset (documented ranges).
FLING_MATERIALS = MaterialRanges(
    areal_density=(0.15, 0.5),
    bending_stiffness=(5e-6, 2e-4),
    damping=None,
    friction=(0.3, 0.8),
    self_friction=None,
    normal_coefficient=(0.9, 1.3),
    lift_slope=(1.2, 1.9),
)


@dataclass(frozen=True)
class FlingV1Config:
    """Settings of ``clothlab/Fling-v1``.

    Attributes:
        length_range: Side of the square cloth [m], drawn per episode (the seed's range).
        fixed_length: Use this side in every episode (the seed's Single-length: 0.7).
        materials: Ranges of the material fields drawn per episode (``None``: the towel).
        probing: Run the probing motion and observe it (``False``: the seed's Static-start).
        resolution: Vertices per side of the cloth mesh.
        release_height: Lowest height of the absolute frame above the surface [m].
        hold_x: Absolute frame's x at the start (and origin of the x rewards) [m].
        hold_height: Absolute frame's height at the start [m].
        grasp_offset: Largest offset of a grasp point from its corner along each edge [m].
        slack_range: Gripper distance over the grasped width, drawn per episode [-].
        tilt: Largest height difference between the grippers [m].
        hang_settle_seconds: Time in which the grippers reach their slack and tilt [s].
        pre_swing_seconds: Duration of the random pre-swing [s].
        pre_swing_amplitude: Largest pre-swing amplitude in x [m].
        probe_seconds: Duration of the probing phase [s].
        probe_amplitude: Amplitude of the probing swing in x [m].
        place_seconds: Placement phase (at least the longest DMP) [s].
        settle_seconds: Settling after the placement phase [s].
        workspace_x: Reach of the absolute frame in x [m].
        max_height: Highest absolute frame [m].
        weights: Weights of the reward terms.
        divergence_penalty: Reward of an episode whose simulation diverged.
        image_size: Side of the top-down ``render()`` image [px] (not used for coverage).
        sim: Solver settings.
    """

    length_range: tuple[float, float] = (0.45, 0.7)
    fixed_length: float | None = None
    materials: MaterialRanges | None = FLING_MATERIALS
    probing: bool = True
    resolution: int = 15
    release_height: float = 0.3
    hold_x: float = 0.1
    hold_height: float = 0.9
    grasp_offset: float = 0.03
    slack_range: tuple[float, float] = (0.85, 1.0)
    tilt: float = 0.03
    hang_settle_seconds: float = 0.5
    pre_swing_seconds: float = 0.6
    pre_swing_amplitude: float = 0.06
    probe_seconds: float = 3.0
    probe_amplitude: float = 0.1
    place_seconds: float = 2.5
    settle_seconds: float = 1.5
    workspace_x: tuple[float, float] = (-0.3, 0.7)
    max_height: float = 1.0
    weights: FlingRewardWeights = field(default_factory=FlingRewardWeights)
    divergence_penalty: float = -1.0
    image_size: int = 64
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        low, high = self.length_range
        if not 0 < low <= high:
            raise ValueError(f"length_range must be 0 < low <= high [m], got {self.length_range}")
        if self.fixed_length is not None:
            require_positive("fixed_length", self.fixed_length)
        if self.resolution < 3:
            raise ValueError(f"resolution must be >= 3, got {self.resolution}")
        for name in ("release_height", "hold_height", "probe_seconds", "settle_seconds"):
            require_positive(name, getattr(self, name))
        if not self.release_height < self.hold_height <= self.max_height:
            raise ValueError(
                "need release_height < hold_height <= max_height [m], got "
                f"{self.release_height}, {self.hold_height}, {self.max_height}"
            )
        if self.place_seconds < V1_ACTIONS.bounds("duration")[1]:
            raise ValueError(
                f"place_seconds must cover the longest DMP ({V1_ACTIONS.bounds('duration')[1]} s)"
            )
        slack_low, slack_high = self.slack_range
        if not 0.5 <= slack_low <= slack_high <= 1.0:
            raise ValueError(f"slack_range must lie in [0.5, 1], got {self.slack_range}")
        if not 0.0 <= self.grasp_offset <= 0.1 or not 0.0 <= self.tilt <= 0.1:
            raise ValueError("grasp_offset and tilt must lie in [0, 0.1] m")


def demonstrated_action_v1(frame_dt: float = 1.0 / 60.0) -> np.ndarray:
    """The normalized action of :data:`DEMONSTRATED_FLING_V1`, shape (55,)."""
    return demonstrated_action(frame_dt, DEMONSTRATED_FLING_V1, V1_DMP, V1_ACTIONS)


def placement_path(
    weights: np.ndarray, start: np.ndarray, end: np.ndarray, duration: float, dt: float
) -> np.ndarray:
    """The placement trajectory of :data:`V1_DMP` that ends exactly at ``end``.

    The DMP is linear in its attractor ``g``: its position at ``duration`` is the position
    reached with ``g = end`` plus ``s (g - end)``, where ``s`` is the step response of the
    unforced system at ``duration``. So the attractor is shifted by ``(end - y(tau)) / s``
    (what the forcing term still pushes at ``tau``: the last bases' weights, up to
    :data:`WEIGHT_DISPLACEMENT`) and the trajectory is the superposition of the two
    rollouts, which ends at ``end`` to rounding.

    Args:
        weights: Forcing-term weights, shape (2, 25).
        start: Start (x, z) [m], shape (2,).
        end: Where the trajectory ends (x, z) [m], shape (2,).
        duration: tau [s].
        dt: Sample period [s].

    Returns:
        Positions at ``0, dt, ..., duration``, shape (T, 2).
    """
    batch_weights = np.stack([weights, np.zeros_like(weights)])
    starts = np.stack([start, np.zeros(2)])
    goals = np.stack([end, np.ones(2)])
    _, rollouts = rollout_batch(V1_DMP, batch_weights, starts, goals, duration, dt)
    path, unit = rollouts[:, 0], rollouts[:, 1]  # (T, 2) each; unit: response to g = 1
    shift = (np.asarray(end, float) - path[-1]) / unit[-1]
    return path + unit * shift
