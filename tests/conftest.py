"""Shared fixtures: small cloths keep the suite fast; start sets are cached once per session."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

from clothlab.cloth import Material, square

# The same examples on every run and machine: a property test that fails must fail every time
# (an unlucky random draw once failed CI on an input no earlier run had tried).
settings.register_profile("clothlab", derandomize=True, database=None)
settings.load_profile("clothlab")


@pytest.fixture(autouse=True, scope="session")
def _session_cache(tmp_path_factory):
    """Start sets are generated once per test session, in a temporary folder."""
    previous = os.environ.get("CLOTHLAB_CACHE")
    os.environ["CLOTHLAB_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if previous is None:
        os.environ.pop("CLOTHLAB_CACHE", None)
    else:
        os.environ["CLOTHLAB_CACHE"] = previous


@pytest.fixture
def towel():
    """A 0.4 m square towel at 15x15 vertices."""
    return square(0.4, 15)


@pytest.fixture
def vacuum_towel():
    """The same towel without air drag or damping, for analytic checks."""
    return square(0.4, 15, Material(normal_coefficient=0.0, skin_friction=0.0, damping=0.0))
