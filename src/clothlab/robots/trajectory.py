"""Time parametrization of joint-space paths under speed and acceleration limits.

Each segment between waypoints follows one trapezoidal speed profile shared by all joints
(accelerate for a quarter of the segment, cruise for half, decelerate for the last quarter),
so the motion stays on the straight joint-space segment the planner checked, and stops at
every waypoint. The segment's duration is the shortest for which every joint keeps within its
limits: peak speed ``4 d / (3 T)`` and peak acceleration ``16 d / (3 T^2)`` for a joint moving
by ``d``. Stopping at waypoints is slower than time-optimal parametrization (TOPP) but needs
no solver and cannot leave the checked path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ACCELERATION_FRACTION = 0.25


@dataclass(frozen=True)
class Trajectory:
    """A timed joint-space path.

    Attributes:
        times: Arrival time at each waypoint [s], shape (K,), starting at 0.
        waypoints: Joint positions [rad], shape (K, J).
    """

    times: np.ndarray
    waypoints: np.ndarray

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.times[-1])

    def _locate(self, t: float) -> tuple[int, float]:
        t = float(np.clip(t, 0.0, self.duration))
        segment = int(
            np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2)
        )
        length = self.times[segment + 1] - self.times[segment]
        return segment, 0.0 if length <= 0 else (t - self.times[segment]) / length

    def position(self, t: float) -> np.ndarray:
        """Joint positions at time ``t`` [s] (clamped to the trajectory), shape (J,)."""
        if len(self.times) == 1:
            return self.waypoints[0].copy()
        segment, tau = self._locate(t)
        a, b = self.waypoints[segment], self.waypoints[segment + 1]
        return a + (b - a) * _profile(tau)

    def velocity(self, t: float) -> np.ndarray:
        """Joint velocities at time ``t`` [rad/s], shape (J,)."""
        if len(self.times) == 1:
            return np.zeros_like(self.waypoints[0])
        segment, tau = self._locate(t)
        length = self.times[segment + 1] - self.times[segment]
        a, b = self.waypoints[segment], self.waypoints[segment + 1]
        return (b - a) * _profile_rate(tau) / max(length, 1e-12)

    def sample(self, dt: float) -> np.ndarray:
        """Positions every ``dt`` seconds, the last waypoint included, shape (N, J)."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive [s], got {dt}")
        count = int(np.ceil(self.duration / dt)) + 1
        return np.array([self.position(min(k * dt, self.duration)) for k in range(count)])


def _profile(tau: float) -> float:
    """Normalized trapezoid: progress in [0, 1] at normalized time ``tau`` in [0, 1]."""
    f = ACCELERATION_FRACTION
    peak = 1.0 / (1.0 - f)
    if tau < f:
        return 0.5 * peak / f * tau * tau
    if tau <= 1.0 - f:
        return 0.5 * peak * f + peak * (tau - f)
    rest = 1.0 - tau
    return 1.0 - 0.5 * peak / f * rest * rest


def _profile_rate(tau: float) -> float:
    f = ACCELERATION_FRACTION
    peak = 1.0 / (1.0 - f)
    if tau < f:
        return peak * tau / f
    if tau <= 1.0 - f:
        return peak
    return peak * (1.0 - tau) / f


def time_parametrize(
    path: np.ndarray, max_speed: np.ndarray, max_acceleration: np.ndarray
) -> Trajectory:
    """Times the waypoints of ``path`` (shape (K, J)) under per-joint limits [rad/s],
    [rad/s^2] (shape (J,))."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or len(path) < 1:
        raise ValueError(f"path must have shape (K, J) with K >= 1, got {path.shape}")
    max_speed = np.broadcast_to(np.asarray(max_speed, dtype=float), path.shape[1:])
    max_acceleration = np.broadcast_to(np.asarray(max_acceleration, dtype=float), path.shape[1:])
    if np.any(max_speed <= 0) or np.any(max_acceleration <= 0):
        raise ValueError("speed and acceleration limits must be positive")
    f = ACCELERATION_FRACTION
    peak = 1.0 / (1.0 - f)
    times = [0.0]
    for a, b in zip(path[:-1], path[1:], strict=True):
        distance = np.abs(b - a)
        by_speed = peak * distance / max_speed
        by_acceleration = np.sqrt(peak / f * distance / max_acceleration)
        times.append(times[-1] + float(np.max(np.maximum(by_speed, by_acceleration))))
    return Trajectory(np.array(times), path.copy())
