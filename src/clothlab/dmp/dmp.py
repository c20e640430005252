"""Discrete dynamic movement primitives (Ijspeert et al. 2013), batched over many DMPs.

Transformation system, per dimension, with duration (temporal scale) ``tau`` [s]::

    tau^2 y'' = alpha (beta (g - y) - tau y') + f(x)
    x(t)      = exp(-alpha_x t / tau)                      (canonical system, x(0) = 1)
    f(x)      = s x sum_i psi_i(x) w_i / sum_i psi_i(x)
    psi_i(x)  = exp(-h_i (x - c_i)^2)

The basis centres ``c_i`` are the phase at equally spaced times over the movement and each
width is chosen so that neighbouring bases overlap at ``basis_overlap`` (as
``movement-primitives`` does). ``s`` is 1 by default; with ``goal_scaling`` it is the ratio of
the new to the demonstrated amplitude ``(g - y0) / (g_demo - y0_demo)`` per dimension (the
``(g - y0)`` factor of Ijspeert's form; 1 where the demonstration has no amplitude, e.g. the
height of a lift that starts and ends on the table).

Written by hand because the rollout must be batched over thousands of (DMP, start, goal)
triples per control step; ``movement-primitives`` integrates one DMP at a time and is the test
oracle (``tests/test_dmp.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from clothlab import numerics
from clothlab.checks import require_fields, require_positive


@dataclass(frozen=True)
class DMPConfig:
    """Constants of the DMP (defaults: seed 002, III.D).

    Attributes:
        alpha: Gain of the transformation system (alpha_a).
        beta: Spring constant; ``None`` means ``alpha / 4`` (critically damped).
        alpha_x: Decay of the canonical system (phase ``exp(-alpha_x)`` at the end).
        num_basis: Gaussian basis functions per dimension.
        basis_overlap: Value of a basis function at its neighbour's centre, in (0, 1).
        goal_scaling: Scale the forcing term with the amplitude ``g - y0`` (Ijspeert).
        fit: ``"lwr"`` (locally weighted regression, one weight per basis) or ``"ridge"``
            (a joint least-squares fit of all weights, as ``movement-primitives`` does).
        regularization: Ridge coefficient of the fit.
        integration_dt: Internal step of the semi-implicit Euler integration [s].
    """

    alpha: float = 25.0
    beta: float | None = None
    alpha_x: float = 1.0
    num_basis: int = 25
    basis_overlap: float = 0.1
    goal_scaling: bool = False
    fit: Literal["lwr", "ridge"] = "lwr"
    regularization: float = 1e-10
    integration_dt: float = 0.001

    def __post_init__(self) -> None:
        require_fields(self, positive=("alpha", "alpha_x", "integration_dt"))
        if self.beta is not None:
            require_positive("beta", self.beta)
        if self.num_basis < 2:
            raise ValueError(f"num_basis must be >= 2, got {self.num_basis}")
        if not 0.0 < self.basis_overlap < 1.0:
            raise ValueError(f"basis_overlap must lie in (0, 1), got {self.basis_overlap}")
        if self.fit not in ("lwr", "ridge"):
            raise ValueError(f"fit must be 'lwr' or 'ridge', got {self.fit!r}")
        if not self.regularization >= 0.0:
            raise ValueError("regularization must be >= 0")

    @property
    def spring(self) -> float:
        """The spring constant beta (alpha / 4 unless set)."""
        return self.alpha / 4.0 if self.beta is None else float(self.beta)

    def phase(self, t: np.ndarray, duration: float) -> np.ndarray:
        """Canonical phase ``x(t)`` for times ``t`` [s] of a movement lasting ``duration``."""
        return numerics.exp(-self.alpha_x * np.asarray(t, dtype=float) / duration)

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres and widths of the basis functions in phase, each shape (num_basis,)."""
        centres = numerics.exp(-self.alpha_x * np.linspace(0.0, 1.0, self.num_basis))
        widths = np.empty(self.num_basis)
        widths[:-1] = -numerics.log(self.basis_overlap) / np.diff(centres) ** 2
        widths[-1] = widths[-2]
        return centres, widths

    def features(self, x: np.ndarray) -> np.ndarray:
        """Normalized basis activations times phase, shape (..., num_basis)."""
        centres, widths = self.basis()
        x = np.asarray(x, dtype=float)[..., None]
        psi = numerics.exp(-widths * (x - centres) ** 2)
        return x * psi / psi.sum(axis=-1, keepdims=True)


