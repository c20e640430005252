"""Turning specs and configs into the kernels' parameter rows (see :mod:`clothlab.sim.layout`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from clothlab.cloth.mesh import ClothMesh
from clothlab.cloth.spec import Material
from clothlab.sim import layout as K
from clothlab.sim.config import SimConfig


def pack_materials(
    mesh: ClothMesh, materials: Sequence[Material], scales: np.ndarray, config: SimConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse masses and parameter rows of each environment.

    Args:
        mesh: The shared rest mesh.
        materials: One material per environment.
        scales: Size factor per environment, shape (num_envs,).
        config: Solver settings (self-collision distances).

    Returns:
        ``(inv_mass, params)`` with shapes (num_envs, num_particles) [1/kg] and
        (num_envs, NUM_PARAMS).
    """
    mass_fraction = mesh.masses / mesh.masses.sum()
    inv_mass = np.empty((len(materials), mesh.num_particles))
    params = np.zeros((len(materials), K.NUM_PARAMS))
    for k, (material, scale) in enumerate(zip(materials, scales, strict=True)):
        total = material.total_mass or material.areal_density * mesh.area * scale**2
        inv_mass[k] = 1.0 / (total * mass_fraction)
        row = params[k]
        # A mesh edge stands for a strip as wide as it is long, so its spring constant is the
        # membrane stiffness per unit width and its XPBD compliance the inverse of that.
        row[K.STRETCH_COMPLIANCE] = 1.0 / material.stretch_stiffness
        row[K.SHEAR_COMPLIANCE] = 1.0 / material.shear_stiffness
        # The bending weights are those of the unscaled mesh (1/length): at size factor s the
        # energy is (B / s^2) / 2 * |y|^2.
        row[K.BEND_STIFFNESS] = material.bending_stiffness / scale**2
        row[K.DAMPING] = material.damping
        row[K.FRICTION] = material.friction
        row[K.SELF_FRICTION] = material.self_friction
        row[K.NORMAL_COEFFICIENT] = material.normal_coefficient
        row[K.LIFT_SLOPE] = material.lift_slope
        row[K.SKIN_FRICTION] = material.skin_friction
        row[K.COMPRESSION_RATIO] = material.compression_ratio
        row[K.CONTACT_OFFSET] = 0.5 * material.thickness
        edge = mesh.mean_edge_length * scale
        if config.self_contact == "thin":
            row[K.COLLISION_DISTANCE] = material.thickness
            row[K.EXCLUSION_DISTANCE] = config.thin_exclusion * edge
            row[K.CONTACT_CELL] = max(material.thickness + config.contact_skin, edge)
        else:
            distance = max(material.thickness, config.self_collision_factor * edge)
            row[K.COLLISION_DISTANCE] = distance
            row[K.EXCLUSION_DISTANCE] = config.exclusion_factor * distance
            row[K.CONTACT_CELL] = distance * (1.0 + config.skin_factor)
    return inv_mass, params


def settings_vector(config: SimConfig) -> np.ndarray:
    """The solver settings vector, shape (NUM_SETTINGS,)."""
    settings = np.zeros(K.NUM_SETTINGS)
    settings[K.FRAME_DT] = config.frame_dt
    settings[K.NUM_SUBSTEPS] = config.substeps
    settings[K.NUM_ITERATIONS] = config.iterations
    settings[K.AERO_INTERVAL] = config.aero_interval
    settings[K.BEND_INTERVAL] = config.bending_substeps
    settings[[K.GRAVITY_X, K.GRAVITY_Y, K.GRAVITY_Z]] = config.gravity
    settings[K.AIR_DENSITY] = config.air_density
    if not config.self_collision:
        settings[K.SELF_COLLISION] = K.NO_SELF_CONTACT
    elif config.self_contact == "thin":
        settings[K.SELF_COLLISION] = K.THIN_CONTACT
    else:
        settings[K.SELF_COLLISION] = K.PARTICLE_CONTACT
    settings[K.THIN_SKIN] = config.contact_skin
    settings[K.FINAL_GAP] = config.final_gap_fraction
    settings[K.CROSSING_PATIENCE] = config.crossing_patience
    settings[K.SKIN] = config.skin_factor
    settings[K.STRAIN_LIMITING] = float(config.strain_limiting)
    settings[K.STRAIN_TOLERANCE] = config.strain_tolerance
    settings[K.MAX_SPEED_LIMIT] = config.max_speed
    settings[K.MAX_STRAIN_LIMIT] = config.max_strain
    settings[K.STRAIN_WARNING] = config.strain_warning
    return settings
