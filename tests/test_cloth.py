"""Cloth specs and meshing."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.cloth import (
    CLOTHS,
    ClothSpec,
    Material,
    MaterialRanges,
    Polygon,
    Rectangle,
    build_mesh,
    make_cloth,
    regular_polygon,
)


@pytest.mark.parametrize("name", sorted(CLOTHS))
def test_every_registered_cloth_meshes_consistently(name):
    mesh = build_mesh(make_cloth(name))
    rest = mesh.rest_positions
    a, b, c = (rest[mesh.triangles[:, k]] for k in range(3))
    signed = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert np.all(signed > 0), "triangles must be counter-clockwise seen from the front"
    assert np.isclose(mesh.masses.sum(), mesh.spec.material.areal_density * mesh.area)
    assert len(np.unique(mesh.triangles)) == mesh.num_particles
    assert len(mesh.corner_indices) >= 4


def test_rectangle_grid_counts():
    mesh = build_mesh(ClothSpec(Rectangle(0.5, 0.3, (6, 4))))
    assert mesh.num_particles == 24
    assert mesh.num_triangles == 2 * 5 * 3
    assert len(mesh.stretch_edges) == 5 * 4 + 6 * 3
    assert len(mesh.shear_edges) == 15
    assert np.isclose(mesh.area, 0.15)


def test_pentagon_matches_seed_size_and_area():
    mesh = build_mesh(make_cloth("pentagon-0.35"))
    extent = mesh.rest_positions.max(axis=0) - mesh.rest_positions.min(axis=0)
    assert np.isclose(extent[0], 0.35, atol=1e-9)
    radius = 0.35 / (2 * np.sin(np.deg2rad(72)))
    exact = 2.5 * radius**2 * np.sin(np.deg2rad(72))
    assert mesh.area == pytest.approx(exact, rel=1e-9)
    lengths = np.linalg.norm(np.diff(mesh.rest_positions[mesh.stretch_edges], axis=1)[:, 0], axis=1)
    assert lengths.std() / lengths.mean() < 0.2, "triangles should be near-uniform"


def test_total_mass_overrides_density():
    mesh = build_mesh(ClothSpec(Rectangle(0.5, 0.5, (5, 5)), Material(total_mass=0.1)))
    assert np.isclose(mesh.masses.sum(), 0.1)


@pytest.mark.parametrize(
    "make, argument",
    [
        (lambda: Rectangle(-0.5, 0.5), "width"),
        (lambda: Rectangle(0.5, 0.0), "height"),
        (lambda: Rectangle(0.5, 0.5, (1, 5)), "resolution"),
        (lambda: Polygon(((0, 0), (1, 1), (1, 0), (0, 1))), "self-intersecting"),
        (lambda: Polygon(((0, 0), (1, 0))), "vertices"),
        (lambda: Polygon(((0, 0), (1, 0), (0, 1)), edge_length=-1), "edge_length"),
        (lambda: Polygon(((0, 0), (1, 0), (float("nan"), 1))), "finite"),
        (lambda: Material(stretch_stiffness=-1.0), "stretch_stiffness"),
        (lambda: Material(thickness=0.0), "thickness"),
        (lambda: regular_polygon(2, 0.3), "num_sides"),
    ],
)
def test_bad_specs_raise_value_errors_naming_the_argument(make, argument):
    with pytest.raises(ValueError, match=argument):
        make()


def test_unknown_cloth_name_lists_the_choices():
    with pytest.raises(ValueError, match="square-0.5"):
        make_cloth("towel-9000")


def test_geodesic_distances():
    square_mesh = build_mesh(make_cloth("square-0.35"))
    straight = np.linalg.norm(square_mesh.rest_positions - square_mesh.rest_positions[0], axis=1)
    assert np.allclose(square_mesh.geodesic_distances(0), straight)
    shirt = build_mesh(make_cloth("tshirt"))
    rest = shirt.rest_positions
    sleeve = int(np.argmax(rest[:, 0]))  # right sleeve tip
    geodesic = shirt.geodesic_distances(sleeve)
    straight = np.linalg.norm(rest - rest[sleeve], axis=1)
    assert np.all(geodesic >= straight - 1e-12)
    hem_left = int(np.argmin(rest[:, 0] + rest[:, 1]))
    assert geodesic[hem_left] > straight[hem_left] + 0.01, "the path bends around the armpit"


def test_material_ranges_sample_reproducibly():
    ranges = MaterialRanges()
    a = ranges.sample(Material(), np.random.default_rng(3))
    b = ranges.sample(Material(), np.random.default_rng(3))
    assert a == b
    assert 0.25 <= a.areal_density <= 0.6
    with pytest.raises(ValueError, match="friction"):
        MaterialRanges(friction=(0.9, 0.1))


def test_scaled_spec_keeps_resolution():
    spec = make_cloth("pentagon-0.35").scaled(2.0)
    assert build_mesh(spec).area == pytest.approx(
        4 * build_mesh(make_cloth("pentagon-0.35")).area, rel=0.02
    )
