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
        bending_interval: The implicit bending step (:mod:`clothlab.sim.bending`) is taken every
            this many substeps, over that many substeps' time (a backward-Euler step is stable
            at any length; its equilibrium does not depend on it). It must divide
            ``substeps``; it is the solver's most costly part. ``None``: 2 for an even number
            of substeps, else 1.
        gravity: Gravity vector [m/s^2].
        air_density: Density of air for the aerodynamic drag [kg/m^3].
        self_collision: Whether the cloth collides with itself.
        self_contact: ``"thin"``: vertex-triangle contact at the material's thickness, layers
            one thickness apart (:mod:`clothlab.sim.thin_contact`); ``"particles"``: the older
            particle-particle contact at ``self_collision_factor`` of the particle spacing,
            layers about that far apart (:mod:`clothlab.sim.collision`).
        self_collision_factor: Particle contact distance as a fraction of the mean rest edge
            length (``"particles"`` only). Particle-particle contact only keeps layers apart if
            a particle cannot slip through the gap between its neighbours in another layer,
            which needs a distance near the particle spacing.
        exclusion_factor: ``"particles"``: particles closer than this many contact distances
            in the flat rest shape never collide (they are neighbours in the cloth itself).
        skin_factor: ``"particles"``: Verlet-list skin as a fraction of the contact distance.
        contact_skin: ``"thin"``: Verlet-list skin [m]; vertex-triangle pairs within
            thickness + skin are listed and the list is rebuilt once vertices have moved
            relative to each other by more than it. It also bounds how far a vertex may travel
            in one substep without being able to tunnel through a layer.
        thin_exclusion: ``"thin"``: a vertex closer than this many mean edge lengths (in the
            rest shape) to a corner of a triangle never collides with that triangle [-].
        final_gap_fraction: ``"thin"``: after the constraint sweeps, a last pass keeps every
            listed vertex at least this fraction of the thickness on its side of its triangle,
            then pushes particles out of colliders and the table: a stack pressed harder than
            its thickness allows is compressed, never inverted or pushed through a support.
        crossing_patience: ``"thin"``: frames a layer crossing (a listed vertex found behind
            its triangle, well inside its outline) may last before the environment is flagged
            diverged; brief crossings at sharp creases are pushed back by the contact.
        max_pairs_per_particle: Capacity of the self-collision pair list.
        max_speed: A particle faster than this [m/s] marks its environment diverged.
        max_strain: An edge stretched by more than this fraction marks its environment diverged.
        strain_warning: Frames whose peak edge strain exceeds this fraction are counted
            (``ClothSim.overstretched_frames``): cloth does not stretch that far, but a pinch of
            a few particles dragged fast strains the edges next to it by 10-20 % for a frame or
            two, which is not worth ending an episode for.
    """

    frame_dt: float = 1.0 / 60.0
    substeps: int = 10
    iterations: int = 1
    strain_limiting: int = 16
    strain_tolerance: float = 0.005
    aero_interval: int = 5
    bending_interval: int | None = None
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    air_density: float = 1.2
    self_collision: bool = True
    self_contact: str = "thin"
    self_collision_factor: float = 0.75
    exclusion_factor: float = 2.0
    skin_factor: float = 1.0
    contact_skin: float = 0.008
    thin_exclusion: float = 1.5
    final_gap_fraction: float = 0.25
    crossing_patience: int = 30
    max_pairs_per_particle: int = 24
    max_speed: float = 60.0
    max_strain: float = 0.5
    strain_warning: float = 0.1

    @property
    def bending_substeps(self) -> int:
        """Substeps per implicit bending step (``bending_interval`` resolved)."""
        if self.bending_interval is not None:
            return int(self.bending_interval)
        return 2 if self.substeps % 2 == 0 else 1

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
        if self.bending_interval is not None and (
            int(self.bending_interval) != self.bending_interval
            or self.bending_interval < 1
            or self.substeps % self.bending_interval != 0
        ):
            raise ValueError(
                f"bending_interval must be an integer >= 1 dividing substeps ({self.substeps}), "
                f"got {self.bending_interval}"
            )
        if len(self.gravity) != 3 or not all(math.isfinite(g) for g in self.gravity):
            raise ValueError(f"gravity must be three finite numbers, got {self.gravity}")
        if not (math.isfinite(self.strain_tolerance) and 0 <= self.strain_tolerance < 0.5):
            raise ValueError(f"strain_tolerance must lie in [0, 0.5), got {self.strain_tolerance}")
        if self.self_contact not in ("thin", "particles"):
            raise ValueError(
                f"self_contact must be 'thin' or 'particles', got {self.self_contact!r}"
            )
        if not (math.isfinite(self.contact_skin) and self.contact_skin > 0):
            raise ValueError(f"contact_skin must be a positive length [m], got {self.contact_skin}")
        if not (math.isfinite(self.final_gap_fraction) and 0 <= self.final_gap_fraction <= 1):
            raise ValueError(
                f"final_gap_fraction must lie in [0, 1], got {self.final_gap_fraction}"
            )
        for name in (
            "air_density",
            "self_collision_factor",
            "exclusion_factor",
            "skin_factor",
            "thin_exclusion",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be non-negative, got {value}")
        if int(self.crossing_patience) != self.crossing_patience or self.crossing_patience < 0:
            raise ValueError(
                f"crossing_patience must be an integer >= 0 [frames], got {self.crossing_patience}"
            )
        if self.max_pairs_per_particle < 1:
            raise ValueError("max_pairs_per_particle must be >= 1")
        if not (math.isfinite(self.strain_warning) and 0 < self.strain_warning <= self.max_strain):
            raise ValueError(
                f"strain_warning must lie in (0, max_strain], got {self.strain_warning}"
            )
        if not (self.max_speed > 0 and self.max_strain > 0):
            raise ValueError("max_speed and max_strain must be positive")
