"""Policies found by name: scripted baselines and the learned behaviour-cloning policies."""

from __future__ import annotations

from clothlab.policies.base import Policy, SceneContext
from clothlab.policies.bc import BCPolicy, BCSinglePolicy, BCStraightPolicy
from clothlab.policies.flatten import (
    DemonstratorPolicy,
    KeypointPolicy,
    OraclePolicy,
    RandomPolicy,
)

POLICIES: dict[str, type[Policy]] = {
    "random": RandomPolicy,
    "kp": KeypointPolicy,
    "oracle": OraclePolicy,
    "demonstrator": DemonstratorPolicy,
    "bc": BCPolicy,
    "bc-single": BCSinglePolicy,
    "bc-straight": BCStraightPolicy,
}


def make_policy(name: str, context: SceneContext, **kwargs) -> Policy:
    """The policy registered as ``name`` (see :data:`POLICIES`); ``kwargs`` go to its
    constructor (e.g. ``weights=`` for the BC policies)."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; choose one of {sorted(POLICIES)}")
    return POLICIES[name](context, **kwargs)


__all__ = ["POLICIES", "Policy", "SceneContext", "make_policy"]
