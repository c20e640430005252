"""Policies found by name: scripted baselines now, learned policies later."""

from __future__ import annotations

from clothlab.policies.base import Policy, SceneContext
from clothlab.policies.flatten import KeypointPolicy, OraclePolicy, RandomPolicy

POLICIES: dict[str, type[Policy]] = {
    "random": RandomPolicy,
    "kp": KeypointPolicy,
    "oracle": OraclePolicy,
}


def make_policy(name: str, context: SceneContext) -> Policy:
    """The policy registered as ``name`` (see :data:`POLICIES`)."""
    try:
        return POLICIES[name](context)
    except KeyError:
        raise ValueError(f"unknown policy {name!r}; choose one of {sorted(POLICIES)}") from None


__all__ = ["POLICIES", "Policy", "SceneContext", "make_policy"]
