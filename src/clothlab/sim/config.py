"""Solver configuration."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SimConfig:
    """Settings of the XPBD solver shared by all environments of a batch.

    Attributes:
        frame_dt: Duration of one :meth:`ClothSim.step` frame [s].
        substeps: Solver substeps per frame. Small substeps with one iteration each converge
            better than few substeps with many iterations (Macklin et al., "Small Steps in
            Physics Simulation", 2019).
        iterations: Constraint iterations per substep (above 1, XPBD multipliers are kept).
        strain_limiting: Most strain-limiting sweeps per substep. After the contacts, edges
            stretched beyond ``1 + strain_tolerance`` are shortened to that limit, sweep after
            sweep until no edge exceeds twice the tolerance. Most substeps need one sweep;
            impacts and whipping edges need more, so the cost follows the difficulty.
        strain_tolerance: Edge strain the limiter allows [-].
        aero_interval: Aerodynamic drag is evaluated every this many substeps, with a
            correspondingly longer time step; air forces change slowly, the triangle loop is
            as costly as a constraint sweep.
        gravity: Gravity vector [m/s^2].
        air_density: Density of air for the aerodynamic drag [kg/m^3].
        self_collision: Whether cloth particles collide with each other.
        self_collision_factor: Self-collision distance as a fraction of the mean rest edge
            length. Particle-particle contact only keeps layers apart if a particle cannot slip
            through the gap between its neighbours in another layer, which needs a distance near
            the particle spacing rather than the physical thickness (see ``docs`` in
            :mod:`clothlab.sim.collision`).
        exclusion_factor: Particles closer than this many self-collision distances in the flat
            rest shape never collide with each other: they are neighbours in the cloth itself.
        skin_factor: Verlet-list skin as a fraction of the self-collision distance; the pair list
            is rebuilt only when particles have moved relative to each other by more than it.
        max_pairs_per_particle: Capacity of the self-collision pair list.
        max_speed: A particle faster than this [m/s] marks its environment diverged.
        max_strain: An edge stretched by more than this fraction marks its environment diverged.
    """

    frame_dt: float = 1.0 / 60.0
    substeps: int = 10
    iterations: int = 1
    strain_limiting: int = 16
    strain_tolerance: float = 0.005
    aero_interval: int = 5
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    air_density: float = 1.2
    self_collision: bool = True
    self_collision_factor: float = 0.75
    exclusion_factor: float = 2.0
    skin_factor: float = 1.0
    max_pairs_per_particle: int = 24
    max_speed: float = 60.0
    max_strain: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.frame_dt) and self.frame_dt > 0):
            raise ValueError(f"frame_dt must be positive, got {self.frame_dt}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {self.substeps}")
        if int(self.iterations) != self.iterations or self.iterations < 1:
            raise ValueError(f"iterations must be an integer >= 1, got {self.iterations}")
        if int(self.strain_limiting) != self.strain_limiting or self.strain_limiting < 0:
            raise ValueError(f"strain_limiting must be an integer >= 0, got {self.strain_limiting}")
        if int(self.aero_interval) != self.aero_interval or self.aero_interval < 1:
            raise ValueError(f"aero_interval must be an integer >= 1, got {self.aero_interval}")
        if len(self.gravity) != 3 or not all(math.isfinite(g) for g in self.gravity):
            raise ValueError(f"gravity must be three finite numbers, got {self.gravity}")
        if not (math.isfinite(self.strain_tolerance) and 0 <= self.strain_tolerance < 0.5):
            raise ValueError(f"strain_tolerance must lie in [0, 0.5), got {self.strain_tolerance}")
        for name in ("air_density", "self_collision_factor", "exclusion_factor", "skin_factor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be non-negative, got {value}")
        if self.max_pairs_per_particle < 1:
            raise ValueError("max_pairs_per_particle must be >= 1")
        if not (self.max_speed > 0 and self.max_strain > 0):
            raise ValueError("max_speed and max_strain must be positive")
