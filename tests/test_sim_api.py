"""Bad input to the simulator raises clear errors before any kernel runs."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.sim import Box, Capsule, ClothSim, GripperSpec, SimConfig, Sphere


@pytest.fixture
def sim(towel):
    return ClothSim(towel, 2, grippers=2)


def test_nan_gripper_targets(sim):
    targets = sim.gripper_positions
    targets[1, 0, 2] = np.nan
    with pytest.raises(ValueError, match="targets contains NaN"):
        sim.set_gripper_targets(targets)


def test_wrong_target_shape(sim):
    with pytest.raises(ValueError, match=r"targets must have shape \(2, 2, 3\)"):
        sim.set_gripper_targets(np.zeros((2, 3)))


def test_gripper_index_out_of_range(sim):
    with pytest.raises(ValueError, match="gripper index out of range"):
        sim.close_grippers(5)
    with pytest.raises(ValueError, match="gripper index out of range"):
        sim.open_grippers([-1])


def test_reset_with_wrong_positions(sim):
    with pytest.raises(ValueError, match="positions must have shape"):
        sim.reset(np.zeros((2, 3, 3)))
    bad = sim.positions
    bad[0, 0, 0] = np.inf
    with pytest.raises(ValueError, match="positions contains NaN or infinite"):
        sim.reset(bad)
    with pytest.raises(ValueError, match="env_ids"):
        sim.reset(env_ids=[7])


@pytest.mark.parametrize(
    "kwargs, argument",
    [
        ({"num_envs": 0}, "num_envs"),
        ({"scales": [1.0, -1.0]}, "scales"),
        ({"grippers": -1}, "grippers"),
    ],
)
def test_bad_constructor_arguments(towel, kwargs, argument):
    kwargs = {"num_envs": 2, **kwargs}
    with pytest.raises(ValueError, match=argument):
        ClothSim(towel, **kwargs)


def test_bad_step_and_config(sim):
    with pytest.raises(ValueError, match="frames"):
        sim.step(0)
    with pytest.raises(ValueError, match="substeps"):
        SimConfig(substeps=0)
    with pytest.raises(ValueError, match="strain_tolerance"):
        SimConfig(strain_tolerance=-0.1)
    with pytest.raises(ValueError, match="radius"):
        GripperSpec(radius=0.0)


def test_bad_colliders():
    with pytest.raises(ValueError, match="radius"):
        Sphere(radius=-0.1)
    with pytest.raises(ValueError, match="half_extents"):
        Box(half_extents=(0.1, 0.0, 0.1))
    with pytest.raises(ValueError, match="rotation"):
        Capsule(radius=0.1, half_length=0.2, rotation=(2.0,) * 9)


def test_teleporting_a_loaded_gripper_is_refused(sim):
    tips = sim.positions[:, [0, 1]]
    sim.teleport_grippers(tips)
    sim.close_grippers()
    with pytest.raises(ValueError, match="holds cloth"):
        sim.teleport_grippers(tips + 0.1)


def test_table_height_validation(sim):
    with pytest.raises(ValueError, match="height"):
        sim.set_table(height=np.nan)
    with pytest.raises(ValueError, match="belt_velocity"):
        sim.set_table(belt_velocity=(0.1, 0.2, 0.3))


def test_set_scales_equals_building_with_those_scales():
    from clothlab.cloth import square

    spec = square(0.4, 10)

    def hang(sim):
        corner = sim.positions[:, sim.mesh.corner_indices[[2]]]
        sim.teleport_grippers(corner)
        sim.close_grippers()
        sim.set_gripper_targets(corner + np.array([0.0, 0.0, 0.5]))
        sim.step(40)
        return sim.positions

    built = ClothSim(spec, 2, grippers=1, scales=[1.0, 0.6])
    changed = ClothSim(spec, 2, grippers=1)
    changed.set_scales(0.6, env_ids=[1])
    np.testing.assert_array_equal(changed.scales, [1.0, 0.6])
    np.testing.assert_allclose(changed.flat_areas, built.flat_areas)
    np.testing.assert_array_equal(hang(changed), hang(built))
    with pytest.raises(ValueError, match="positive"):
        changed.set_scales(-1.0)


def test_the_kernel_cache_is_keyed_by_the_solver_source(monkeypatch, tmp_path):
    """Numba checks only a kernel's own file; the folder key covers every solver file."""
    import os

    import numba

    from clothlab.sim import _numba_cache

    if not os.environ.get("NUMBA_CACHE_DIR"):
        assert numba.config.CACHE_DIR.endswith(_numba_cache.source_key())
    monkeypatch.setenv("CLOTHLAB_CACHE", str(tmp_path))
    assert _numba_cache.cache_folder() == tmp_path / "numba" / _numba_cache.source_key()
    assert len(_numba_cache.source_key()) == 16
