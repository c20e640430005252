"""clothlab: batched, CPU-first cloth simulation for robotic textile handling.

``import clothlab`` stays light: it registers the ``clothlab/...`` Gymnasium environments but
does not import torch, mujoco or the compiled kernels. The subpackages are imported on demand:

- :mod:`clothlab.cloth`: cloth specs, materials, meshing
- :mod:`clothlab.sim`: the batched XPBD solver, grippers, colliders
- :mod:`clothlab.render`: cameras and the rasterizer
- :mod:`clothlab.metrics`: coverage, IoU, rectangularity, corners, layers, wrinkles
- :mod:`clothlab.scenes`: initial-state generators and cached start sets
"""

__version__ = "0.1.0"

from clothlab.tasks.registry import ENVS, make, make_vec, register_envs  # noqa: E402

register_envs()

__all__ = ["ENVS", "__version__", "make", "make_vec", "register_envs"]
