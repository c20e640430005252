"""Scripted flattening baselines of seed ``002_6fc9697f4ebe333d.txt`` (Table II).

- ``random``: a random corner or edge pixel of the cloth, placed uniformly outside the cloth
  inside the view (the seed's Random baseline, from the image alone);
- ``kp``: keypoint template: a randomly chosen visible corner, identified by a (here perfect)
  keypoint classifier, is moved to its place on a flat template centred in the view;
- ``kp-far``: the keypoint template made deterministic: the visible corner farthest from its
  template place is moved there, a choice the marked image shows (each corner has its own
  colour and the template is fixed in the view); the teacher of the image-to-motion network;
- ``oracle``: an expert with privileged particle state that stands in for HUMAN teleoperation:
  it aligns the flat shape to the cloth, picks the visible corner (else particle) farthest
  from where it belongs and puts it there;
- ``demonstrator``: the oracle made multimodal (random among about equally good corners), the
  source of the behaviour-cloning demonstrations.
"""

from __future__ import annotations

import cv2
import numpy as np

from clothlab.metrics import mask_corners
from clothlab.policies.base import PerEnvPolicy
from clothlab.render.camera import pixel_indices


class FlattenPolicy(PerEnvPolicy):
    """A flattening policy; the context is ``FlattenTask.policy_context()``.

    Attributes:
        needs_state: It reads the particle state (``obs_mode="rgbd+state"``): privileged.
        motion: The carry motion it is evaluated with (``FlattenConfig.motion``).
    """

    needs_state = False
    motion = "straight"

    @classmethod
    def env_settings(cls) -> dict:
        settings = {"motion": cls.motion}
        if cls.needs_state:
            settings["obs_mode"] = "rgbd+state"
        return settings


def _visible(
    context, env: int, points: np.ndarray, depth: np.ndarray, tolerance: float = 0.006
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of ``points`` and whether each is on top (seen by the depth camera)."""
    pixels, point_depth = context.camera.project(points)
    v, u = pixel_indices(pixels, (context.camera.height, context.camera.width))
    inside = (
        (pixels[:, 0] >= 0)
        & (pixels[:, 0] <= context.camera.width - 1)
        & (pixels[:, 1] >= 0)
        & (pixels[:, 1] <= context.camera.height - 1)
    )
    seen = point_depth <= depth[v, u] + tolerance + context.thickness[env]
    return pixels, inside & seen


class RandomPolicy(FlattenPolicy):
    name = "random"

    def act_one(self, env, observation):
        mask = observation["mask"].astype(bool)
        rng = self.rng(env)
        size = mask.shape[0]
        if not mask.any():
            return rng.uniform(-1, 1, 4)
        eroded = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        rows, cols = np.nonzero(mask & ~eroded)
        candidates = np.concatenate([np.stack([cols, rows], axis=1), mask_corners(mask, 8)])
        pick = candidates[rng.integers(len(candidates))]
        margin = max(1, size // 20)
        free_rows, free_cols = np.nonzero(~mask[margin:-margin, margin:-margin])
        k = rng.integers(len(free_rows))
        place = np.array([free_cols[k], free_rows[k]]) + margin
        return np.concatenate(
            [self.context.pixels_to_action(pick), self.context.pixels_to_action(place)]
        )


class KeypointPolicy(FlattenPolicy):
    name = "kp"
    needs_state = True

    def act_one(self, env, observation):
        context = self.context
        corners = observation["state"][context.corner_indices].astype(float)
        pixels, visible = _visible(context, env, corners, observation["depth"])
        template = context.rest_positions[env][context.corner_indices]
        k = self._choose_corner(env, corners, template, visible)
        target = np.array([*template[k], context.table_heights[env]])
        return np.concatenate(
            [
                context.pixels_to_action(pixels[k]),
                context.pixels_to_action(context.world_to_pixels(target)),
            ]
        )

    def _choose_corner(
        self, env: int, corners: np.ndarray, template: np.ndarray, visible: np.ndarray
    ) -> int:
        """Index of the corner to move: a random visible one (any when none is visible)."""
        rng = self.rng(env)
        choices = np.nonzero(visible)[0]
        return int(rng.choice(choices)) if len(choices) else int(rng.integers(len(corners)))


class FarthestKeypointPolicy(KeypointPolicy):
    """The keypoint template with a deterministic choice: of the visible corners, the one
    farthest from its place on the template (all corners when none is visible)."""

    name = "kp-far"

    def _choose_corner(self, env, corners, template, visible):
        distance = np.linalg.norm(corners[:, :2] - template, axis=1)
        return int(np.argmax(np.where(visible, distance, -1.0) if visible.any() else distance))


def align_rest_shape(positions_xy: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """The flat rest shape rigidly moved (rotation + translation) to best match the current
    positions in the plane (2-D Kabsch). Returns target positions [m], shape (P, 2)."""
    current_mean, rest_mean = positions_xy.mean(axis=0), rest.mean(axis=0)
    covariance = (rest - rest_mean).T @ (positions_xy - current_mean)
    u, _, vt = np.linalg.svd(covariance)
    rotation = (u @ vt).T
    if np.linalg.det(rotation) < 0:  # no reflections: the cloth cannot be turned over in 2-D
        vt[-1] *= -1
        rotation = (u @ vt).T
    return (rest - rest_mean) @ rotation.T + current_mean


class OraclePolicy(FlattenPolicy):
    """Privileged expert: aligns the flat shape to the cloth, then moves the visible corner
    farthest from where it belongs there (people unfold by the corners), unless some other
    visible particle is more than ``1 / corner_share`` times farther from its place (a folded
    sleeve or collar) or every corner is within ``min_error``: then it moves that particle.
    """

    name = "oracle"
    needs_state = True
    min_error = 0.03  # [m]
    corner_share = 0.5

    def act_one(self, env, observation):
        context = self.context
        state = observation["state"].astype(float)
        targets = context.keep_in_view(align_rest_shape(state[:, :2], context.rest_positions[env]))
        pixels, visible = _visible(context, env, state, observation["depth"])
        error = np.where(visible, np.linalg.norm(state[:, :2] - targets, axis=1), -1.0)
        corner_error = error[context.corner_indices]
        if corner_error.max() >= max(self.min_error, self.corner_share * error.max()):
            best = int(context.corner_indices[self._choose_corner(env, corner_error)])
        else:
            best = int(np.argmax(error))
        target = np.array([*targets[best], context.table_heights[env]])
        return np.concatenate(
            [
                context.pixels_to_action(pixels[best]),
                context.pixels_to_action(context.world_to_pixels(target)),
            ]
        )

    def _choose_corner(self, env: int, corner_error: np.ndarray) -> int:
        """Index (into the corners) of the corner to move: the farthest one."""
        return int(np.argmax(corner_error))


class DemonstratorPolicy(OraclePolicy):
    """The oracle made multimodal the way people are, for recording demonstrations.

    Like a person clicking on the marked fabric it moves a marked corner whenever one is out
    of place (``corner_share = 0``), and when several visible corners are about equally far
    from their places (within ``tie_ratio`` of the farthest: symmetric corners, several
    exposed flaps) it chooses among them at random instead of always taking the farthest.
    """

    name = "demonstrator"
    tie_ratio = 0.75
    corner_share = 0.0

    def _choose_corner(self, env: int, corner_error: np.ndarray) -> int:
        good = np.nonzero(corner_error >= self.tie_ratio * corner_error.max())[0]
        return int(self.rng(env).choice(good))
