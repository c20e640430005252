"""The image-to-motion augmentations (seed 000): a spatial augmentation moves the labels
exactly as it moves the image, and the augmented motion's DMP path is exactly the transformed
path of the original; colour jitters leave labels alone."""

import numpy as np
import pytest

from clothlab.dmp.grab_drop import ACTION_DIM, GrabDropMotion
from clothlab.learning.motion_augment import (
    MotionAugmentConfig,
    augment_motion,
    imagenet_normalize,
    planckian_rgb,
    random_spatial_map,
    transform_motion,
)

AXES = (1, -1)  # Flatten-v0's top-down camera: world x along u, world y against v
SPATIAL_ONLY = MotionAugmentConfig(color=0.0, planckian=0.0, output_size=96)


def _dot_image(uv: np.ndarray, size: int = 64) -> np.ndarray:
    image = np.zeros((size, size, 3), np.uint8)
    u, v = np.rint((uv + 1) / 2 * (size - 1)).astype(int)
    image[v - 1 : v + 2, u - 1 : u + 2] = 255
    return image


@pytest.mark.parametrize("seed", range(12))
def test_the_grab_label_follows_the_dot_at_the_grab_point(seed):
    rng = np.random.default_rng(seed)
    action = np.zeros(ACTION_DIM)
    action[:4] = rng.uniform(-0.5, 0.5, 4)
    action[:2] = np.rint((action[:2] + 1) / 2 * 63) / 63 * 2 - 1  # the dot's exact centre
    image, out = augment_motion(_dot_image(action[:2]), action, rng, AXES, SPATIAL_ONLY)
    weight = image[..., 0].astype(float)
    rows, cols = np.indices(weight.shape)
    centroid = np.array([(cols * weight).sum(), (rows * weight).sum()]) / weight.sum()
    expected = (out[:2] + 1) / 2 * (SPATIAL_ONLY.output_size - 1)
    assert np.linalg.norm(centroid - expected) < 1.5  # [px]


def test_the_augmented_motions_path_is_the_transformed_path():
    rng = np.random.default_rng(3)
    wide = (np.full(2, -10.0), np.full(2, 10.0))
    metres = 0.5  # per normalized unit
    signs = np.diag(np.array(AXES, float))

    def world(uv, z):
        return np.array([*(metres * signs @ uv), z])

    for _ in range(5):
        action = rng.uniform(-0.4, 0.4, ACTION_DIM)
        matrix = random_spatial_map(rng, MotionAugmentConfig(flip=0.5, affine=1.0, crop=1.0))
        moved = transform_motion(action, matrix, AXES)
        paths = []
        for a in (action, moved):
            motion = GrabDropMotion.decode(a[None])
            start, goal = world(a[:2], 0.0)[None], world(a[2:4], 0.01)[None]
            paths.append(motion.waypoints(start, goal, 0.01, np.zeros(1), wide)[:, 0])
        linear = signs @ matrix[:2, :2] @ signs
        expected = paths[0].copy()
        expected[:, :2] = paths[0][:, :2] @ linear.T + metres * signs @ matrix[:2, 2]
        np.testing.assert_allclose(paths[1], expected, atol=1e-9)


def test_nothing_drawn_resizes_only_and_keeps_the_labels():
    config = MotionAugmentConfig(flip=0, affine=0, crop=0, color=0, planckian=0, output_size=64)
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    action = rng.uniform(-1, 1, ACTION_DIM)
    out_image, out_action = augment_motion(image, action, rng, AXES, config)
    np.testing.assert_array_equal(out_image, image)
    np.testing.assert_array_equal(out_action, action)


def test_colour_jitters_change_the_image_not_the_labels():
    config = MotionAugmentConfig(flip=0, affine=0, crop=0, color=1, planckian=1, output_size=32)
    rng = np.random.default_rng(1)
    image = np.full((32, 32, 3), 128, np.uint8)
    action = rng.uniform(-1, 1, ACTION_DIM)
    out_image, out_action = augment_motion(image, action, rng, AXES, config)
    np.testing.assert_array_equal(out_action, action)
    assert out_image.dtype == np.uint8 and np.abs(out_image.astype(int) - 128).max() > 2
    warm, neutral, cold = planckian_rgb(3000), planckian_rgb(6500), planckian_rgb(15000)
    assert warm[0] / warm[2] > 2 and cold[2] > cold[0]
    np.testing.assert_allclose(neutral, 1.0, atol=0.02)


def test_imagenet_normalization_and_bad_input():
    out = imagenet_normalize(np.full((2, 4, 4, 3), 255, np.uint8))
    assert out.shape == (2, 3, 4, 4)
    np.testing.assert_allclose(
        out[0, :, 0, 0], (1 - np.array([0.485, 0.456, 0.406])) / [0.229, 0.224, 0.225], rtol=1e-6
    )
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="image"):
        augment_motion(np.zeros((4, 5, 3), np.uint8), np.zeros(ACTION_DIM), rng, AXES)
    with pytest.raises(ValueError, match="action"):
        augment_motion(np.zeros((4, 4, 3), np.uint8), np.full(ACTION_DIM, np.nan), rng, AXES)


