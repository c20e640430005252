"""The towel pipeline's settings reject values out of range, naming the field and its unit."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from clothlab.pipeline.towel_configs import FoldConfig, UnfoldConfig

BAD_UNFOLD = [
    ("pinch_friction", -0.1, "[-]"),
    ("pinch_force", 0.0, "[N]"),
    ("pinch_half_extents", (0.03, 0.0, 0.01), "pinch_half_extents[v]"),
    ("pinch_half_extents", (0.03, 0.02), "3 lengths"),
    ("pretrace_depth", math.nan, "[m]"),
    ("min_trace", -0.01, "[m]"),
    ("max_trace", 0.05, "above min_trace"),
    ("corner_reach", 0.0, "[m]"),
    ("exposed_outline", 1.5, "[-]"),
    ("edge_threshold", -0.2, "[-]"),
    ("edge_candidates", 1, "integer >= 2"),
    ("edge_candidates", 2.5, "integer >= 2"),
    ("min_edge", -0.15, "[m]"),
    ("held_reach", math.inf, "[m]"),
    ("slip_reach", -0.04, "[m]"),
    ("outline_angle", 190.0, "[deg]"),
    ("outline_tolerance", 0.0, "[m]"),
    ("outline_score", math.nan, "[-]"),
    ("stretch_traced", "yes", "True or False"),
]

BAD_FOLD = [
    ("max_turn", math.radians(120.0), "[rad]"),
    ("max_offset", -0.08, "[m]"),
    ("grasp_inset", math.nan, "[m]"),
    ("arc_speed", 0.0, "[m/s]"),
    ("halving_tolerance", 2.0, "[-]"),
    ("corner_threshold", 1.1, "[-]"),
    ("corner_candidates", 3, "integer >= 4"),
    ("square_ratio", -0.5, "[-]"),
]


@pytest.mark.parametrize(("name", "value", "says"), BAD_UNFOLD)
def test_an_unfold_setting_out_of_range_names_its_field(name, value, says):
    with pytest.raises(ValueError, match=name.split("[")[0]) as error:
        UnfoldConfig(**{name: value})
    assert says in str(error.value)


@pytest.mark.parametrize(("name", "value", "says"), BAD_FOLD)
def test_a_fold_setting_out_of_range_names_its_field(name, value, says):
    with pytest.raises(ValueError, match=name) as error:
        FoldConfig(**{name: value})
    assert says in str(error.value)


def test_the_defaults_and_the_old_import_paths_hold():
    from clothlab.pipeline.towel_folding import FoldConfig as FoldingsConfig
    from clothlab.pipeline.unfold_ir import UnfoldConfig as UnfoldingsConfig

    assert UnfoldingsConfig is UnfoldConfig and FoldingsConfig is FoldConfig
    assert UnfoldConfig().max_trace > UnfoldConfig().min_trace
    assert FoldConfig().corner_candidates >= 4


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_halving_tolerance_is_kept_or_rejected_never_clamped(value):
    try:
        config = FoldConfig(halving_tolerance=value)
    except ValueError as error:
        assert "halving_tolerance" in str(error)
        assert not (0.0 <= value <= 1.0)
    else:
        assert config.halving_tolerance == value and 0.0 <= value <= 1.0
