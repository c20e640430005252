"""The solver's calls into the sliding pinches (:mod:`clothlab.sim.pinch`): membership at a
frame's start, the pads' press and friction around the strain-limiting sweeps, and the
working arrays they share within one call of :func:`clothlab.sim.kernels.simulate_env`.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from clothlab.sim.collision import FASTMATH
from clothlab.sim.pinch import (
    PINCH_FORCE,
    hold_sticking,
    project_pinches,
    release_and_judge,
    update_pinch_members,
)


class PinchWork(NamedTuple):
    """The working arrays of one environment's pinches during a solver call.

    Attributes:
        active: Whether any pinch is closed (nothing else is done otherwise).
        counts: Pinched particles per gripper, shape (G,).
        pad_now: Pad centres at the current substep's end [m], shape (G, 3).
        pad_motion: Their displacement over the substep [m], shape (G, 3).
        sticking: Whether each pinch sticks this substep, shape (G,).
        pull_before: Each gripper's reaction before the strain-limiting sweeps [N s],
            shape (G, 3).
        slip_direction: Each pinch's slip direction, shape (G, 3).
    """

    active: bool
    counts: np.ndarray
    pad_now: np.ndarray
    pad_motion: np.ndarray
    sticking: np.ndarray
    pull_before: np.ndarray
    slip_direction: np.ndarray


@nb.njit(cache=True, fastmath=FASTMATH)
def pinch_work(state, env):
    """Fresh :class:`PinchWork` for environment ``env`` of a ``State`` bundle."""
    grips = state.pinch_grip[env]
    num_grippers = grips.shape[0]
    active = False
    for g in range(num_grippers):
        if grips[g, PINCH_FORCE] > 0.0:
            active = True
    return PinchWork(
        active,
        np.zeros(num_grippers, dtype=np.int64),
        np.empty((num_grippers, 3)),
        np.empty((num_grippers, 3)),
        np.ones(num_grippers, dtype=np.bool_),
        np.zeros((num_grippers, 3)),
        np.zeros((num_grippers, 3)),
    )


@nb.njit(cache=True, fastmath=FASTMATH)
def _pads_at(state, env, work, alpha, alpha_prev):
    grip0, grip1 = state.grip0[env], state.grip1[env]
    for g in range(grip0.shape[0]):
        for k in range(3):
            work.pad_now[g, k] = grip0[g, k] + alpha * (grip1[g, k] - grip0[g, k])
            work.pad_motion[g, k] = (alpha - alpha_prev) * (grip1[g, k] - grip0[g, k])


@nb.njit(cache=True, fastmath=FASTMATH)
def pinch_frame_start(state, topology, env, work, alpha):
    """Membership at a frame's start, the pads at ``alpha`` of the call's motion."""
    _pads_at(state, env, work, alpha, alpha)
    update_pinch_members(
        state.x[env],
        state.attached_to[env],
        state.pinched_to[env],
        work.pad_now,
        state.pinch_frame[env],
        state.pinch_box[env],
        state.pinch_grip[env],
        work.counts,
        topology.constraints,
        -1,
    )


@nb.njit(cache=True, fastmath=FASTMATH)
def pinch_before_limiter(state, env, x_prev, w, work, alpha, alpha_prev, dt):
    """The pads' press and friction after the constraint sweeps, then sticking pinches held
    for the strain limiter (the substep runs from ``alpha_prev`` to ``alpha``)."""
    _pads_at(state, env, work, alpha, alpha_prev)
    pinched_to = state.pinched_to[env]
    reaction = state.reaction[env]
    project_pinches(
        state.x[env],
        x_prev,
        w,
        pinched_to,
        work.pad_now,
        work.pad_motion,
        state.pinch_frame[env],
        state.pinch_grip[env],
        work.sticking,
        work.slip_direction,
        False,
        dt,
        reaction,
    )
    hold_sticking(w, state.attached_to[env], pinched_to, work.sticking, reaction, work.pull_before)


@nb.njit(cache=True, fastmath=FASTMATH)
def pinch_after_limiter(state, topology, env, x_prev, w, work, taut_strain, dt):
    """Sliding pinches' friction after the strain limiter, the held particles released, and
    the next substep's sticking or sliding decided."""
    x, reaction = state.x[env], state.reaction[env]
    pinched_to, attached_to = state.pinched_to[env], state.attached_to[env]
    pinch_frame, pinch_grip = state.pinch_frame[env], state.pinch_grip[env]
    project_pinches(
        x,
        x_prev,
        w,
        pinched_to,
        work.pad_now,
        work.pad_motion,
        pinch_frame,
        pinch_grip,
        work.sticking,
        work.slip_direction,
        True,
        dt,
        reaction,
    )
    release_and_judge(
        x,
        w,
        state.inv_mass[env],
        attached_to,
        pinched_to,
        topology.constraints,
        state.rest_length[env],
        taut_strain,
        state.tether_anchors[env],
        state.tether_lengths[env],
        work.pad_now,
        pinch_frame,
        pinch_grip,
        work.sticking,
        reaction,
        work.pull_before,
        work.slip_direction,
        dt,
    )
