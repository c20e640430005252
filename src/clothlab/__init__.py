"""clothlab: batched, CPU-first cloth simulation for robotic textile handling.

``import clothlab`` stays light: it does not import torch, mujoco or the compiled kernels. The
subpackages are imported on demand:

- :mod:`clothlab.cloth`: cloth specs, materials, meshing
- :mod:`clothlab.sim`: the batched XPBD solver, grippers, colliders
- :mod:`clothlab.render`: cameras and the rasterizer
- :mod:`clothlab.metrics`: coverage, IoU, rectangularity, corners, layers, wrinkles
- :mod:`clothlab.scenes`: initial-state generators and cached start sets
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
