"""Memory layout shared by the solver kernels and ``ClothSim``: column indices and codes.

Per-environment scalars live in one ``params`` row and solver settings in one ``settings``
vector, so that kernel signatures stay the same when parameters are added, and a GPU backend
can take the same arrays.
"""

# Columns of the per-environment parameter table, shape (num_envs, NUM_PARAMS).
STRETCH_COMPLIANCE, SHEAR_COMPLIANCE, BEND_STIFFNESS = 0, 1, 2
DAMPING, FRICTION, SELF_FRICTION = 3, 4, 5
NORMAL_COEFFICIENT, LIFT_SLOPE = 6, 7
CONTACT_OFFSET, TABLE_HEIGHT, BELT_VX, BELT_VY = 8, 9, 10, 11
COLLISION_DISTANCE, EXCLUSION_DISTANCE, CONTACT_CELL = 12, 13, 14
SKIN_FRICTION, AIR_VX, AIR_VY, AIR_VZ = 15, 16, 17, 18
COMPRESSION_RATIO = 19
NUM_PARAMS = 20
#: The columns a cloth's material and size determine (the rest are set by the scene: table,
#: belt and air).
MATERIAL_COLUMNS = (
    STRETCH_COMPLIANCE,
    SHEAR_COMPLIANCE,
    BEND_STIFFNESS,
    DAMPING,
    FRICTION,
    SELF_FRICTION,
    NORMAL_COEFFICIENT,
    LIFT_SLOPE,
    CONTACT_OFFSET,
    COLLISION_DISTANCE,
    EXCLUSION_DISTANCE,
    CONTACT_CELL,
    SKIN_FRICTION,
    COMPRESSION_RATIO,
)

# Columns of the per-environment integer bookkeeping, shape (num_envs, NUM_COUNTERS).
NUM_PAIRS, PAIRS_DROPPED, NEEDS_REBUILD, REBUILDS, CROSSED_FRAMES = 0, 1, 2, 3, 4
STRAINED_FRAMES = 5
NUM_COUNTERS = 6

# Divergence codes in ``status``.
OK, NOT_FINITE, TOO_FAST, OVERSTRETCHED, PENETRATED, LAYERS_CROSSED = 0, 1, 2, 3, 4, 5

# Columns of the per-environment diagnostics, shape (num_envs, NUM_DIAGNOSTICS): the last
# frame's peak edge strain [-] and speed [m/s], self-contact pairs in contact in its last
# substep, listed vertices found behind their triangle, the deepest penetration of the
# table or a collider [m], and the strain limiter's sweeps and edge corrections per substep.
MAX_STRAIN, MAX_SPEED, SELF_CONTACTS, INVERSIONS, MAX_PENETRATION = 0, 1, 2, 3, 4
LIMITER_SWEEPS, LIMITER_CORRECTIONS = 5, 6
NUM_DIAGNOSTICS = 7

# Entries of the solver settings vector shared by all environments, shape (NUM_SETTINGS,).
FRAME_DT, NUM_SUBSTEPS, NUM_ITERATIONS, AERO_INTERVAL = 0, 1, 2, 3
GRAVITY_X, GRAVITY_Y, GRAVITY_Z, AIR_DENSITY = 4, 5, 6, 7
SELF_COLLISION, SKIN, STRAIN_LIMITING, MAX_SPEED_LIMIT, MAX_STRAIN_LIMIT = 8, 9, 10, 11, 12
STRAIN_TOLERANCE, THIN_SKIN, FINAL_GAP, CROSSING_PATIENCE, BEND_INTERVAL = 13, 14, 15, 16, 17
STRAIN_WARNING = 18
NUM_SETTINGS = 19

# Self-contact models (the ``SELF_COLLISION`` setting).
NO_SELF_CONTACT, PARTICLE_CONTACT, THIN_CONTACT = 0, 1, 2

# Constraint kinds (the rows of their compliance columns above).
STRETCH, SHEAR = 0, 1
