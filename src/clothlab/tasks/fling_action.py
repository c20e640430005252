"""The fling's action: 55 normalized numbers <-> DMP parameters of the absolute X-Z motion.

``[y0 (2), g (2), w (25 x 2), tau]``: the DMP start relative to the pose at the end of
probing, the goal, the forcing-term weights and the duration, each mapped affinely from
[-1, 1] by the constants below (seed ``000_d62a6d0bedc103ee.txt`` learns these parameters
with PPO).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clothlab.dmp import DMPConfig

NUM_BASIS = 25
ACTION_DIM = 2 + 2 + 2 * NUM_BASIS + 1  # 55

# The affine map between normalized actions in [-1, 1] and DMP parameters (decode/encode).
START_RANGE = 0.1  # [m]: the DMP start lies within this of the pose at the end of probing
GOAL_X_CENTRE, GOAL_X_HALF_RANGE = 0.45, 0.45  # [m]: goal x in [0, 0.9]
GOAL_Z_CENTRE, GOAL_Z_HALF_RANGE = 0.35, 0.30  # [m]: goal z in [0.05, 0.65]
WEIGHT_RANGE = 300.0  # forcing-term weights in [-300, 300]
DURATION_CENTRE, DURATION_HALF_RANGE = 2.0, 1.0  # [s]: DMP duration in [1, 3]


@dataclass(frozen=True)
class DMPActionMap:
    """The affine map between normalized actions in [-1, 1] and DMP parameters.

    Attributes:
        start_range: The DMP start lies within this of the pose at the end of probing [m].
        goal_x: Centre and half range of the goal's x [m].
        goal_z: Centre and half range of the goal's z [m].
        weight_range: Forcing-term weights lie in [-weight_range, weight_range] (times
            ``weight_scales``).
        duration: Centre and half range of the DMP duration [s].
        weight_scales: Per-basis multipliers of the weights, shape (num_basis,), or ``None``
            for 1 (see :func:`phase_compensated_scales`).
    """

    start_range: float = START_RANGE
    goal_x: tuple[float, float] = (GOAL_X_CENTRE, GOAL_X_HALF_RANGE)
    goal_z: tuple[float, float] = (GOAL_Z_CENTRE, GOAL_Z_HALF_RANGE)
    weight_range: float = WEIGHT_RANGE
    duration: tuple[float, float] = (DURATION_CENTRE, DURATION_HALF_RANGE)
    weight_scales: tuple[float, ...] | None = None

    @property
    def _scales(self) -> np.ndarray:
        if self.weight_scales is None:
            return np.ones(NUM_BASIS)
        return np.asarray(self.weight_scales, dtype=float)

    @staticmethod
    def _affine(values: np.ndarray, centre_half: tuple[float, float]) -> np.ndarray:
        centre, half = centre_half
        return centre + half * values

    @staticmethod
    def _normalize(values, centre_half: tuple[float, float]):
        centre, half = centre_half
        return (np.asarray(values, float) - centre) / half

    def bounds(self, name: str) -> tuple[float, float]:
        """``(low, high)`` of ``goal_x``, ``goal_z`` or ``duration``."""
        centre, half = getattr(self, name)
        return centre - half, centre + half

    def decode(self, action: np.ndarray, probe_end: np.ndarray) -> dict[str, np.ndarray]:
        """DMP parameters of normalized actions, shape (E, 55), from the absolute X-Z poses
        at the end of probing [m], shape (E, 2): ``start`` (E, 2), ``goal`` (E, 2),
        ``weights`` (E, 2, 25) and ``duration`` (E,) [s], each within its range."""
        action = np.asarray(action, dtype=float)
        return {
            "start": probe_end + self.start_range * action[:, 0:2],
            "goal": np.column_stack(
                [self._affine(action[:, 2], self.goal_x), self._affine(action[:, 3], self.goal_z)]
            ),
            "weights": self.weight_range * action[:, 4:54].reshape(-1, 2, NUM_BASIS) * self._scales,
            "duration": self._affine(action[:, 54], self.duration),
        }

    def encode(
        self, start_offset: np.ndarray, goal: np.ndarray, weights: np.ndarray, duration: float
    ) -> np.ndarray:
        """The normalized action of DMP parameters (inverse of :meth:`decode`), shape (55,);
        values beyond [-1, 1] mean the parameters are out of range."""
        return np.concatenate(
            [
                np.asarray(start_offset, float) / self.start_range,
                [self._normalize(goal[0], self.goal_x), self._normalize(goal[1], self.goal_z)],
                (np.asarray(weights, float) / self._scales).reshape(-1) / self.weight_range,
                [self._normalize(duration, self.duration)],
            ]
        )


def phase_compensated_scales(dmp: DMPConfig) -> tuple[float, ...]:
    """Per-basis weight multipliers ``1 / c_i`` (``c_i`` the basis centres' phases).

    The forcing term is ``x`` times the weights, so a weight's push on the trajectory shrinks
    with the phase: a demonstrated fling at ``alpha_x = 6`` needs weights 20 times larger late
    in the movement than early. Divided by the phase, a normalized weight means the same
    quasi-static displacement, ``weight_range / (alpha beta)`` metres, wherever its basis sits.
    """
    centres, _ = dmp.basis()
    return tuple(float(v) for v in 1.0 / centres)


#: Fling-v0's map (its DMP keeps the forcing term active at the end: alpha_x = 1).
V0_ACTIONS = DMPActionMap()


def decode_action(action: np.ndarray, probe_end: np.ndarray) -> dict[str, np.ndarray]:
    """DMP parameters of normalized actions (Fling-v0).

    Args:
        action: Normalized actions in [-1, 1], shape (E, 55).
        probe_end: Absolute X-Z pose at the end of probing [m], shape (E, 2).

    Returns:
        ``start`` (E, 2): within 10 cm of ``probe_end``; ``goal`` (E, 2): x in [0, 0.9] m,
        z in [0.05, 0.65] m; ``weights`` (E, 2, 25): forcing-term weights in [-300, 300];
        ``duration`` (E,): in [1, 3] s. (Fling-v0's DMP, alpha_x = 1, does not end at its
        goal: see :data:`clothlab.tasks.fling_v1.V1_DMP`.)
    """
    return V0_ACTIONS.decode(action, probe_end)


def encode_action(
    start_offset: np.ndarray, goal: np.ndarray, weights: np.ndarray, duration: float
) -> np.ndarray:
    """The normalized action of DMP parameters (inverse of :func:`decode_action`).

    Args:
        start_offset: DMP start relative to the probing end pose [m], shape (2,).
        goal: DMP goal (x, z) [m], shape (2,).
        weights: Forcing-term weights, shape (2, 25).
        duration: DMP duration [s].

    Returns:
        The action, shape (55,); values beyond [-1, 1] mean the parameters are out of range.
    """
    return V0_ACTIONS.encode(start_offset, goal, weights, duration)


#: A hand-made fling of the absolute frame (x, z) [m] with segment durations [s]: up, forward,
#: then down and back so the cloth lays itself out beyond the held edge.
DEMONSTRATED_FLING = (((0.0, 0.85), (0.0, 1.1), (0.4, 1.1), (0.0, 0.05)), (0.5, 0.4, 0.7))


def demonstrated_action(
    frame_dt: float = 1.0 / 60.0,
    fling: tuple = DEMONSTRATED_FLING,
    dmp: DMPConfig | None = None,
    actions: DMPActionMap = V0_ACTIONS,
) -> np.ndarray:
    """The normalized action of a hand-made fling (default :data:`DEMONSTRATED_FLING`)
    encoded as a DMP (seed 000's conclusion: start the policy from a demonstrated
    trajectory), shape (55,). The fling's first waypoint must be where probing ends (Fling-v0:
    (0, hold_height = 0.85)): the action's start offset is zero.

    Args:
        frame_dt: Sample period of the demonstration [s].
        fling: ``(waypoints (x, z) [m], segment durations [s])``, minimum-jerk segments.
        dmp: The DMP constants (default: Fling-v0's, 25 basis functions, alpha_x = 1).
        actions: The action map to encode with.
    """
    from clothlab.dmp import DMP
    from clothlab.primitives.trajectory import minimum_jerk

    waypoints, seconds = fling
    parts = [np.array([waypoints[0]], dtype=float)]
    for a, b, duration in zip(waypoints[:-1], waypoints[1:], seconds, strict=True):
        parts.append(minimum_jerk(np.array(a), np.array(b), int(round(duration / frame_dt))))
    path = np.concatenate(parts)
    fitted = DMP.fit(np.arange(len(path)) * frame_dt, path, dmp or DMPConfig(num_basis=NUM_BASIS))
    action = actions.encode(np.zeros(2), path[-1], fitted.weights, fitted.duration)
    if np.any(np.abs(action) > 1.0):
        raise ValueError("the demonstrated fling does not fit the action bounds")
    return action
