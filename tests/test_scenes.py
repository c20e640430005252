"""Initial-state generators and the start cache."""

from __future__ import annotations

import json
import warnings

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


def _rewrite(path, **changes):
    """Rewrites a cache file with some arrays changed, keeping its stored checksum."""
    with np.load(path) as data:
        arrays = {k: np.array(data[k]) for k in data.files}
    arrays.update(changes)
    np.savez_compressed(path, **arrays)


def _shifted(path):
    """The set moved 5 m, with a fresh checksum in the file and the sidecar (a consistent
    file that is still wrong)."""
    from clothlab.scenes.starts import _digest

    with np.load(path) as data:
        arrays = {k: np.array(data[k]) for k in data.files}
    arrays["positions"][..., 0] += 5.0
    digest = _digest(arrays["indices"], arrays["positions"], arrays["held_particles"])
    arrays["sha256"] = np.array(digest)
    np.savez_compressed(path, **arrays)
    sidecar = path.with_suffix(".json")
    side = json.loads(sidecar.read_text())
    sidecar.write_text(json.dumps({**side, "sha256": digest}))


DAMAGE = {
    "garbage": lambda p: p.write_bytes(b"garbage"),
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]),
    "flipped byte": lambda p: p.write_bytes(
        p.read_bytes()[:200] + bytes([p.read_bytes()[200] ^ 0xFF]) + p.read_bytes()[201:]
    ),
    "wrong shape": lambda p: _rewrite(p, positions=np.zeros((2, 5, 3))),
    "nan": lambda p: _rewrite(p, positions=np.full_like(np.load(p)["positions"], np.nan)),
    "shifted 5 m": _shifted,
    "sidecar gone": lambda p: p.with_suffix(".json").unlink(),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_an_untrustworthy_cache_file_is_regenerated_with_a_warning(tmp_path, damage):
    starts = load_starts(SMALL, "flat", 2, seed=4, directory=tmp_path, progress=False)
    cached = next(tmp_path.glob("*.npz"))
    DAMAGE[damage](cached)
    with pytest.warns(RuntimeWarning, match="regenerating"):
        again = load_starts(SMALL, "flat", 2, seed=4, directory=tmp_path, progress=False)
    np.testing.assert_array_equal(again.positions, starts.positions)
    # The regenerated file is trusted again: no warning the next time.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        third = load_starts(SMALL, "flat", 2, seed=4, directory=tmp_path, progress=False)
    np.testing.assert_array_equal(third.positions, starts.positions)


def test_only_the_requested_start_indices_are_generated_and_cached(tmp_path):
    from clothlab.scenes import StartCache

    cache = StartCache(SMALL, "flat", 0, directory=tmp_path, progress=False)
    far = cache.get([7771, 7772])
    sidecar = json.loads(next(tmp_path.glob("*.json")).read_text())
    assert sidecar["indices"] == [7771, 7772]
    near = StartCache(SMALL, "flat", 0, directory=tmp_path, progress=False).get([3, 7772])
    np.testing.assert_array_equal(near.positions[1], far.positions[1])  # read, not redone
    alone = generate_starts(SMALL, "flat", indices=[7771])
    np.testing.assert_array_equal(alone.positions[0], far.positions[0])
    assert json.loads(next(tmp_path.glob("*.json")).read_text())["indices"] == [3, 7771, 7772]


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


def test_the_start_sets_the_benchmarks_use_ship_with_the_package(monkeypatch, tmp_path):
    """Table II's wrapped pentagons load from package data (checksum-verified) without being
    generated, so a benchmark starts from the same states on any CPU."""
    import clothlab.scenes.starts as starts_module
    from clothlab.tasks.flatten import FlattenConfig, FlattenTask

    monkeypatch.setenv("CLOTHLAB_CACHE", str(tmp_path))

    def refuse(*args, **kwargs):
        raise AssertionError("a shipped start set was generated instead of loaded")

    monkeypatch.setattr(starts_module, "generate_starts", refuse)
    shipped = sorted(starts_module.SHIPPED_STARTS.glob("starts-*.npz"))
    assert len(shipped) >= 5
    task = FlattenTask(FlattenConfig(cloth="pentagon-0.35", start_pool=None, markers=True), 2)
    task.prepare_starts(list(range(20)))
