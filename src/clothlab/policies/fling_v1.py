"""Fling-v1 policies: the shipped PPO policies of the three regimes (numpy) and the baselines
every Fling-v1 benchmark reports next to them.

- ``full``, ``static-start``, ``single-length``: ``clothlab train fling --version 1 --regime
  R``, exported to ``src/clothlab/assets/fling_v1_<regime>.npz``;
- ``demonstrated``: the hand-made fling the PPO policies start from
  (:func:`clothlab.tasks.fling_v1.demonstrated_action_v1`);
- ``straight``: a straight line to one fixed end point, no forcing term: the best end point and
  duration of a grid search on training seeds (:data:`STRAIGHT_LINE`; re-found by
  ``python benchmarks/fling_straight_search.py``);
- ``random``: uniform random actions in [-1, 1]^55;
- ``checkpoint``: any ``clothlab train fling --version 1`` checkpoint (``weights=`` the
  ``.pt``; needs the ``[learn]`` extra).
"""

from __future__ import annotations

import numpy as np

from clothlab.policies.fling import ASSETS, FixedActionPolicy, FlingPPOPolicy, RandomFlingPolicy
from clothlab.tasks.fling import REGIMES

#: The best straight line of ``benchmarks/fling_straight_search.py`` (results in
#: ``benchmarks/results/fling_v1_straight_search.json``): end point (x, z) [m], duration [s].
STRAIGHT_LINE = ((-0.3, 0.3), 0.75)


class FlingV1PPOPolicy(FlingPPOPolicy):
    """A shipped Fling-v1 PPO policy of one regime (``weights=`` another exported ``.npz``)."""

    name = "full"

    def __init__(self, context, num_envs: int, weights=None) -> None:
        super().__init__(context, num_envs, weights or ASSETS / f"fling_v1_{self.name}.npz")

    @classmethod
    def env_settings(cls) -> dict:
        return {"probing": REGIMES[cls.name].get("probing", True)}


class FlingV1StaticStartPolicy(FlingV1PPOPolicy):
    name = "static-start"


class FlingV1SingleLengthPolicy(FlingV1PPOPolicy):
    name = "single-length"


class DemonstratedV1Policy(FixedActionPolicy):
    """The demonstrated fling of Fling-v1 in every environment."""

    name = "demonstrated"

    def fixed_action(self) -> np.ndarray:
        from clothlab.tasks.fling_v1 import demonstrated_action_v1

        return demonstrated_action_v1()


def straight_action(end: tuple[float, float], duration: float) -> np.ndarray:
    """The action of a straight line from the probing end pose to ``end`` (x, z) [m] in
    ``duration`` [s]: zero start offset, zero forcing-term weights, shape (55,)."""
    from clothlab.tasks.fling_v1 import NUM_BASIS, V1_ACTIONS

    action = V1_ACTIONS.encode(
        np.zeros(2), np.asarray(end, float), np.zeros((2, NUM_BASIS)), duration
    )
    if np.any(np.abs(action) > 1.0 + 1e-9):
        raise ValueError(f"end {end} or duration {duration} lies outside Fling-v1's action ranges")
    return np.clip(action, -1.0, 1.0)


class StraightLinePolicy(FixedActionPolicy):
    """The best fixed straight line (:data:`STRAIGHT_LINE`) in every environment."""

    name = "straight"

    def fixed_action(self) -> np.ndarray:
        end, duration = STRAIGHT_LINE
        return straight_action(end, duration)


class RandomFlingV1Policy(RandomFlingPolicy):
    name = "random"
