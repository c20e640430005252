"""The grasp-point network on a hanging towel it never saw in training (seed 000).

One trial of ``clothlab/UnfoldAir-v0`` on an unseen item: the front camera's view of the cloth
hanging from its lowest point, the network's grasp-point response (the direction-field kernels
on its predicted directions) with the chosen grasp, and the cloth after the stretch. Writes
``unfold_air.png``.

python examples/unfold_air.py
"""

import imageio.v3 as iio
import numpy as np

from clothlab.perception.grasp_points import direction_response, network_input
from clothlab.policies import make_policy
from clothlab.tasks.unfold_air import UnfoldAirTask
from clothlab.tasks.unfold_air_config import ITEMS, UnfoldAirConfig

SEED = 8 * 1000 + 3  # towel item 3 (unseen), beyond the benchmark's seeds
task = UnfoldAirTask(UnfoldAirConfig(garment="towel"), 1)
task.reset(np.array([0]), np.array([SEED]))
policy = make_policy(task, "net")
observation = task.observation()
single = {k: v[0] for k, v in observation.items()}
model = policy.model
x, window = network_input(model.spec, single)
output = model.forward(x)
response = np.clip(direction_response(output[0], output[1]) / 2.0, 0.0, 1.0)
tcp, rotation, details = model.grasp(single)
result = task.step(policy.act(observation, np.array([0])))

before = single["rgb"].copy()
heat = np.zeros(before.shape[:2])
h, w = heat.shape
v_image, u_image = np.mgrid[0:h, 0:w]
local = window.to_input(np.stack([u_image, v_image], axis=-1)).round().astype(int)
rows, columns = response.shape
inside = (local[..., 0] >= 0) & (local[..., 0] < columns) & (local[..., 1] >= 0)
inside &= local[..., 1] < rows
heat[inside] = response[local[..., 1][inside], local[..., 0][inside]]
overlay = (0.5 * before + 0.5 * np.stack([255 * heat, 40 * heat, 0 * heat], axis=-1)).astype(
    np.uint8
)
u, v = details["pixel"]
overlay[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3] = (40, 255, 40)
after = task.observation()["rgb"][0]
VIEW = (slice(60, 300), slice(156, 396))  # the part of the image around the hang pose
gap = np.full((240, 4, 3), 255, np.uint8)
panels = [before[VIEW], gap, overlay[VIEW], gap, after[VIEW]]
image = np.concatenate(panels, axis=1)
iio.imwrite("unfold_air.png", image.repeat(2, axis=0).repeat(2, axis=1))
item = ITEMS[int(result.info["item"][0])].name
print(
    f"{item}: grasp {'held' if result.info['grasp_success'][0] else 'failed'}, coverage "
    f"{result.info['coverage'][0]:.3f} -> unfold_air.png"
)
