"""Augmentation of (image, motion) samples for image-to-motion flattening (seed
``000_d62a6d0bedc103ee.txt``, L575-589), with the motion transformed exactly with the image.

The seed's list, in its order: horizontal and vertical flip (50 % each); shift (+-0.0625 of
the side), scale (+-0.1) and rotation (+-90 degrees) together (50 %); random resized crop
(100 %: 15-100 % of the image's area, resized to 256 x 256); colour jitter of hue, saturation
and value (50 %); Planckian (illumination) jitter (50 %); ImageNet normalization
(:func:`imagenet_normalize`, applied by the network's input). The seed gives no jitter
magnitudes: hue +-0.05 of the circle and saturation/value factors in 0.8-1.2 here.

Labels are :mod:`clothlab.dmp.grab_drop` encodings (80 values). Every spatial transform is one
affine map ``n -> A n + b`` of normalized image coordinates (image centre 0, borders +-1); the
grab and drop points are mapped by it, and the DMP's (x, y) forcing weights by its linear part
seen in world axes (``D A D`` with ``D`` the signs of the world axes along the image's u and
v): the DMP is linear in (position, goal, weights), so the augmented motion's path is exactly
the transformed path of the original. Duration and the z weights are unchanged. A spatial
draw that would put the grab or drop point out of view is drawn again (up to 10 times, then
the image is only resized).

Labels that put a marked corner at a place fixed in the view (the ``kp-far`` teacher: corner k to
its template place P_k) are equivariant only under the maps that permute the template's places
(for a square template centred in the view: the flips and quarter turns), and only if the marks
move with the places: :func:`augment_motion` given ``corner_places`` repaints the mark of corner
k with the colour of corner j where the map sends P_k to P_j, so a flipped image again shows
"corner j's colour goes to P_j". ``MotionAugmentConfig.fixed_places()`` is that set: flips,
quarter turns, colour and illumination jitter (no shift, scale, free rotation or crop, which
would move the places off the template).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from clothlab.dmp.grab_drop import ACTION_DIM, NUM_BASIS
from clothlab.policies.motion_net import imagenet_normalize  # the network's input, re-exported
from clothlab.render.markers import CORNER_HUES


@dataclass(frozen=True)
class MotionAugmentConfig:
    """Probabilities and ranges of the seed's augmentations (see the module).

    Attributes:
        flip: Chance of a horizontal flip, and separately of a vertical one.
        affine: Chance of the joint shift / scale / rotation.
        shift: Largest shift, a fraction of the image's side.
        scale: Largest relative change of scale.
        rotation_deg: Largest rotation [deg].
        crop: Chance of the random resized crop.
        crop_area: Range of the crop's area, a fraction of the image's.
        crop_ratio: Range of the crop's aspect ratio (log-uniform).
        output_size: Side of the augmented image [px].
        color: Chance of the hue / saturation / value jitter.
        hue: Largest hue shift, a fraction of the colour circle.
        saturation, value: Ranges of the saturation and value factors.
        planckian: Chance of the illumination jitter.
        temperature_k: Range of the black-body illuminant's temperature [K].
        quarter_turns: Rotate by a random multiple of 90 degrees (at ``affine``'s chance)
            instead of a free angle with shift and scale.
    """

    flip: float = 0.5
    affine: float = 0.5
    shift: float = 0.0625
    scale: float = 0.1
    rotation_deg: float = 90.0
    crop: float = 1.0
    crop_area: tuple[float, float] = (0.15, 1.0)
    crop_ratio: tuple[float, float] = (3 / 4, 4 / 3)
    output_size: int = 256
    color: float = 0.5
    hue: float = 0.05
    saturation: tuple[float, float] = (0.8, 1.2)
    value: tuple[float, float] = (0.8, 1.2)
    planckian: float = 0.5
    temperature_k: tuple[float, float] = (3000.0, 15000.0)
    quarter_turns: bool = False

    @classmethod
    def fixed_places(cls, output_size: int = 256) -> MotionAugmentConfig:
        """The augmentations that keep a view-fixed template's places (see the module)."""
        return cls(crop=0.0, quarter_turns=True, output_size=output_size)


def random_spatial_map(rng: np.random.Generator, config: MotionAugmentConfig) -> np.ndarray:
    """One random draw of the spatial augmentations: an affine map of normalized image
    coordinates (centre 0, borders +-1) as a 3 x 3 matrix."""
    matrix = np.eye(3)
    if rng.random() < config.flip:
        matrix = np.diag([-1.0, 1.0, 1.0]) @ matrix
    if rng.random() < config.flip:
        matrix = np.diag([1.0, -1.0, 1.0]) @ matrix
    if rng.random() < config.affine:
        if config.quarter_turns:
            cos, sin = ((0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(rng.integers(3))]
            step = np.array([[cos, -sin, 0.0], [sin, cos, 0.0]])  # 90, 180 or 270 degrees
        else:
            angle = np.radians(rng.uniform(-config.rotation_deg, config.rotation_deg))
            scale = rng.uniform(1.0 - config.scale, 1.0 + config.scale)
            shift = rng.uniform(-config.shift, config.shift, 2) * 2.0  # the side is 2 wide
            c, s = scale * np.cos(angle), scale * np.sin(angle)
            step = np.array([[c, -s, shift[0]], [s, c, shift[1]]])
        matrix = np.vstack([step, [0.0, 0.0, 1.0]]) @ matrix
    if rng.random() < config.crop:
        area = rng.uniform(*config.crop_area)
        ratio = np.exp(rng.uniform(*np.log(config.crop_ratio)))
        half = np.minimum([np.sqrt(area * ratio), np.sqrt(area / ratio)], 1.0)  # half-sides
        centre = rng.uniform(-1.0 + half, 1.0 - half)
        crop = np.diag([1 / half[0], 1 / half[1], 1.0])  # the crop onto the whole output
        crop[:2, 2] = -centre / half
        matrix = crop @ matrix
    return matrix


def _pixel_matrix(matrix: np.ndarray, size_in: int, size_out: int) -> np.ndarray:
    """The 2 x 3 map from input pixels to output pixels of a normalized-coordinate map."""
    to_normal = np.array([[2 / (size_in - 1), 0, -1], [0, 2 / (size_in - 1), -1], [0, 0, 1]])
    half = (size_out - 1) / 2
    to_pixel = np.array([[half, 0, half], [0, half, half], [0, 0, 1]])
    return (to_pixel @ matrix @ to_normal)[:2]


def transform_motion(
    action: np.ndarray, matrix: np.ndarray, world_axes: tuple[int, int]
) -> np.ndarray:
    """A motion encoding (ACTION_DIM,) under a normalized-coordinate affine map (3 x 3)."""
    out = np.array(action, dtype=float)
    for k in (0, 2):  # grab, drop
        out[k : k + 2] = matrix[:2, :2] @ out[k : k + 2] + matrix[:2, 2]
    signs = np.diag(np.asarray(world_axes, dtype=float))
    linear = signs @ matrix[:2, :2] @ signs
    weights = out[5:].reshape(3, NUM_BASIS)
    weights[:2] = linear @ weights[:2]
    out[5:] = weights.ravel()
    return out


def planckian_rgb(temperature_k: float) -> np.ndarray:
    """The sRGB colour (mean 1) of a black body at ``temperature_k`` [K] (Tanner Helland's
    fit of the CIE 1964 black-body colours, 1000-40000 K)."""
    t = float(np.clip(temperature_k, 1000.0, 40000.0)) / 100.0
    red = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    if t <= 66:
        green = 99.4708025861 * np.log(t) - 161.1195681661
    else:
        green = 288.1221695283 * (t - 60) ** -0.0755148492
    blue = (
        255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    )
    rgb = np.clip([red, green, blue], 1.0, 255.0)
    return rgb / rgb.mean()


def _colour(image: np.ndarray, rng: np.random.Generator, config: MotionAugmentConfig):
    out = image
    if rng.random() < config.color:
        hsv = cv2.cvtColor(out, cv2.COLOR_RGB2HSV).astype(np.float64)
        hsv[..., 0] = (hsv[..., 0] + rng.uniform(-config.hue, config.hue) * 180.0) % 180.0
        hsv[..., 1] *= rng.uniform(*config.saturation)
        hsv[..., 2] *= rng.uniform(*config.value)
        hsv = np.clip(np.rint(hsv), 0, [179, 255, 255]).astype(np.uint8)
        out = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
    if rng.random() < config.planckian:
        tint = planckian_rgb(rng.uniform(*config.temperature_k))
        out = np.clip(np.rint(out * tint), 0, 255).astype(np.uint8)
    return out


def place_permutation(matrix: np.ndarray, places: np.ndarray, tolerance: float = 0.02):
    """Where a normalized-coordinate map (3 x 3) sends each place: ``j[k]`` with the map
    taking ``places[k]`` to ``places[j[k]]``, shape (K,) int.

    Raises:
        ValueError: If some place is not sent onto a place (within ``tolerance``).
    """
    places = np.asarray(places, dtype=float)
    moved = places @ matrix[:2, :2].T + matrix[:2, 2]
    gaps = np.linalg.norm(moved[:, None] - places[None], axis=2)
    permutation = np.argmin(gaps, axis=1)
    if np.any(gaps[np.arange(len(places)), permutation] > tolerance) or len(
        set(permutation.tolist())
    ) != len(places):
        raise ValueError("the spatial map does not permute the template's places")
    return permutation


def repaint_marks(image: np.ndarray, permutation: np.ndarray) -> np.ndarray:
    """The image with the mark of corner k repainted in corner ``permutation[k]``'s hue.

    A mark is a saturated pixel within 12 degrees of its corner's hue (the marker hues are at
    least 57 degrees apart; shading and blending with the white fabric or the black outline
    change saturation and value, not hue).
    """
    if np.array_equal(permutation, np.arange(len(permutation))):
        return image
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    hue = hsv[..., 0].astype(np.float64) * 2.0  # [deg]
    marked = (hsv[..., 1] >= 90) & (hsv[..., 2] >= 40)
    masks = []
    for k in range(len(permutation)):
        gap = np.abs((hue - CORNER_HUES[k] + 180.0) % 360.0 - 180.0)
        masks.append(marked & (gap <= 12.0))
    out = hsv.copy()
    for k, mask in enumerate(masks):
        out[..., 0][mask] = int(round(CORNER_HUES[int(permutation[k])] / 2.0)) % 180
    return cv2.cvtColor(out, cv2.COLOR_HSV2RGB)


def mark_at_grab(images: np.ndarray, labels: np.ndarray, radius: int = 3) -> np.ndarray:
    """Whether each view shows a corner mark near its label's grab point.

    Args:
        images: Views, shape (N, H, H, 3) uint8.
        labels: Grab-drop encodings, shape (N, ACTION_DIM); the grab point is ``[:2]`` in
            normalized image coordinates.
        radius: Half side of the searched patch [px].

    Returns:
        Whether a saturated pixel (HSV saturation > 80 of 255; fabric, outline and table are
        grey) lies within ``radius`` px of the grab point, shape (N,).
    """
    side = images.shape[1]
    shown = np.zeros(len(images), bool)
    for k, (image, label) in enumerate(zip(images, labels, strict=True)):
        u, v = np.round((label[:2] + 1.0) * 0.5 * (side - 1)).astype(int)
        patch = image[max(v - radius, 0) : v + radius + 1, max(u - radius, 0) : u + radius + 1]
        shown[k] = patch.size > 0 and cv2.cvtColor(patch, cv2.COLOR_RGB2HSV)[..., 1].max() > 80
    return shown


def augment_motion(
    image: np.ndarray,
    action: np.ndarray,
    rng: np.random.Generator,
    world_axes: tuple[int, int],
    config: MotionAugmentConfig | None = None,
    corner_places: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A randomly augmented copy of one sample.

    Args:
        image: RGB image, shape (H, H, 3) uint8 (square, top-down).
        action: Its motion encoding, shape (ACTION_DIM,).
        rng: Random generator.
        world_axes: Signs of the world x and y axes along the image's u and v (+1 or -1).
        config: Probabilities and ranges.
        corner_places: Normalized image points (K, 2) where the label puts marked corner k
            (a view-fixed template); given, the marks are repainted to follow the places
            (``config`` must then only permute them: ``MotionAugmentConfig.fixed_places``).

    Returns:
        The image, shape (S, S, 3) uint8 with S = ``config.output_size``, and its encoding.
    """
    config = config or MotionAugmentConfig()
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] != image.shape[1]:
        raise ValueError(f"image must have shape (H, H, 3), got {image.shape}")
    action = np.asarray(action, dtype=float)
    if action.shape != (ACTION_DIM,) or not np.all(np.isfinite(action)):
        raise ValueError(f"action must be a finite encoding of shape ({ACTION_DIM},)")
    matrix = np.eye(3)
    for _ in range(10):
        draw = random_spatial_map(rng, config)
        moved = transform_motion(action, draw, world_axes)
        if np.all(np.abs(moved[:4]) <= 1.0):
            matrix = draw
            break
    size = config.output_size
    pixels = _pixel_matrix(matrix, image.shape[0], size)
    warped = cv2.warpAffine(
        np.ascontiguousarray(image, dtype=np.uint8), pixels, (size, size),
        flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE,
    )  # fmt: skip
    if corner_places is not None:
        warped = repaint_marks(warped, place_permutation(matrix, corner_places))
    return _colour(warped, rng, config), transform_motion(action, matrix, world_axes)


__all__ = [
    "MotionAugmentConfig",
    "augment_motion",
    "imagenet_normalize",
    "place_permutation",
    "planckian_rgb",
    "random_spatial_map",
    "repaint_marks",
    "transform_motion",
]
