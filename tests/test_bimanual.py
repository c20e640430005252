"""Absolute / relative coordinates of two end effectors (seed 000)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clothlab.primitives.bimanual import (
    absolute_relative_jacobian,
    from_absolute_relative,
    to_absolute_relative,
)


def test_round_trip_and_halfway_orientation():
    rng = np.random.default_rng(0)
    y1, y2 = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    r1 = Rotation.random(5, random_state=1).as_matrix()
    r2 = Rotation.random(5, random_state=2).as_matrix()
    y_a, y_r, r_a, r_r = to_absolute_relative(y1, y2, r1, r2)
    np.testing.assert_allclose(y_a, (y1 + y2) / 2)
    np.testing.assert_allclose(r1 @ r_r, r2, atol=1e-12)
    # R_a is halfway: the same rotation takes R1 to R_a and R_a to R2.
    np.testing.assert_allclose(np.swapaxes(r1, 1, 2) @ r_a, np.swapaxes(r_a, 1, 2) @ r2, atol=1e-9)
    back = from_absolute_relative(y_a, y_r, r_a, r_r)
    for got, expected in zip(back, (y1, y2, r1, r2), strict=True):
        np.testing.assert_allclose(got, expected, atol=1e-9)


def test_absolute_trajectory_with_fixed_relative_posture():
    path = np.column_stack([np.linspace(0, 0.4, 10), np.zeros(10), np.linspace(0.5, 0.1, 10)])
    y1, y2, _, _ = from_absolute_relative(path, np.array([0.0, 0.6, 0.0]))
    np.testing.assert_allclose(y2 - y1, np.tile([0.0, 0.6, 0.0], (10, 1)))
    np.testing.assert_allclose((y1 + y2) / 2, path)


def _planar_arm(q, base):
    """Position and 6xn Jacobian of a 2-link planar arm (links 0.4 m, 0.3 m) in the x-z plane."""
    a, b = q
    x = base[0] + 0.4 * np.cos(a) + 0.3 * np.cos(a + b)
    z = base[2] + 0.4 * np.sin(a) + 0.3 * np.sin(a + b)
    jac = np.zeros((6, 2))
    jac[0] = [-0.4 * np.sin(a) - 0.3 * np.sin(a + b), -0.3 * np.sin(a + b)]
    jac[2] = [0.4 * np.cos(a) + 0.3 * np.cos(a + b), 0.3 * np.cos(a + b)]
    jac[4] = [-1.0, -1.0]  # rotation about -y for a positive angle in x-z
    return np.array([x, base[1], z]), jac


def test_stacked_jacobian_matches_finite_differences():
    q1, q2 = np.array([0.3, 0.5]), np.array([2.2, -0.4])
    bases = (np.zeros(3), np.array([0.0, 0.5, 0.0]))
    _, j1 = _planar_arm(q1, bases[0])
    _, j2 = _planar_arm(q2, bases[1])
    jacobian = absolute_relative_jacobian(j1, j2)
    assert jacobian.shape == (12, 4)
    dq = np.array([1e-6, -2e-6, 1.5e-6, 0.5e-6])

    def frames(q):
        p1, _ = _planar_arm(q[:2], bases[0])
        p2, _ = _planar_arm(q[2:], bases[1])
        y_a, y_r, _, _ = to_absolute_relative(p1, p2)
        return np.concatenate([y_a, y_r])

    q = np.concatenate([q1, q2])
    numeric = frames(q + dq) - frames(q)
    np.testing.assert_allclose(numeric, (jacobian @ dq)[[0, 1, 2, 6, 7, 8]], atol=1e-10)
    with pytest.raises(ValueError, match="equal rows"):
        absolute_relative_jacobian(np.zeros((6, 2)), np.zeros((3, 2)))


def test_bad_inputs():
    with pytest.raises(ValueError, match="same shape"):
        to_absolute_relative(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="rotation matrices"):
        to_absolute_relative(np.zeros(3), np.ones(3), 2 * np.eye(3))