def _marked_towel_view():
    """A rendered view of a crumpled, marked square towel, its ``motion-kp`` label and the
    normalized template places of its corners."""
    from clothlab.policies import make_policy
    from clothlab.tasks.flatten import FlattenConfig
    from clothlab.tasks.flatten_motion import FlattenMotionTask

    config = FlattenConfig(cloth="square-0.5", markers=True, start_pool=2, obs_mode="rgbd+state")
    task = FlattenMotionTask(config, 1)
    task.reset(np.arange(1), np.array([1]))
    policy = make_policy(task, "motion-kp")
    policy.reset(np.arange(1), np.array([1]))
    observation = task.observation()
    label = policy.act(observation, np.arange(1))[0]
    context = task.policy_context()
    rest = context.rest_positions[0][context.corner_indices]
    table = np.full(len(rest), context.table_heights[0])
    places = np.stack(
        [context.pixels_to_action(p) for p in context.world_to_pixels(np.c_[rest, table])]
    )  # fmt: skip
    return observation["rgb"][0], label, places


def _corner_colour_at(image: np.ndarray, uv: np.ndarray) -> int:
    """The corner whose marker hue dominates the saturated pixels near a normalized point."""
    import cv2

    from clothlab.render.markers import CORNER_HUES

    size = image.shape[0]
    u, v = np.rint((uv + 1) / 2 * (size - 1)).astype(int)
    patch = cv2.cvtColor(np.ascontiguousarray(image[v - 3 : v + 4, u - 3 : u + 4]),
                         cv2.COLOR_RGB2HSV).reshape(-1, 3)  # fmt: skip
    hues = patch[patch[:, 1] >= 90, 0].astype(float) * 2.0
    gaps = np.abs((hues[:, None] - np.array(CORNER_HUES[:4]) + 180.0) % 360.0 - 180.0)
    return int(np.bincount(np.argmin(gaps, axis=1), minlength=4).argmax())


def test_repainted_marks_keep_the_keypoint_rule_under_flips_and_quarter_turns():
    """With a view-fixed template (``motion-kp``: corner k goes to its place P_k), every
    augmented sample still says "the corner of colour j at the grab point goes to P_j": the
    marks are repainted to follow the places. Without repainting a flip breaks the rule."""
    image, label, places = _marked_towel_view()
    corner = _corner_colour_at(image, label[:2])
    assert np.allclose(label[2:4], places[corner], atol=0.02)  # the rule on the rendered view
    config = MotionAugmentConfig.fixed_places(output_size=96)
    config = MotionAugmentConfig(**{**config.__dict__, "color": 0.0, "planckian": 0.0})
    seen = set()
    for seed in range(24):
        rng = np.random.default_rng(seed)
        augmented, moved = augment_motion(image, label, rng, AXES, config, corner_places=places)
        corner = _corner_colour_at(augmented, moved[:2])
        assert np.allclose(moved[2:4], places[corner], atol=0.02), seed
        seen.add(tuple(np.round(moved[2:4], 2)))
        plain, moved = augment_motion(image, label, np.random.default_rng(seed), AXES, config)
        if not np.allclose(moved[2:4], label[2:4], atol=0.02):  # the map moved the place
            assert not np.allclose(moved[2:4], places[_corner_colour_at(plain, moved[:2])],
                                   atol=0.02)  # fmt: skip
    assert len(seen) == 4  # the drop went to every place


def test_a_map_that_does_not_permute_the_places_is_refused():
    from clothlab.learning.motion_augment import place_permutation

    places = np.array([[-0.5, 0.5], [0.5, 0.5], [0.5, -0.5], [-0.5, -0.5]])
    flip = np.diag([-1.0, 1.0, 1.0])
    assert place_permutation(flip, places).tolist() == [1, 0, 3, 2]
    shift = np.eye(3)
    shift[0, 2] = 0.1
    with pytest.raises(ValueError, match="permute"):
        place_permutation(shift, places)


def test_mark_at_grab_sees_a_shown_corner_mark_and_not_bare_fabric():
    """The training filter ``--shown-grabs-only``: on a rendered marked view the motion-kp
    label's grab point (a visible corner) shows its mark; the fabric's middle and the grey
    table do not."""
    from clothlab.learning.motion_augment import mark_at_grab

    image, label, _ = _marked_towel_view()
    mask = image.min(axis=-1) > 150  # white fabric
    rows, cols = np.nonzero(mask)
    middle = np.array([cols.mean(), rows.mean()]) / (image.shape[0] - 1) * 2 - 1
    labels = np.stack([label, label, label])
    labels[1, :2] = middle
    labels[2, :2] = (-0.98, -0.98)  # the view's corner: table
    assert mark_at_grab(np.stack([image] * 3), labels).tolist() == [True, False, False]
