"""Dynamic movement primitives: learning, batched rollout, task-parameter weighting, smoothing.

Implements the trajectory side of seed ``002_6fc9697f4ebe333d.txt`` (III.D-E): discrete DMPs in
the Ijspeert form with the seed's constants, the task-parameter-weighted generalization of
eqs. (10)-(11), and GMM/GMR fusion of several noisy demonstrations into one.
"""

from clothlab.dmp.dmp import DMP, DMPConfig, rollout_batch
from clothlab.dmp.smoothing import gmr_mean_trajectory
from clothlab.dmp.task_weighting import TaskWeightedDMP, task_weights

__all__ = [
    "DMP",
    "DMPConfig",
    "TaskWeightedDMP",
    "gmr_mean_trajectory",
    "rollout_batch",
    "task_weights",
]
