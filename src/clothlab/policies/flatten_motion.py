"""Policies of ``clothlab/FlattenMotion-v0`` (grab-move-drop DMP actions, seed 000).

``motion-demo`` is the seed's "hard-coded demo": the flattening oracle's grab and drop points with
``Flatten-v0``'s straight lift-travel-lower motion between them, fitted as the DMP of the
encoding (:mod:`clothlab.dmp.grab_drop`). ``motion-kp`` is the same demo between the points of
``kp-far`` (the farthest visible marked corner to its template place), a choice the image shows;
the demonstrations the shipped image-to-motion network learns from. ``motion-random`` draws
every one of the 80 values uniformly; ``motion-fixed`` makes one demo motion between fixed grab
and drop points in every state (the best of the grid in
``benchmarks/flatten_motion_fixed_search.py``): what an image-blind policy can do.
"""

from __future__ import annotations

import numpy as np

from clothlab.dmp.grab_drop import ACTION_DIM, fit_motion, lift_travel_lower
from clothlab.policies.flatten import FarthestKeypointPolicy, FlattenPolicy, OraclePolicy
from clothlab.primitives import PickPlaceConfig

#: Sample period of the demonstrated path the DMP is fitted to [s].
DEMO_DT = 0.01
#: ``motion-fixed``'s grab and drop points (normalized pixels): the best of
#: ``benchmarks/flatten_motion_fixed_search.py`` (results/flatten_motion_fixed_search.json).
FIXED_PICK_PLACE = (0.15, 0.0, 0.3, 0.0)


def demo_encoding(context, env: int, pick_place: np.ndarray) -> np.ndarray:
    """The encoding (ACTION_DIM,) of the hard-coded demo between a ``Flatten-v0`` action's
    pick and place points (normalized pixels, shape (4,)) on the table of ``env``."""
    config = PickPlaceConfig()
    table = float(context.table_heights[env])
    grasp = np.array([*context.action_to_table(pick_place[:2], env), table])
    release = np.array([*context.action_to_table(pick_place[2:], env), table + config.place_height])
    seconds = (config.lift_seconds, config.travel_seconds, config.lower_seconds)
    times, path = lift_travel_lower(grasp, release, table + config.lift_height, DEMO_DT, seconds)
    return fit_motion(times, path, pick_place[:2], pick_place[2:]).encode()[0]


class DemoMotionPolicy(OraclePolicy):
    """The hard-coded demo: the oracle's points, the straight primitive's path as a DMP."""

    name = "motion-demo"

    def act_one(self, env, observation):
        return demo_encoding(self.context, env, super().act_one(env, observation))


class KeypointDemoMotionPolicy(FarthestKeypointPolicy):
    """The hard-coded demo between ``kp-far``'s points."""

    name = "motion-kp"

    def act_one(self, env, observation):
        return demo_encoding(self.context, env, super().act_one(env, observation))


class RandomMotionPolicy(FlattenPolicy):
    """Every value of the encoding uniform in [-1, 1]."""

    name = "motion-random"

    def act_one(self, env, observation):
        return self.rng(env).uniform(-1.0, 1.0, ACTION_DIM)


class FixedMotionPolicy(FlattenPolicy):
    """The same demo motion, between fixed grab and drop points, in every state.

    Args:
        context: The task's policy context.
        num_envs: Batch size.
        pick_place: Grab and drop points (normalized pixels), shape (4,).
    """

    name = "motion-fixed"

    def __init__(self, context, num_envs: int, pick_place=FIXED_PICK_PLACE) -> None:
        super().__init__(context, num_envs)
        self.pick_place = np.asarray(pick_place, dtype=float)
        if self.pick_place.shape != (4,) or np.any(np.abs(self.pick_place) > 1):
            raise ValueError(f"pick_place must be 4 values in [-1, 1], got {pick_place}")

    def act_one(self, env, observation):
        return demo_encoding(self.context, env, self.pick_place)


__all__ = [
    "DemoMotionPolicy",
    "FixedMotionPolicy",
    "KeypointDemoMotionPolicy",
    "RandomMotionPolicy",
    "demo_encoding",
]
