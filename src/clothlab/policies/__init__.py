"""Policies found by task and name: scripted baselines and the learned policies.

:data:`POLICIES` maps a task's name (``Task.name``: ``"flatten"``, ``"fling"``, ``"fling-v1"``,
``"fake-folding"``) to its registered policies; :func:`make_policy` builds one for a task
object.
"""

from __future__ import annotations

from typing import Any

from clothlab.policies.base import PerEnvPolicy, Policy

#: The pick/place point regressors of seed 001 (both folding tasks show them a layer image).
FOLD_POLICIES = {
    "cnn": "clothlab.policies.fold:CNNFoldPolicy",
    "aml": "clothlab.policies.fold:AMLFoldPolicy",
    "geometric": "clothlab.policies.fold:GeometricFoldPolicy",
    "fixed": "clothlab.policies.fold:FixedFoldPolicy",
    "random": "clothlab.policies.fold:RandomFoldPolicy",
}

#: Registered policies of each task: ``{task name: {policy name: "module:Class"}}`` (imported
#: only when used).
POLICIES: dict[str, dict[str, str]] = {
    "flatten": {
        "random": "clothlab.policies.flatten:RandomPolicy",
        "kp": "clothlab.policies.flatten:KeypointPolicy",
        "kp-far": "clothlab.policies.flatten:FarthestKeypointPolicy",
        "oracle": "clothlab.policies.flatten:OraclePolicy",
        "demonstrator": "clothlab.policies.flatten:DemonstratorPolicy",
        "bc": "clothlab.policies.bc:BCPolicy",
        "bc-single": "clothlab.policies.bc:BCSinglePolicy",
        "bc-straight": "clothlab.policies.bc:BCStraightPolicy",
    },
    "flatten-motion": {
        "motion-demo": "clothlab.policies.flatten_motion:DemoMotionPolicy",
        "motion-kp": "clothlab.policies.flatten_motion:KeypointDemoMotionPolicy",
        "motion-random": "clothlab.policies.flatten_motion:RandomMotionPolicy",
        "motion-net": "clothlab.policies.motion_net:MotionNetPolicy",
        "motion-net-on-cloth": "clothlab.policies.motion_net:MotionNetOnClothPolicy",
        "motion-net-retry": "clothlab.policies.motion_net:MotionNetRetryPolicy",
        "motion-fixed": "clothlab.policies.flatten_motion:FixedMotionPolicy",
    },
    "fling": {
        "full": "clothlab.policies.fling:FlingPPOPolicy",
        "static-start": "clothlab.policies.fling:FlingStaticStartPolicy",
        "single-length": "clothlab.policies.fling:FlingSingleLengthPolicy",
        "demonstrated": "clothlab.policies.fling:FixedActionPolicy",
        "zero": "clothlab.policies.fling:ZeroActionPolicy",
        "random": "clothlab.policies.fling:RandomFlingPolicy",
        "checkpoint": "clothlab.learning.train_fling:CheckpointPolicy",
    },
    "fling-v1": {
        "full": "clothlab.policies.fling_v1:FlingV1PPOPolicy",
        "static-start": "clothlab.policies.fling_v1:FlingV1StaticStartPolicy",
        "single-length": "clothlab.policies.fling_v1:FlingV1SingleLengthPolicy",
        "demonstrated": "clothlab.policies.fling_v1:DemonstratedV1Policy",
        "straight": "clothlab.policies.fling_v1:StraightLinePolicy",
        "random": "clothlab.policies.fling_v1:RandomFlingV1Policy",
        "checkpoint": "clothlab.learning.train_fling:CheckpointPolicy",
    },
    "unfold-air": {
        "net": "clothlab.policies.grasp_net:GraspNetPolicy",
        "random": "clothlab.policies.unfold_air:RandomGraspPolicy",
        "heuristic": "clothlab.policies.unfold_air:CornerHeuristicPolicy",
        "fixed": "clothlab.policies.unfold_air:FixedGraspPolicy",
        "oracle": "clothlab.policies.unfold_air:OracleGraspPolicy",
    },
    "pick": {
        "ppo": "clothlab.policies.pick:PPOPickPolicy",
        "scripted": "clothlab.policies.pick:ScriptedPickPolicy",
        "random": "clothlab.policies.pick:RandomPickPolicy",
        "fixed": "clothlab.policies.pick:FixedPickPolicy",
        "visual": "clothlab.policies.pick_visual:VisualPickPolicy",
    },
    "fake-folding": FOLD_POLICIES,
    "tiago-folding": FOLD_POLICIES,  # the same regressors on the head camera's layer image
}


def policy_names(task_name: str) -> list[str]:
    """The policies registered for a task."""
    if task_name not in POLICIES:
        raise ValueError(f"no policies for task {task_name!r}; tasks: {sorted(POLICIES)}")
    return sorted(POLICIES[task_name])


def policy_class(task_name: str, name: str) -> type[Policy]:
    """The class of policy ``name`` of task ``task_name``."""
    import importlib

    names = policy_names(task_name)
    if name not in POLICIES[task_name]:
        raise ValueError(f"unknown {task_name} policy {name!r}; choose one of {names}")
    module, _, attribute = POLICIES[task_name][name].partition(":")
    return getattr(importlib.import_module(module), attribute)


def accepts_weights(task_name: str, name: str) -> bool:
    """Whether policy ``name`` of task ``task_name`` is a learned one that takes ``weights=``."""
    import inspect

    return "weights" in inspect.signature(policy_class(task_name, name).__init__).parameters


def make_policy(task: Any, name: str, **kwargs) -> Policy:
    """Policy ``name`` of ``task`` (a task object: its name, context and batch size);
    ``kwargs`` go to its constructor (e.g. ``weights=`` for the learned policies)."""
    cls = policy_class(task.name, name)
    return cls(task.policy_context(), task.num_envs, **kwargs)


__all__ = [
    "POLICIES",
    "PerEnvPolicy",
    "Policy",
    "accepts_weights",
    "make_policy",
    "policy_class",
    "policy_names",
]
