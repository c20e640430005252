"""Two UR5 arms fling a cloth with the shipped Fling-v1 policy (seed 000).

One episode on a cloth training never saw (size and material drawn from seed 500000): the
side view at six moments of the placement — the swing, the release 0.3 m above the surface
and the landing — and the coverage. Writes ``fling_v1.png``.

python examples/fling_v1.py
"""

import imageio.v3 as iio
import numpy as np

from clothlab.demo import fling_side_camera
from clothlab.policies import make_policy
from clothlab.robots.render import SceneRecorder
from clothlab.tasks.fling_v1 import FlingV1Config, FlingV1Task

task = FlingV1Task(FlingV1Config(), 1)
policy = make_policy(task, "full")
task.reset(np.array([0]), np.array([500_000]))
recorder = SceneRecorder(task.scene, cameras=(fling_side_camera(240, 180),), every=12)
result = task.step(policy.act(task.observation(), np.array([0])), on_frame=recorder)
frames = recorder.frames[:: max(1, len(recorder.frames) // 6)][:6]
gap = np.full((frames[0].shape[0], 4, 3), 255, np.uint8)
iio.imwrite("fling_v1.png", np.concatenate([p for f in frames for p in (f, gap)][:-1], axis=1))
print(
    f"cloth {task.lengths[0]:.2f} m: coverage {result.info['coverage'][0]:.3f}, "
    f"reward {result.reward[0]:.2f} -> fling_v1.png"
)
