"""Tactile edge tracing: slide along a cloth edge held between IR fingertips until a corner.

Seed ``003_6657a2c65b0f0622.txt`` (UnfoldIR): the gripper slides along the edge
at constant speed while a proportional controller keeps the dark cluster's centroid at a fixed
height in the sensor grid, ``v_perp = K_p (v_c - v_ref)``; tracing stops when the two-line fit
of the edge finds a corner, or when the cloth is about to slip out of the fingertips. There
is one best-effort attempt: a lost edge ends the tracing, it is not searched for again.

The controller is pure: it maps one reading to a velocity in the sensor frame and a status,
so it runs the same on a simulated fingertip and on a real one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clothlab.perception.tactile import MIN_CONTRAST, TactileEstimate, estimate

TRACING = "tracing"
CORNER = "corner"
SLIPPING = "slipping"
LOST = "lost"


@dataclass(frozen=True)
class TracingConfig:
    """Gains and stopping rules of the tracing servo.

    Attributes:
        speed: Sliding speed along the pad's ``u`` axis [m/s].
        gain: ``K_p`` of the height controller [1/s].
        max_correction: Largest speed across the edge [m/s].
        reference: Where the dark cluster's centroid is held along ``v`` [m]: about the
            centroid of the pad's lower half when the edge crosses the pad's centre.
        corner_score: Two-line score (:class:`clothlab.perception.tactile.Corner`) from which
            a kink in the edge is a corner [-].
        corner_angle: Least angle between the two half-lines of a corner [rad].
        min_dark_fraction: With fewer of the cells covered the cloth is about to slip out [-].
        min_contrast: Least difference of the dark and bright cluster means [counts].
    """

    speed: float = 0.03
    gain: float = 8.0
    max_correction: float = 0.05
    reference: float = -0.007
    corner_score: float = 0.5
    corner_angle: float = math.radians(45.0)
    min_dark_fraction: float = 0.15
    min_contrast: float = MIN_CONTRAST

    def __post_init__(self) -> None:
        for name in ("speed", "gain", "max_correction", "corner_score", "corner_angle"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")
        if not math.isfinite(self.reference):
            raise ValueError(f"reference must be finite [m], got {self.reference}")
        if not 0 <= self.min_dark_fraction < 1:
            raise ValueError(f"min_dark_fraction must lie in [0, 1), got {self.min_dark_fraction}")


@dataclass(frozen=True)
class TracingCommand:
    """One step of the servo.

    Attributes:
        velocity: Gripper velocity in the sensor plane ``(u, v)`` [m/s], shape (2,); zero once
            tracing has stopped.
        status: ``"tracing"``, ``"corner"``, ``"slipping"`` or ``"lost"``.
        estimate: The reading's threshold, centroid, edge and corner fit.
    """

    velocity: np.ndarray
    status: str
    estimate: TactileEstimate


def is_corner(reading: TactileEstimate, config: TracingConfig) -> bool:
    """Whether the edge between the fingertips turns by a corner."""
    corner = reading.corner
    return (
        corner is not None
        and corner.score >= config.corner_score
        and corner.angle >= config.corner_angle
    )


def tracing_step(values, centres, config: TracingConfig | None = None) -> TracingCommand:
    """The servo's command for one tactile reading.

    Args:
        values: Calibrated reading, shape (cells,) of 0..255.
        centres: Cell centres ``(u, v)`` [m], shape (cells, 2).
        config: Gains and stopping rules.
    """
    config = config or TracingConfig()
    reading = estimate(values, centres, config.min_contrast)
    stop = np.zeros(2)
    if reading.centroid is None:
        return TracingCommand(stop, LOST, reading)
    if reading.threshold.has_edge and reading.dark_fraction < config.min_dark_fraction:
        return TracingCommand(stop, SLIPPING, reading)
    if is_corner(reading, config):
        return TracingCommand(stop, CORNER, reading)
    correction = config.gain * (float(reading.centroid[1]) - config.reference)
    correction = float(np.clip(correction, -config.max_correction, config.max_correction))
    return TracingCommand(np.array([config.speed, correction]), TRACING, reading)
