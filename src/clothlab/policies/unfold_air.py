"""Grasp selectors of ``clothlab/UnfoldAir-v0`` (seed ``000_d62a6d0bedc103ee.txt``): the
baselines around the learned grasp-point network (:mod:`clothlab.policies.grasp_net`).

- ``random``: a random pixel of the cloth mask;
- ``heuristic``: a corner keypoint: of the mask polygon's corners away from the holding
  gripper, the one farthest from it sideways (a corner next to the held one, so that the
  stretch runs along an edge);
- ``fixed``: the same grasp pose in every trial, the best of a grid on training seeds
  (``benchmarks/unfold_air_fixed_search.py``: :data:`FIXED_GRASP`);
- ``oracle``: tries edge grasps in simulation and takes the best one the arm can reach (the
  pipeline's ceiling; it reads the simulator, which no real robot can).

``random`` and ``heuristic`` estimate the grasp's orientation from the depth around the
chosen pixel (:func:`clothlab.perception.hanging.depth_grasp_pose`).

Every selector proposes grasps in its order of preference, and where the task plans the arm
(``plan_arms``) the first of up to :data:`PROPOSALS` that the arm can reach is executed
(:func:`first_reachable`): a robot asks its planner before it moves, and tries its next-best
grasp when the planner says no. Without planning (or if none is reachable) the first is used.
"""

from __future__ import annotations

import numpy as np

from clothlab.metrics.shape import mask_corners
from clothlab.perception.hanging import (
    cloth_mask,
    depth_grasp_pose,
    holding_gripper,
    nearest_cloth_pixel,
    pixel_points,
    project,
)
from clothlab.policies.base import PerEnvPolicy
from clothlab.tasks.unfold_air_config import encode_grasp

#: Grasps each selector may propose to the arm's planner.
PROPOSALS = 5
#: Corners nearer than this to the holding gripper in the image are skipped [px per m of
#: depth] (scaled by focal length / depth at run time).
HELD_CLEARANCE = 0.1


def held_pixel(observation: dict) -> np.ndarray:
    """Image position of the gripper that holds the cloth [px], shape (2,)."""
    return project(observation, holding_gripper(observation))


def first_reachable(context, env: int, proposals: list[tuple[np.ndarray, np.ndarray]]):
    """The first proposed grasp ``(tcp, rotation)`` the task's arm planner can reach, as an
    action; the first proposal without a planner or if none is reachable."""
    if not proposals:
        return np.zeros(6)
    planner = getattr(context, "planner", None)
    if planner is not None:
        held = context.sim.gripper_positions[env, 1]
        cloth = context.sim.positions[env]
        seed = int(context.seeds[env])
        for tcp, rotation in proposals[:PROPOSALS]:
            if planner.plan(held, tcp, rotation, cloth, seed=seed).ok:
                return encode_grasp(tcp, rotation)
    return encode_grasp(*proposals[0])


#: Jaw orientations of the fixed grasps (columns: closing, finger width, approach): face-on
#: from the camera side, from the +y side, from below.
FIXED_ORIENTATIONS = {
    "face": np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]),
    "side": np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
    "below": np.column_stack([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
}
#: The best fixed grasp found by ``benchmarks/unfold_air_fixed_search.py`` (TCP point [m],
#: orientation name; results in ``benchmarks/results/unfold_air_fixed_search.json``).
FIXED_GRASP = ((0.0, 0.0, 0.8), "side")


def fixed_action(point, orientation: str) -> np.ndarray:
    """The action of a fixed grasp: a TCP point [m] and a :data:`FIXED_ORIENTATIONS` name."""
    return encode_grasp(np.asarray(point, dtype=float), FIXED_ORIENTATIONS[orientation])


class FixedGraspPolicy(PerEnvPolicy):
    """:data:`FIXED_GRASP` in every trial (the best fixed action)."""

    name = "fixed"

    def act_one(self, env: int, observation) -> np.ndarray:
        return fixed_action(*FIXED_GRASP)


class RandomGraspPolicy(PerEnvPolicy):
    """Random cloth pixels, orientation from depth."""

    name = "random"

    def act_one(self, env: int, observation) -> np.ndarray:
        points = pixel_points(observation)
        mask = cloth_mask(observation, points)
        vs, us = np.nonzero(mask)
        if len(us) == 0:
            return self.rng(env).uniform(-1.0, 1.0, 6)
        picks = self.rng(env).integers(len(us), size=PROPOSALS)
        proposals = [
            depth_grasp_pose(observation, mask, (int(us[i]), int(vs[i])), points=points)
            for i in picks
        ]
        return first_reachable(self.context, env, proposals)


class CornerHeuristicPolicy(PerEnvPolicy):
    """Mask corners, farthest sideways from the holding gripper first, orientation from
    depth."""

    name = "heuristic"

    def act_one(self, env: int, observation) -> np.ndarray:
        points = pixel_points(observation)
        mask = cloth_mask(observation, points)
        if not mask.any():
            return np.zeros(6)
        corners = mask_corners(mask, num_corners=6)
        held = held_pixel(observation)
        focal = float(np.asarray(observation["intrinsics"])[0, 0])
        depth = float(np.median(np.asarray(observation["depth"])[mask]))
        clearance = HELD_CLEARANCE * focal / max(depth, 1e-3)
        far = np.linalg.norm(corners - held, axis=1) > clearance
        options = corners[far] if far.any() else corners
        order = np.argsort(-np.abs(options[:, 0] - held[0]), kind="stable")
        proposals = []
        for best in options[order]:
            u = int(np.clip(round(best[0]), 0, mask.shape[1] - 1))
            v = int(np.clip(round(best[1]), 0, mask.shape[0] - 1))
            if not mask[v, u]:
                u, v = nearest_cloth_pixel(mask, np.array([u, v], dtype=float))
            proposals.append(depth_grasp_pose(observation, mask, (u, v), points=points))
        return first_reachable(self.context, env, proposals)


class OracleGraspPolicy(PerEnvPolicy):
    """Tries ``candidates`` edge grasps of each trial in simulation; acts with the best."""

    name = "oracle"
    candidates = 16

    def __init__(self, context, num_envs: int) -> None:
        super().__init__(context, num_envs)
        from clothlab.tasks.unfold_air_grasps import GraspEvaluator

        if context is None or not hasattr(context, "sim"):
            raise ValueError("the oracle needs the UnfoldAir task as its context")
        self.evaluator = GraspEvaluator(context, self.candidates)

    def act_one(self, env: int, observation) -> np.ndarray:
        from clothlab.tasks.unfold_air_grasps import candidate_grasps

        _, tcps, rotations = candidate_grasps(self.context, env, self.candidates, self.rng(env))
        if len(tcps) == 0:
            return np.zeros(6)
        result = self.evaluator.evaluate(env, tcps, rotations)
        order = np.argsort(-result["coverage"], kind="stable")
        best = int(order[0])
        task = self.context
        if task.planner is not None:  # the best grasp the right arm can reach
            held, cloth = task.sim.gripper_positions[env, 1], task.sim.positions[env]
            seed = int(task.seeds[env])
            for k in order:
                if task.planner.plan(held, tcps[k], rotations[k], cloth, seed=seed).ok:
                    best = int(k)
                    break
        return encode_grasp(tcps[best], rotations[best])
