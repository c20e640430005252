"""The learned grasp selector of ``clothlab/UnfoldAir-v0``: the grasp-point network in numpy.

Inference needs no torch: the trained weights (``clothlab train grasp-net``, shipped as
``assets/grasp_net.npz``, float16) run through
:func:`clothlab.perception.grasp_points.numpy_forward`. The grasp is the strongest peak of the
direction-field response on the predicted cloth; its 3-D point comes from the depth image
(the seed: "using depth from input for final 6-DoF") and its orientation from the predicted
angles there (3-DoF models: jaws turned in the image plane, approach along the optical axis).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from clothlab.perception.grasp_points import (
    GraspNetSpec,
    direction_response,
    encoder_decoder_layers,
    find_peaks,
    network_input,
    numpy_forward,
)
from clothlab.perception.hanging import cloth_mask, nearest_cloth_pixel, pixel_points
from clothlab.policies.base import PerEnvPolicy
from clothlab.tasks.unfold_air_config import NOMINAL_GRASP_ROTATION, euler_matrix

ASSETS = Path(__file__).resolve().parents[1] / "assets"
LEVELS = 4
#: Peaks below this direction-field response are ignored (2 is a perfect centre).
PEAK_THRESHOLD = 0.5


class GraspNetModel:
    """A trained grasp-point network (numpy weights and what it was trained on)."""

    def __init__(self, params: dict[str, np.ndarray], spec: GraspNetSpec, info: dict) -> None:
        self.params = {k: v.astype(np.float32) for k, v in params.items()}
        self.spec = spec
        self.info = info

    @classmethod
    def from_torch(cls, net, spec: GraspNetSpec) -> GraspNetModel:
        """From a :class:`clothlab.learning.grasp_net.GraspNet`."""
        params = {
            k: v.detach().numpy().copy() for k, v in net.state_dict().items() if k != "log_vars"
        }
        return cls(params, spec, {})

    @classmethod
    def load(cls, path: str | Path) -> GraspNetModel:
        """Reads a model file; missing or corrupt files raise ``FileNotFoundError`` /
        ``ValueError`` naming the file and the command that writes one."""
        path = Path(path)
        hint = "re-create it with `clothlab train grasp-net`"
        if not path.is_file():
            raise FileNotFoundError(f"grasp-net model {path} does not exist; {hint}")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            spec = GraspNetSpec(**json.loads(str(arrays.pop("spec"))))
            info = json.loads(str(arrays.pop("info")))
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise ValueError(f"{path} is not a grasp-net model ({error}); {hint}") from None
        expected = encoder_decoder_layers(LEVELS)
        if set(arrays) != expected:
            raise ValueError(f"{path} has the wrong layers for a grasp-net model; {hint}")
        if arrays["head.weight"].shape[0] != spec.out_channels or not all(
            np.all(np.isfinite(v)) for v in arrays.values()
        ):
            raise ValueError(f"{path} has inconsistent or non-finite weights; {hint}")
        return cls(arrays, spec, info)

    def save(self, path: str | Path, info: dict) -> None:
        """Writes the model (float16 weights, the spec and ``info`` as JSON)."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            path,
            spec=json.dumps(self.spec.__dict__),
            info=json.dumps(info),
            **{k: v.astype(np.float16) for k, v in self.params.items()},
        )

    def forward(self, x: np.ndarray) -> np.ndarray:
        """Network output for one input (C, H, W) -> (out_channels, H, W)."""
        return numpy_forward(self.params, LEVELS, x)

    def peaks(self, output: np.ndarray) -> np.ndarray:
        """Grasp-point peaks ``(u, v, response)`` in the input window, strongest first."""
        response = direction_response(output[0], output[1])
        on_cloth = 1.0 / (1.0 + np.exp(-output[-1]))
        return find_peaks(response * (on_cloth > 0.5), PEAK_THRESHOLD)

    def camera_rotation(self, output: np.ndarray, u: int, v: int) -> np.ndarray:
        """The predicted grasp orientation at a window pixel, camera frame, shape (3, 3)."""
        a = self.spec.angle_channels
        h, w = output.shape[1:]
        patch = output[3 : 3 + a, max(v - 1, 0) : min(v + 2, h), max(u - 1, 0) : min(u + 2, w)]
        values = patch.reshape(a, -1).mean(axis=1)
        if self.spec.dof == 6:
            return euler_matrix(np.arctan2(values[:3], values[3:6]))
        angle = 0.5 * np.arctan2(values[0], values[1])
        return euler_matrix(np.array([0.0, 0.0, angle]))

    def grasps(
        self, observation: dict, count: int = 1
    ) -> list[tuple[np.ndarray, np.ndarray, dict]]:
        """Up to ``count`` grasp poses for an observation, strongest peak first: TCP [m] (3,),
        rotation (3, 3), details (image pixel, response, peaks found)."""
        x, window = network_input(self.spec, observation)
        output = self.forward(x)
        peaks = self.peaks(output)
        if not len(peaks):  # no peak: the strongest response anywhere
            flat = direction_response(output[0], output[1])
            v, u = np.unravel_index(int(np.argmax(flat)), flat.shape)
            peaks = np.array([[u, v, flat[v, u]]], dtype=float)
        points = pixel_points(observation)
        mask = cloth_mask(observation, points)
        h, w = mask.shape
        out = []
        for u, v, response in peaks[:count]:
            rotation = NOMINAL_GRASP_ROTATION @ self.camera_rotation(output, int(u), int(v))
            image_u, image_v = (int(round(c)) for c in window.to_image(np.array([u, v])))
            inside = 0 <= image_u < w and 0 <= image_v < h and mask[image_v, image_u]
            if not inside:
                image_u, image_v = nearest_cloth_pixel(mask, np.array([image_u, image_v], float))
            tcp = points[image_v, image_u] if mask.any() else np.asarray(observation["grippers"][1])
            details = {
                "pixel": (image_u, image_v),
                "response": float(response),
                "peaks": len(peaks),
            }
            out.append((np.asarray(tcp, dtype=float), rotation, details))
        return out

    def grasp(self, observation: dict) -> tuple[np.ndarray, np.ndarray, dict]:
        """The strongest grasp pose (:meth:`grasps`)."""
        return self.grasps(observation, 1)[0]