@dataclass(frozen=True, eq=False)
class DMP:
    """A learned DMP over ``num_dims`` dimensions.

    Attributes:
        weights: Forcing-term weights, shape (num_dims, num_basis).
        start: Start of the demonstration, shape (num_dims,).
        goal: End of the demonstration, shape (num_dims,).
        duration: Duration of the demonstration [s].
        config: The constants.
    """

    weights: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    duration: float
    config: DMPConfig = field(default_factory=DMPConfig)

    @property
    def num_dims(self) -> int:
        return int(self.weights.shape[0])

    @classmethod
    def fit(cls, times: np.ndarray, positions: np.ndarray, config: DMPConfig | None = None) -> DMP:
        """Learns a DMP from one demonstration.

        Args:
            times: Sample times [s], increasing, shape (T,).
            positions: Demonstrated positions, shape (T, num_dims).
            config: The constants.

        Returns:
            The DMP; its rollout from the demonstration's start to its goal over its duration
            reproduces the demonstration.
        """
        config = config or DMPConfig()
        times = np.asarray(times, dtype=float)
        positions = np.asarray(positions, dtype=float)
        if positions.ndim != 2 or times.shape != (positions.shape[0],):
            raise ValueError(
                f"times must have shape (T,) and positions (T, num_dims), got {times.shape} "
                f"and {positions.shape}"
            )
        if len(times) < 3 or not np.all(np.diff(times) > 0):
            raise ValueError("times must hold at least 3 strictly increasing samples")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(positions))):
            raise ValueError("the demonstration contains NaN or infinite values")
        duration = float(times[-1] - times[0])
        t = times - times[0]
        velocity = np.gradient(positions, t, axis=0)
        velocity[-1] = 0.0
        acceleration = np.gradient(velocity, t, axis=0)
        acceleration[-1] = 0.0
        start, goal = positions[0], positions[-1]
        target = duration**2 * acceleration - config.alpha * (
            config.spring * (goal - positions) - duration * velocity
        )  # (T, D): the force the forcing term must produce
        x = config.phase(t, duration)
        if config.fit == "ridge":
            design = config.features(x)  # (T, K)
            gram = design.T @ design + config.regularization * np.eye(config.num_basis)
            weights = np.linalg.solve(gram, design.T @ target).T
        else:
            centres, widths = config.basis()
            psi = numerics.exp(-widths * (x[:, None] - centres) ** 2)  # (T, K)
            numerator = (psi * x[:, None]).T @ target  # (K, D)
            denominator = (psi * x[:, None] ** 2).sum(axis=0) + config.regularization
            weights = (numerator / denominator[:, None]).T
        return cls(weights, start.copy(), goal.copy(), duration, config)

    def rollout(
        self,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration: float | None = None,
        dt: float = 0.01,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Generates the movement for a (batch of) start and goal.

        Args:
            start: Start positions, shape (num_dims,) or (B, num_dims); default: the demo's.
            goal: Goal positions, same shape as ``start``; default: the demo's.
            duration: Duration [s] (temporal scaling); default: the demo's.
            dt: Output sample period [s].

        Returns:
            Times [s], shape (T,), and positions, shape (T, num_dims) or (T, B, num_dims).
        """
        start = self.start if start is None else np.asarray(start, dtype=float)
        goal = self.goal if goal is None else np.asarray(goal, dtype=float)
        single = start.ndim == 1
        start2, goal2 = np.atleast_2d(start), np.atleast_2d(goal)
        times, path = rollout_batch(
            self.config,
            np.broadcast_to(self.weights, (len(start2),) + self.weights.shape),
            start2,
            goal2,
            self.duration if duration is None else duration,
            dt,
            demo_amplitude=np.broadcast_to(self.goal - self.start, start2.shape),
        )
        return times, path[:, 0] if single else path


def rollout_batch(
    config: DMPConfig,
    weights: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    duration: float,
    dt: float,
    demo_amplitude: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrates B DMPs at once (semi-implicit Euler at ``config.integration_dt``).

    Args:
        config: Constants shared by the batch.
        weights: Forcing-term weights, shape (B, num_dims, num_basis).
        start: Start positions, shape (B, num_dims).
        goal: Goal positions, shape (B, num_dims).
        duration: Movement duration [s].
        dt: Output sample period [s].
        demo_amplitude: ``goal - start`` of each demonstration, shape (B, num_dims); needed
            only with ``config.goal_scaling``.

    Returns:
        Times ``0, dt, ...`` up to ``duration`` [s], shape (T,), and positions, shape
        (T, B, num_dims); the first sample is ``start``.
    """
    weights = np.asarray(weights, dtype=float)
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    if weights.ndim != 3 or weights.shape[2] != config.num_basis:
        raise ValueError(
            f"weights must have shape (B, num_dims, {config.num_basis}), got {weights.shape}"
        )
    if start.shape != weights.shape[:2] or goal.shape != start.shape:
        raise ValueError(
            f"start and goal must have shape {weights.shape[:2]}, got {start.shape} and "
            f"{goal.shape}"
        )
    if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
        raise ValueError("start and goal must be finite")
    require_positive("duration", duration)
    require_positive("dt", dt)
    scale = np.ones_like(start)
    if config.goal_scaling:
        if demo_amplitude is None:
            raise ValueError("goal_scaling needs the demonstrations' amplitudes")
        demo_amplitude = np.asarray(demo_amplitude, dtype=float)
        moving = np.abs(demo_amplitude) > 1e-6
        scale = np.where(moving, (goal - start) / np.where(moving, demo_amplitude, 1.0), 1.0)
    times = np.arange(0.0, duration + 0.5 * dt, dt)
    out = np.empty((len(times),) + start.shape)
    out[0] = start
    y, v = start.copy(), np.zeros_like(start)
    alpha, beta, tau = config.alpha, config.spring, float(duration)
    t = 0.0
    for k in range(1, len(times)):
        while t < times[k] - 1e-12:
            h = min(config.integration_dt, times[k] - t)
            t += h
            forcing = scale * np.einsum("bdk,k->bd", weights, config.features(config.phase(t, tau)))
            acceleration = (alpha * (beta * (goal - y) - tau * v) + forcing) / tau**2
            v += h * acceleration
            y += h * v
        out[k] = y
    return times, out
