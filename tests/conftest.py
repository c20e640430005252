"""Shared fixtures: small cloths keep the suite fast; the cache goes to a temporary folder."""

from __future__ import annotations

import pytest

from clothlab.cloth import Material, square


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CLOTHLAB_CACHE", str(tmp_path / "cache"))


@pytest.fixture
def towel():
    """A 0.4 m square towel at 15x15 vertices."""
    return square(0.4, 15)


@pytest.fixture
def vacuum_towel():
    """The same towel without air drag or damping, for analytic checks."""
    return square(0.4, 15, Material(drag=0.0, tangential_drag=0.0, damping=0.0))
