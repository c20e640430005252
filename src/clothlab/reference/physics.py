"""Standard physical experiments on the cloth solver, with their analytic expectations.

Each function sets up one experiment a reviewer can check by hand, runs it and returns what
was measured next to what physics predicts. ``tests/test_physics.py`` asserts on them and
``benchmarks/physics_checks.py`` prints them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from clothlab.cloth import ClothSpec, Material, Rectangle
from clothlab.sim import Box, ClothSim, SimConfig
from clothlab.sim.aero import normal_coefficient

GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True)
class Measured:
    """A measured quantity next to its analytic expectation."""

    name: str
    measured: float
    expected: float
    unit: str

    @property
    def relative_error(self) -> float:
        return abs(self.measured - self.expected) / abs(self.expected)


def peirce_bending_length(overhang: float, angle: float) -> float:
    """Peirce's bending length from a cantilever's overhang [m] and chord angle [rad]:
    ``c = l * (cos(theta / 2) / (8 tan(theta)))^(1/3)`` (ASTM D1388)."""
    return overhang * (math.cos(0.5 * angle) / (8.0 * math.tan(angle))) ** (1.0 / 3.0)


def cantilever(
    material: Material,
    resolution: int = 20,
    config: SimConfig | None = None,
    settle_seconds: float = 3.0,
    clamped: bool = True,
) -> Measured:
    """The textile cantilever test (ASTM D1388) on a square cloth.

    A square of side twice the overhang ``l = 2 c`` (``c = (B / (rho g))^(1/3)``, the
    expected bending length; three times, unclamped) lies on a box platform with ``l`` of it
    sticking out over the edge. After it settles, the chord from the platform edge to the free
    edge gives the angle ``theta`` and Peirce's formula the measured bending length (at 41.5
    degrees it is l / 2).

    Args:
        material: The cloth's material (damped to 8 1/s here, so that it settles).
        resolution: Vertices per side.
        config: Solver settings.
        settle_seconds: Time to settle [s].
        clamped: Hold the part on the platform, as the tester's weight bar does; otherwise it
            only rests there and the bending moment at the edge is carried by contact, which
            the solver resolves by splitting (bending, then contact), softer at the edge.

    Returns:
        Measured and expected bending length [m].
    """
    expected = material.bending_length
    overhang = 2.0 * expected
    side = (2.0 if clamped else 3.0) * overhang
    settled = replace(material.without_air(), damping=8.0)
    spec = ClothSpec(Rectangle(side, side, (resolution, resolution)), settled)
    top = 0.5
    platform = Box(half_extents=(1.0, 1.0, 0.05), position=(-1.0, 0.0, top - 0.05), friction=2.0)
    sim = ClothSim(spec, grippers=1, colliders=[platform], table_height=0.0, config=config)
    start = sim.flat_positions(height=top + 0.5 * material.thickness)
    start[..., 0] += overhang - 0.5 * side  # the free edge at x = overhang
    sim.reset(start)
    if clamped:
        sim.clamp(0, start[..., 0] <= 0.0)
    sim.step(int(round(settle_seconds / sim.config.frame_dt)))
    x = sim.positions[0]
    # The clamp ends at the last held column, which on an even grid lies half a spacing
    # behind the platform edge: measure the overhang and the chord from there.
    root = float(start[0, start[0, :, 0] <= 0.0, 0].max()) if clamped else 0.0
    free_edge = x[np.isclose(start[0, :, 0], start[0, :, 0].max())]
    tip = free_edge.mean(axis=0)
    drop = (top + 0.5 * material.thickness) - tip[2]
    angle = math.atan2(drop, tip[0] - root)
    return Measured(
        f"bending length, {resolution}x{resolution}",
        peirce_bending_length(float(start[0, :, 0].max()) - root, angle),
        expected,
        "m",
    )


def terminal_velocity(
    material: Material, side: float = 0.3, resolution: int = 15, seconds: float = 2.0
) -> Measured:
    """A horizontal sheet falling flat in still air: its speed after ``seconds`` against
    ``sqrt(2 m g / (rho A C_90))``."""
    shape = Rectangle(side, side, (resolution, resolution))
    spec = ClothSpec(shape, replace(material, damping=0.0))
    sim = ClothSim(spec, grippers=0, table_height=-1e3)
    sim.reset(sim.flat_positions(height=0.0))
    sim.step(int(round(seconds / sim.config.frame_dt)))
    speed = -float(sim.velocities[0, :, 2].mean())
    mass_per_area = material.areal_density
    density = sim.config.air_density
    expected = math.sqrt(2.0 * mass_per_area * GRAVITY / (density * material.normal_coefficient))
    return Measured("terminal velocity", speed, expected, "m/s")


def steady_glide(material: Material, pitch: float) -> tuple[float, float, float]:
    """The steady glide of a rigid flat plate held at ``pitch`` [rad] nose-down in this air
    model: the resultant of normal force and skin friction is vertical.

    Horizontal balance gives ``C_N(alpha) = C_f / tan(pitch)``; the glide path is
    ``gamma = pitch + alpha`` below horizontal and the speed follows from the vertical balance
    ``q (C_N cos(pitch) + C_f sin(pitch)) = rho_A g``.

    Returns:
        ``(glide_ratio, path_angle, speed)``: horizontal travel per drop [-], ``gamma``
        [rad] and speed [m/s], at the air density 1.2 kg/m^3.
    """
    target = material.skin_friction / math.tan(pitch)
    low, high = 0.0, 0.5 * math.pi
    for _ in range(60):
        middle = 0.5 * (low + high)
        value = normal_coefficient(
            math.sin(middle), material.lift_slope, material.normal_coefficient
        )
        low, high = (middle, high) if value < target else (low, middle)
    alpha = 0.5 * (low + high)
    gamma = pitch + alpha
    force_coefficient = target * math.cos(pitch) + material.skin_friction * math.sin(pitch)
    speed = math.sqrt(2.0 * material.areal_density * GRAVITY / (1.2 * force_coefficient))
    return 1.0 / math.tan(gamma), gamma, speed


def glide(
    material: Material,
    pitch_deg: float = 8.0,
    side: float = 0.2,
    resolution: int = 11,
    seconds: float = 0.3,
) -> Measured:
    """A stiff sheet launched on its steady glide path: horizontal travel over drop against
    the glide ratio :func:`steady_glide` predicts. Without lift (a normal force growing as
    sin^2 of the angle) the sheet would drop several times faster."""
    ratio, gamma, speed = steady_glide(material, math.radians(pitch_deg))
    spec = ClothSpec(
        Rectangle(side, side, (resolution, resolution)),
        replace(material, damping=0.0, bending_stiffness=0.05),
    )
    sim = ClothSim(spec, grippers=0, table_height=-1e3, config=SimConfig(self_collision=False))
    pitch = math.radians(pitch_deg)
    rest = sim.mesh.rest_positions
    start = np.zeros((1, sim.num_particles, 3))
    start[0, :, 0] = rest[:, 0] * math.cos(pitch)
    start[0, :, 1] = rest[:, 1]
    start[0, :, 2] = -rest[:, 0] * math.sin(pitch)
    velocity = np.zeros_like(start)
    velocity[..., 0] = speed * math.cos(gamma)
    velocity[..., 2] = -speed * math.sin(gamma)
    sim.reset(start, velocity)
    sim.step(int(round(seconds / sim.config.frame_dt)))
    moved = sim.positions[0].mean(axis=0) - start[0].mean(axis=0)
    return Measured(f"glide ratio at {pitch_deg:g} deg pitch", moved[0] / -moved[2], ratio, "")
