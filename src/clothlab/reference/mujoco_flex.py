"""The same square cloth as a MuJoCo 2-D flex, for cross-checks and the speed benchmark.

Needs the ``mujoco`` extra (``pip install 'clothlab[mujoco]'``, MuJoCo 4.0.1). Facts that shape
this module: flex elasticity needs ``integrator="discrete"``; ``young="1e6"`` behaves like
cloth where MuJoCo's example value 2e4 behaves like rubber; the CG solver was 2-3x faster than
Newton for cloth; vertices of a ``flexcomp`` grid are bodies with three slide joints each, so a
state is set through ``qpos``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _import_mujoco():
    try:
        import mujoco
    except ImportError as error:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the MuJoCo reference needs the mujoco extra: pip install 'clothlab[mujoco]'"
        ) from error
    return mujoco


@dataclass(frozen=True)
class FlexClothConfig:
    """A square flex cloth on a table.

    Attributes:
        side: Side of the square [m].
        resolution: Vertices per side.
        mass: Total mass [kg].
        young: Young's modulus of the elastic shell [Pa].
        poisson: Poisson ratio [-].
        thickness: Shell thickness for the elasticity [m].
        radius: Contact radius of the flex [m].
        timestep: Simulation time step [s].
        iterations: Most constraint-solver (CG) iterations per step (MuJoCo's default 100).
        tolerance: Solver tolerance for early termination (MuJoCo's default 1e-8).
        self_collision: Whether the flex collides with itself.
        friction: Sliding friction against the table [-].
        memory_mb: MuJoCo's arena size [MB] (contact-rich 32x32 scenes need more than the
            default).
    """

    side: float = 0.5
    resolution: int = 20
    mass: float = 0.1
    young: float = 1e6
    poisson: float = 0.2
    thickness: float = 1e-3
    radius: float = 0.0015
    timestep: float = 0.002
    iterations: int = 100
    tolerance: float = 1e-8
    self_collision: bool = True
    friction: float = 0.5
    memory_mb: int = 256

    def xml(self) -> str:
        spacing = self.side / (self.resolution - 1)
        selfcollide = "auto" if self.self_collision else "none"
        n = self.resolution
        return f"""
<mujoco model="clothlab-reference">
  <size memory="{self.memory_mb}M"/>
  <option timestep="{self.timestep}" integrator="discrete" solver="CG"
          iterations="{self.iterations}" tolerance="{self.tolerance}"/>
  <worldbody>
    <geom type="plane" size="5 5 0.1" friction="{self.friction} 0.005 0.0001"/>
    <flexcomp name="cloth" type="grid" count="{n} {n} 1" spacing="{spacing} {spacing} 1"
              pos="0 0 1" mass="{self.mass}" radius="{self.radius}" dim="2">
      <edge equality="false"/>
      <elasticity young="{self.young}" poisson="{self.poisson}" thickness="{self.thickness}"
                  elastic2d="both"/>
      <contact selfcollide="{selfcollide}" condim="3" friction="{self.friction} 0.005 0.0001"/>
    </flexcomp>
  </worldbody>
</mujoco>"""


def flex_material(config: FlexClothConfig):
    """The clothlab material with the flex's physical parameters, for like-for-like checks.

    Bending stiffness is the plate rigidity ``E t^3 / (12 (1 - nu^2))`` of the flex's elastic
    shell and the membrane stiffness ``E t``; thickness (the contact gap) is twice the flex's
    contact radius. Air is off (MuJoCo's flex has no aerodynamics).
    """
    from clothlab.cloth import Material

    young, t, nu = config.young, config.thickness, config.poisson
    return Material(
        total_mass=config.mass,
        stretch_stiffness=young * t,
        shear_stiffness=young * t / (2.0 * (1.0 + nu)),
        bending_stiffness=young * t**3 / (12.0 * (1.0 - nu**2)),
        thickness=2.0 * config.radius,
        friction=config.friction,
        self_friction=config.friction,
        damping=0.0,
        normal_coefficient=0.0,
        skin_friction=0.0,
    )


class FlexCloth:
    """A MuJoCo flex cloth whose vertices are exchanged in clothlab's grid order
    (particle ``iy * n + ix`` of :func:`clothlab.cloth.square`)."""

    def __init__(self, config: FlexClothConfig | None = None) -> None:
        config = config or FlexClothConfig()
        mujoco = _import_mujoco()
        self._mujoco = mujoco
        self.config = config
        self.model = mujoco.MjModel.from_xml_string(config.xml())
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        n = config.resolution
        ix, iy = np.meshgrid(np.arange(n), np.arange(n))  # [iy, ix]
        self._to_mujoco = (ix * n + iy).ravel()  # clothlab particle -> flex vertex
        self._rest = self.data.flexvert_xpos.copy()
        if self.model.nq != 3 * n * n:
            raise RuntimeError(f"unexpected flex model: nq={self.model.nq} for {n}x{n} vertices")

    @property
    def positions(self) -> np.ndarray:
        """Vertex positions in clothlab order [m], shape (n * n, 3)."""
        return self.data.flexvert_xpos[self._to_mujoco].copy()

    def set_positions(self, positions: np.ndarray) -> None:
        """Places the vertices (clothlab order) at rest [m], shape (n * n, 3)."""
        positions = np.asarray(positions, dtype=float)
        target = np.empty_like(self._rest)
        target[self._to_mujoco] = positions
        self.data.qpos[:] = (target - self._rest).ravel()
        self.data.qvel[:] = 0.0
        self._mujoco.mj_forward(self.model, self.data)

    @property
    def self_contacts(self) -> int:
        """Active contacts between two parts of the flex (not with the table)."""
        flex = self.data.contact.flex[: self.data.ncon]
        return int(np.sum((flex[:, 0] >= 0) & (flex[:, 1] >= 0)))

    def step(self, seconds: float) -> None:
        """Advances the simulation by ``seconds`` (rounded to whole time steps)."""
        for _ in range(max(1, int(round(seconds / self.config.timestep)))):
            self._mujoco.mj_step(self.model, self.data)