def validation_errors(model: GraspNetModel, samples) -> dict:
    """Top-peak pixel error to the nearest grasp point [px] and hit rates within 5 / 10 px."""
    errors = []
    for sample in samples:
        output = model.forward(sample.x.astype(np.float32))
        peaks = model.peaks(output)
        if not len(peaks):
            errors.append(np.inf)
            continue
        errors.append(float(np.min(np.linalg.norm(sample.points - peaks[0, :2], axis=1))))
    errors = np.asarray(errors)
    finite = errors[np.isfinite(errors)]
    return {
        "images": len(errors),
        "median_px": float(np.median(finite)) if len(finite) else None,
        "hit5": float(np.mean(errors <= 5.0)),
        "hit10": float(np.mean(errors <= 10.0)),
        "no_peak": int(np.sum(~np.isfinite(errors))),
    }


class GraspNetPolicy(PerEnvPolicy):
    """The grasp-point network's peaks, strongest first, the first the arm can reach
    (``weights``: a model file, default the shipped)."""

    name = "net"

    def __init__(self, context, num_envs: int, weights: str | Path | None = None) -> None:
        super().__init__(context, num_envs)
        self.model = GraspNetModel.load(weights or ASSETS / "grasp_net.npz")

    def act_one(self, env: int, observation) -> np.ndarray:
        from clothlab.policies.unfold_air import PROPOSALS, first_reachable

        proposals = [(t, r) for t, r, _ in self.model.grasps(observation, PROPOSALS)]
        return first_reachable(self.context, env, proposals)
