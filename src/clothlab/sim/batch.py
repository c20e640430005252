"""The batch entry point of the solver: every environment in one compiled call.

``run`` selects the environments to advance (the others are left as they are); the bundles
are described in :mod:`clothlab.sim.bundles`. A single environment is advanced by calling
:func:`clothlab.sim.kernels.simulate_env` directly, which skips the thread pool's wake-up.
"""

from __future__ import annotations

import numba as nb

from clothlab.sim.kernels import simulate_env


@nb.njit(cache=True, parallel=True)
def simulate_batch(run, num_frames, state, topology, colliders, scratch, settings):
    """:func:`simulate_env` for every environment with ``run[e]``, in parallel."""
    for e in nb.prange(state.x.shape[0]):
        if run[e]:
            simulate_env(e, num_frames, state, topology, colliders, scratch, settings)


def advance(run, num_frames, state, topology, colliders, scratch, settings) -> None:
    """Advances the environments selected by ``run`` (bool, shape (E,)) by ``num_frames``."""
    if len(run) == 1:
        if run[0]:
            simulate_env(0, num_frames, state, topology, colliders, scratch, settings)
        return
    simulate_batch(run, num_frames, state, topology, colliders, scratch, settings)
