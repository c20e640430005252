"""Elementary functions whose results do not depend on the CPU's vector width.

Why: numpy picks SIMD code for ``exp``, ``log`` and ``power`` at run time (AVX-512 or AVX2),
and the two differ in the last bit. Fed into a chaotic cloth simulation (a start set, a
carry motion, a policy's sampled action), one ulp becomes a different benchmark figure on a
different CPU. These helpers evaluate the C library's scalar functions element by element,
which every x86-64 CPU with FMA computes alike; they are meant for the small arrays on
benchmark paths (trajectories, basis functions, mixture weights), not for bulk work.
"""

from __future__ import annotations

import math

import numpy as np


def _elementwise(function, values) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    flat = np.fromiter((function(v) for v in array.ravel().tolist()), float, array.size)
    return flat.reshape(array.shape)


def exp(values) -> np.ndarray:
    """``e ** values`` elementwise, the same on every CPU; any shape."""
    return _elementwise(math.exp, values)


def log(values) -> np.ndarray:
    """Natural logarithm elementwise, the same on every CPU; any shape (values > 0)."""
    return _elementwise(math.log, values)


def linear(x, weight, bias) -> np.ndarray:
    """``x @ weight.T + bias`` in float64 with a summation order fixed by numpy's pairwise sum,
    not by a BLAS library's CPU-specific blocking.

    Args:
        x: Inputs, shape (B, N).
        weight: Weights, shape (M, N).
        bias: Biases, shape (M,).

    Returns:
        Outputs, shape (B, M), float64.
    """
    x = np.asarray(x, dtype=np.float64)
    weight = np.asarray(weight, dtype=np.float64)
    return (x[:, None, :] * weight[None, :, :]).sum(axis=2) + np.asarray(bias, dtype=np.float64)
