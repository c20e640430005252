"""Cameras, rasterizer and pixel <-> world conversion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clothlab.cloth import build_mesh, make_cloth
from clothlab.metrics import coverage
from clothlab.render import Appearance, Camera, Renderer
from clothlab.sim import ClothSim


@pytest.mark.parametrize("projection", ["orthographic", "pinhole"])
@pytest.mark.parametrize("name", ["square-0.5", "pentagon-0.35", "tshirt"])
def test_flat_cloth_has_full_coverage_at_128_px(projection, name):
    spec = make_cloth(name)
    sim = ClothSim(spec, grippers=0)
    camera = Camera.top_down(resolution=128, extent=1.1, projection=projection)
    images = Renderer(camera, sim.mesh).render(sim.positions, sim.table_heights)
    value = coverage(images.mask, sim.flat_areas, camera=camera, depth=images.depth)[0]
    assert value == pytest.approx(1.0, abs=0.02)
    assert set(np.unique(images.layers[0][images.mask[0]])) == {1}


def test_front_and_back_have_their_colours():
    sim = ClothSim(make_cloth("square-0.35"), grippers=0)
    camera = Camera.top_down(resolution=64, extent=0.5)
    appearance = Appearance(front_color=(1.0, 0.0, 0.0), back_color=(0.0, 0.0, 1.0))
    renderer = Renderer(camera, sim.mesh, appearance, ambient=1.0)
    up = renderer.render(sim.positions).rgb[0, 32, 32]
    flipped = sim.positions
    flipped[..., 1] *= -1.0  # mirror: the triangles now face down
    down = renderer.render(flipped).rgb[0, 32, 32]
    assert up.tolist() == [255, 0, 0]
    assert down.tolist() == [0, 0, 255]


def test_depth_of_flat_cloth_and_table():
    sim = ClothSim(make_cloth("square-0.35"), grippers=0)
    camera = Camera.top_down(resolution=64, extent=0.8, height=1.0)
    images = Renderer(camera, sim.mesh).render(sim.positions)
    cloth_top = 1.0 - 0.5 * sim.thickness[0]
    assert images.depth[0][images.mask[0]] == pytest.approx(cloth_top, abs=1e-5)
    assert images.depth[0][~images.mask[0]] == pytest.approx(1.0, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(
    u=st.floats(0, 127),
    v=st.floats(0, 95),
    depth=st.floats(0.3, 2.0),
    projection=st.sampled_from(["orthographic", "pinhole"]),
)
def test_pixel_world_pixel_round_trip_within_half_a_pixel(u, v, depth, projection):
    camera = Camera.top_down(resolution=(128, 96), extent=0.9, projection=projection)
    world = camera.deproject(np.array([u, v]), np.array(depth))
    pixels, back_depth = camera.project(world)
    assert np.abs(pixels - [u, v]).max() < 0.5
    assert back_depth == pytest.approx(depth)


def test_projected_vertices_land_on_their_pixels():
    mesh = build_mesh(make_cloth("square-0.35"))
    sim = ClothSim(mesh, grippers=0)
    camera = Camera.top_down(resolution=128, extent=0.5, projection="pinhole")
    images = Renderer(camera, mesh).render(sim.positions)
    pixels, _ = camera.project(sim.positions[0, mesh.corner_indices])
    inside = np.rint(pixels).astype(int)
    centre = sim.positions[0].mean(axis=0)
    inward = np.rint(pixels + np.sign(camera.project(centre)[0] - pixels) * 2).astype(int)
    assert all(images.mask[0, r, c] for c, r in inward)
    assert inside.min() >= 0


def test_renderer_rejects_bad_positions():
    mesh = build_mesh(make_cloth("square-0.35"))
    renderer = Renderer(Camera.top_down(), mesh)
    with pytest.raises(ValueError, match="positions must have shape"):
        renderer.render(np.zeros((1, 5, 3)))
    bad = np.zeros((1, mesh.num_particles, 3))
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        renderer.render(bad)


def test_bad_cameras_raise():
    with pytest.raises(ValueError, match="width"):
        Camera(0, 10, 1.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="rotation"):
        Camera(10, 10, 1.0, 1.0, 0.0, 0.0, rotation=(1.0,) * 9)
    with pytest.raises(ValueError, match="projection"):
        Camera(10, 10, 1.0, 1.0, 0.0, 0.0, projection="fisheye")


def test_random_appearances_render_and_vary():
    rng = np.random.default_rng(0)
    looks = [Appearance.random(rng) for _ in range(3)]
    assert len({look.front_color for look in looks}) == 3
    sim = ClothSim(make_cloth("square-0.35"), 3, grippers=0)
    images = Renderer(Camera.top_down(resolution=32), sim.mesh, looks).render(sim.positions)
    assert images.rgb.shape == (3, 32, 32, 3)
