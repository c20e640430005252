"""Material.compression_ratio: how much an edge shorter than its rest length pushes back."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from clothlab.cloth import Material, square
from clothlab.sim import ClothSim, SimConfig
from clothlab.sim.constraints import prepare_denominators, project_distances


def _sweep(length: float, ratio: float, rest: float = 0.02) -> float:
    """One distance sweep on a single edge of ``length`` [m]; its length afterwards."""
    x = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])
    w = np.ones(2)
    constraints = np.array([[0, 1]], dtype=np.int32)
    params = np.array([1e-4, 1e-3])  # stretch and shear compliance [m/N]
    stretched, compressed = np.zeros(1), np.zeros(1)
    kinds = np.zeros(1, dtype=np.int32)
    prepare_denominators(w, constraints, kinds, params, ratio, 1e-3, stretched, compressed)
    held_by = np.full(2, -1, dtype=np.int32)
    reaction = np.zeros((1, 3))
    args = (np.array([rest]), stretched, compressed, 1, False, held_by, reaction, 1e3)
    project_distances(x, w, constraints, *args)
    return float(x[1, 0] - x[0, 0])


def test_a_compressed_edge_pushes_back_in_proportion_to_the_ratio():
    free, half, spring = (_sweep(0.018, ratio) - 0.018 for ratio in (0.0, 0.5, 1.0))
    assert free == 0.0
    assert 0.0 < half < spring < 0.002
    # A stretched edge is pulled in the same whatever the ratio.
    assert _sweep(0.022, 0.0) == _sweep(0.022, 1.0) < 0.022


def test_the_default_is_a_spring_and_the_range_is_checked():
    assert Material().compression_ratio == 1.0
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="compression_ratio"):
            Material(compression_ratio=bad)


@pytest.mark.parametrize("iterations", [1, 4])
def test_a_compressed_cloth_stays_compressed_only_without_compression_stiffness(iterations):
    towel = square(0.3, 10, Material(friction=0.0, bending_stiffness=0.0))
    spans = {}
    for ratio in (0.0, 1.0):
        spec = replace(towel, material=replace(towel.material, compression_ratio=ratio))
        sim = ClothSim(spec, 1, grippers=0, config=SimConfig(iterations=iterations))
        start = sim.positions
        start[..., 0] *= 0.9  # squeezed along x on the table
        sim.reset(start)
        sim.step(30)
        spans[ratio] = float(np.ptp(sim.positions[0, :, 0]))
    assert spans[0.0] == pytest.approx(0.27, abs=1e-3)
    assert spans[1.0] > 0.29


def test_start_sets_keep_their_identity_at_the_default_ratio():
    """The shipped start sets were made before the field existed: at 1 it is not part of a
    set's identity (their file names stay), at another value it is."""
    from clothlab.scenes import StartConfig
    from clothlab.scenes.starts import start_identity

    towel = square(0.3, 10)
    buckling = replace(towel, material=replace(towel.material, compression_ratio=0.0))
    default = start_identity(towel, "wrapped", 0, StartConfig(), SimConfig())
    assert "compression_ratio" not in default["cloth"]["material"]
    assert "friction" in default["cloth"]["material"]
    other = start_identity(buckling, "wrapped", 0, StartConfig(), SimConfig())
    assert other["cloth"]["material"]["compression_ratio"] == 0.0
