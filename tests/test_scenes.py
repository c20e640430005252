"""Initial-state generators and the start cache."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.cloth import build_mesh, make_cloth, square
from clothlab.metrics import coverage
from clothlab.render import Camera, Renderer
from clothlab.scenes import START_KINDS, StartConfig, generate_starts, load_starts
from clothlab.scenes.generators import generate_batch

SMALL = square(0.4, 13)


def _coverage(positions, spec=SMALL):
    mesh = build_mesh(spec)
    camera = Camera.top_down(resolution=96, extent=1.2)
    return coverage(Renderer(camera, mesh).render(positions).mask, mesh.area, camera=camera)


@pytest.mark.parametrize("kind", START_KINDS)
def test_every_kind_generates_finite_resting_states(kind):
    states = generate_batch(SMALL, kind, np.arange(2), seed=1)
    assert states.positions.shape == (2, 169, 3)
    assert np.all(np.isfinite(states.positions))
    if kind == "hanging":
        assert np.all(states.held_particles >= 0)
        assert states.positions[..., 2].max() > 0.7
    else:
        assert np.all(states.held_particles == -1)
        assert states.positions[..., 2].max() < 0.15


@pytest.mark.parametrize("kind", ["crumpled", "wrapped", "folded"])
def test_start_does_not_depend_on_the_batch_it_was_generated_in(kind):
    alone = generate_batch(SMALL, kind, np.array([3]), seed=7).positions[0]
    batched = generate_batch(SMALL, kind, np.arange(5), seed=7).positions[3]
    assert np.array_equal(alone, batched)


def test_coverage_of_start_kinds_is_ordered():
    flat = _coverage(generate_batch(SMALL, "flat", np.arange(3), 0).positions)
    folded = _coverage(generate_batch(SMALL, "folded", np.arange(3), 0).positions)
    wrapped = _coverage(generate_batch(SMALL, "wrapped", np.arange(3), 0).positions)
    assert np.allclose(flat, 1.0, atol=0.02)
    assert np.all(folded < 0.75) and np.all(folded > 0.35)
    assert wrapped.mean() < 0.7


def test_cache_round_trip_and_reuse(tmp_path):
    first = load_starts(SMALL, "flat", 3, seed=2, directory=tmp_path, progress=False)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert any(name.endswith(".npz") for name in files) and any(n.endswith(".json") for n in files)
    again = load_starts(SMALL, "flat", 2, seed=2, directory=tmp_path, progress=False)
    assert np.array_equal(again.positions, first.positions[:2])
    other_seed = load_starts(SMALL, "flat", 2, seed=3, directory=tmp_path, progress=False)
    assert not np.array_equal(other_seed.positions, first.positions[:2])


def test_corrupt_cache_file_is_regenerated(tmp_path):
    starts = load_starts(SMALL, "flat", 2, seed=4, directory=tmp_path, progress=False)
    cached = next(tmp_path.glob("*.npz"))
    cached.write_bytes(b"garbage")
    again = load_starts(SMALL, "flat", 2, seed=4, directory=tmp_path, progress=False)
    assert np.array_equal(again.positions, starts.positions)


def test_bad_requests_raise():
    with pytest.raises(ValueError, match="start kind"):
        generate_starts(SMALL, "ironed", 2)
    with pytest.raises(ValueError, match="count"):
        generate_starts(SMALL, "flat", 0)
    with pytest.raises(ValueError, match="crumple_height"):
        StartConfig(crumple_height=(0.5, 0.1))


@pytest.mark.slow
def test_wrapped_pentagon_starts_near_seed_002_coverage():
    spec = make_cloth("pentagon-0.35")
    starts = generate_starts(spec, "wrapped", 20, seed=0)
    values = _coverage(starts.positions, spec)
    assert 0.3 < values.mean() < 0.55
